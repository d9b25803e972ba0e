"""The classical Runge-Kutta method on many initial value problems at once."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

#: ``rates(x, s)``: the rates of the rows ``x`` at the fraction ``s`` of each row's step.
Rates = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


def rk4(rates: Rates, x0: NDArray[np.float64], h: npt.ArrayLike, substeps: int) -> NDArray[np.float64]:
    """The rows of ``x0``, shape (n, d), advanced by ``h`` [s] (one per row, or one for all)
    in ``substeps`` classical Runge-Kutta steps each.

    Examples
    --------
    >>> x = rk4(lambda x, s: -x, np.ones((1, 1)), 1.0, 8)
    >>> bool(abs(float(x[0, 0]) - np.exp(-1.0)) < 1e-6)
    True
    """
    x = np.asarray(x0, dtype=np.float64).copy()
    span = np.broadcast_to(np.asarray(h, dtype=np.float64), x.shape[:1])
    step = 1.0 / substeps
    dt = (span * step)[:, None]
    for i in range(substeps):
        s = np.full(span.shape, i * step)
        k1 = rates(x, s)
        k2 = rates(x + 0.5 * dt * k1, s + 0.5 * step)
        k3 = rates(x + 0.5 * dt * k2, s + 0.5 * step)
        k4 = rates(x + dt * k3, s + step)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
