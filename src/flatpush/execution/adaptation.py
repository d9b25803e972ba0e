"""Online estimation of the slider's rotational response, beta, from its measured motion.

In eq. (dk) the slider moves along its body y-axis on a path of curvature ``c / beta^2``:
over a short stretch of travel ``ds`` it turns by ``dtheta = (c / beta^2) ds``. A real
slider's response depends on where it is pushed: for Coulomb point supports the exact
quasi-static factor grows with the offset ``|c|`` (for a square on its four corners, by
tens of percent from the face's middle to its end), and one constant fitted to pushes at
several offsets is biased towards whichever dominates the data. The estimate is therefore
a function of the offset: ``k(|c|) = 1 / beta(|c|)^2`` piecewise linear between
``bands`` nodes spread evenly over ``[0, a/2]``,

    k(|c|) = sum_j w_j phi_j(|c|)       (phi_j: the hat functions of the nodes),

fitted by least squares to the measured turns ``dtheta ~ c k(|c|) ds``, each weighted by
``1 / ds`` (so that the fit does not depend on the sampling), with a prior ``k_0`` on every
node worth ``prior_travel`` slider lengths at a quarter of the face:

    (sum c^2 ds phi phi^T + w_0 I) w = sum c dtheta phi + w_0 k_0,   w_0 = prior_travel L (a/4)^2,

every sum fading by ``exp(-ds / memory)`` per step of travel ``ds``, so that the estimate
follows a slider whose support changes. Where the pushes have not been, the prior holds:
the estimate never claims more than its data support.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .._validate import check_int, check_positive
from ..model import wrap_angle

__all__ = ["BetaEstimator"]


@dataclass(eq=False)
class BetaEstimator:
    """Recursive estimate of beta [m], a function of the contact offset, from measured
    slider poses and contact offsets.

    Parameters
    ----------
    beta : float
        The prior (the plan's beta) [m].
    max_offset : float
        The largest ``|c|`` on the face [m] (``a/2`` for a rectangle): the nodes span
        ``[0, max_offset]``.
    length : float
        The slider length ``b`` [m], the unit of travel of ``prior_travel`` and ``memory``.
    prior_travel : float
        Weight of the prior on each node, in slider lengths of travel at ``|c| = a/4``.
    memory : float
        Travel over which old measurements fade by ``1/e``, in slider lengths.
    bounds : (float, float)
        The estimate stays within these factors of the prior: a trust region. Above, a
        slider whose support lies towards its rim has a larger beta, up to its
        half-diagonal (1.7 times a uniform square's). Below, by 15% at most.
    bands : int
        Nodes of ``k(|c|)`` over ``[0, max_offset]``; 1 fits one constant.

    Attributes
    ----------
    beta : float
        The estimate at the offsets the pushes have had (their root mean square, weighted
        by travel) [m]: the one number a replan takes.

    Examples
    --------
    >>> est = BetaEstimator(0.5, 0.5, 1.0)
    >>> for k in range(200):  # a slider turning as if beta were 0.6, pushed at c = 0.25
    ...     _ = est.update(0.02 * k, [0.0, 0.01 * k, 0.01 * k * 0.25 / 0.36], 0.25, True)
    >>> round(est.beta, 2), round(float(est.beta_at(0.25)), 2)
    (0.6, 0.6)
    """

    beta: float
    max_offset: float
    length: float = 1.0
    prior_travel: float = 0.05
    memory: float = 3.0
    bounds: tuple[float, float] = (0.85, 1.7)
    bands: int = 3
    _prior: float = field(init=False)
    _nodes: NDArray[np.float64] = field(init=False, repr=False)
    _normal: NDArray[np.float64] = field(init=False, repr=False)
    _rhs: NDArray[np.float64] = field(init=False, repr=False)
    _weights: NDArray[np.float64] = field(init=False, repr=False)
    _c2_travel: float = field(init=False, default=0.0)
    _travel: float = field(init=False, default=0.0)
    _last: tuple[np.ndarray, float] | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self.beta = check_positive("beta", self.beta)
        self.max_offset = check_positive("max_offset", self.max_offset)
        n = check_int("bands", self.bands, 1)
        self._prior = self.beta
        self._nodes = np.linspace(0.0, self.max_offset, n) if n > 1 else np.zeros(1)
        self._normal = np.zeros((n, n))
        self._rhs = np.zeros(n)
        self._w0 = self.prior_travel * self.length * (0.5 * self.max_offset) ** 2
        self._weights = np.full(n, 1.0 / self.beta**2)

    def _hats(self, offset: npt.ArrayLike) -> NDArray[np.float64]:
        """The hat functions of the nodes at ``|offset|``, shape (..., bands)."""
        x = np.minimum(np.abs(np.asarray(offset, dtype=np.float64)), self.max_offset)
        if self._nodes.size == 1:
            return np.ones((*x.shape, 1))
        h = self._nodes[1] - self._nodes[0]
        return np.clip(1.0 - np.abs(x[..., None] - self._nodes) / h, 0.0, None)

    def beta_at(self, offset: npt.ArrayLike) -> NDArray[np.float64]:
        """The estimate at contact offsets ``offset`` [m], within the bounds [m]."""
        k = self._hats(offset) @ self._weights
        lo, hi = self.bounds
        beta = np.where(k > 0.0, 1.0 / np.sqrt(np.maximum(k, 1e-300)), hi * self._prior)
        return np.asarray(np.clip(beta, lo * self._prior, hi * self._prior))

    def update(self, t: float, slider_pose: npt.ArrayLike, c: float, in_contact: bool) -> float:
        """Take one measurement; return :attr:`beta` [m].

        Parameters
        ----------
        t : float
            Time [s] (unused by the fit, kept for the record).
        slider_pose : array_like, shape (3,)
            Measured ``(x_s, y_s, theta_s)``.
        c : float
            Measured contact offset [m].
        in_contact : bool
            Intervals with the pusher detached at either end are skipped.
        """
        pose = np.asarray(slider_pose, dtype=np.float64)
        last, self._last = self._last, ((pose.copy(), float(c)) if in_contact else None)
        if last is None or not in_contact:
            return self.beta
        prev, c_prev = last
        ds = float(np.hypot(*(pose[:2] - prev[:2])))
        if ds <= 1e-9 * self.length:
            return self.beta
        c_mid = 0.5 * (c + c_prev)
        fade = math.exp(-ds / (self.memory * self.length))
        dtheta = float(wrap_angle(pose[2] - prev[2]))
        phi = self._hats(c_mid)
        self._normal = fade * self._normal + c_mid * c_mid * ds * np.outer(phi, phi)
        self._rhs = fade * self._rhs + c_mid * dtheta * phi
        self._c2_travel = fade * self._c2_travel + c_mid * c_mid * ds
        self._travel = fade * self._travel + ds
        n = self._nodes.size
        prior_k = 1.0 / self._prior**2
        normal, rhs = self._normal + self._w0 * np.eye(n), self._rhs + self._w0 * prior_k
        self._weights = np.asarray(np.linalg.solve(normal, rhs), dtype=np.float64)
        self.beta = float(self.beta_at(math.sqrt(self._c2_travel / self._travel)))
        return self.beta
