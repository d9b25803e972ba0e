"""Online estimation of the slider's rotational response, beta, from its measured motion.

In eq. (dk) the slider moves along its body y-axis on a path of curvature ``c / beta^2``:
over a short stretch of travel ``ds`` it turns by ``dtheta = (c / beta^2) ds``. With
``k = 1 / beta^2`` the least-squares fit of the measured turns, each weighted by
``1 / ds`` (so that the fit does not depend on the sampling), and a prior ``k_0`` worth
``prior_travel`` slider lengths at a quarter of the face is

    k = (w_0 k_0 + sum c dtheta) / (w_0 + sum c^2 ds),     w_0 = prior_travel L (a/4)^2,

with every sum fading by ``exp(-ds / memory)`` per step of travel ``ds``, so that the
estimate follows a slider whose support changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .._validate import check_positive
from ..model import wrap_angle

__all__ = ["BetaEstimator"]


@dataclass(eq=False)
class BetaEstimator:
    """Recursive estimate of beta [m] from measured slider poses and contact offsets.

    Parameters
    ----------
    beta : float
        The prior (the plan's beta) [m].
    contact_limit : float
        ``a/2`` [m].
    length : float
        The slider length ``b`` [m], the unit of travel of ``prior_travel`` and ``memory``.
    prior_travel : float
        Weight of the prior, in slider lengths of travel at ``|c| = a/4``.
    memory : float
        Travel over which old measurements fade by ``1/e``, in slider lengths.
    bounds : (float, float)
        The estimate stays within these factors of the prior: a trust region. Above, a
        slider whose support lies towards its rim has a larger beta, up to its
        half-diagonal (1.7 times a uniform square's). Below, the fit of one constant beta
        to a slider whose response changes with the offset is biased towards small values
        (wide sliders in MuJoCo show it); the estimate undercuts the plan's by 15 % at most.

    Examples
    --------
    >>> est = BetaEstimator(0.5, 0.5, 1.0)
    >>> for k in range(200):  # a slider turning as if beta were 0.6
    ...     _ = est.update(0.02 * k, [0.0, 0.01 * k, 0.01 * k * 0.25 / 0.36], 0.25, True)
    >>> round(est.beta, 2)
    0.6
    """

    beta: float
    contact_limit: float
    length: float = 1.0
    prior_travel: float = 0.05
    memory: float = 3.0
    bounds: tuple[float, float] = (0.85, 1.7)
    _prior_k: float = field(init=False)
    _num: float = field(init=False, default=0.0)
    _den: float = field(init=False, default=0.0)
    _last: tuple[np.ndarray, float] | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self.beta = check_positive("beta", self.beta)
        self._prior = self.beta
        self._prior_k = 1.0 / self.beta**2
        self._w0 = self.prior_travel * self.length * (0.5 * self.contact_limit) ** 2

    def update(self, t: float, slider_pose: npt.ArrayLike, c: float, in_contact: bool) -> float:
        """Take one measurement; return the estimate [m].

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
        self._num = fade * self._num + c_mid * dtheta
        self._den = fade * self._den + c_mid * c_mid * ds
        k = (self._w0 * self._prior_k + self._num) / (self._w0 + self._den)
        lo, hi = self.bounds
        beta = 1.0 / math.sqrt(k) if k > 0.0 else hi * self._prior
        self.beta = float(np.clip(beta, lo * self._prior, hi * self._prior))
        return self.beta
