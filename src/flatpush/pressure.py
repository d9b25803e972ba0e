"""Geometric factors of given pressure distributions, and the MaxEnt distributions.

The least-work model weighs rotation by ``beta^2 = int ||q||^2 rho dA / F`` and the
limit-surface model by ``beta = int ||q|| rho dA / F``, with ``F = int rho dA`` (paper,
section 2). Appendix C asks which pressure makes one model's factor equal the other's
uniform-pressure value; with maximum entropy the answers are ``rho_1 ~ exp(-lambda ||q||^2)``
and ``rho_2 ~ exp(-lambda ||q||)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.optimize import brentq

from ._validate import check_array, check_int, check_positive
from .errors import InvalidInputError
from .geometry import rectangle_quadrature

__all__ = [
    "MaxEntPressure",
    "beta_from_points",
    "beta_from_pressure",
    "coulomb_beta",
    "grid_points",
    "maxent_pressure",
]

BetaKind = Literal["least_work", "limit_surface"]
_KINDS = ("least_work", "limit_surface")


def _check_kind(kind: object) -> BetaKind:
    if kind not in _KINDS:
        raise InvalidInputError(f"kind: expected 'least_work' or 'limit_surface', got {kind!r}")
    return kind  # type: ignore[return-value]


def beta_from_points(
    points: npt.ArrayLike, weights: npt.ArrayLike, kind: BetaKind = "least_work", scale: float = 1.0
) -> float:
    """Geometric factor of a discrete pressure distribution.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Support points q in the body frame, relative to the slider's centroid [m].
    weights : array_like, shape (n,)
        Non-negative normal force carried by each point (any unit; only ratios matter).
    kind : {'least_work', 'limit_surface'}
        ``sqrt(sum w ||q||^2 / sum w)`` (beta_1-type) or ``sum w ||q|| / sum w`` (beta_2-type).
    scale : float
        Length of the slider used to judge whether the centre of pressure is at the centroid.

    Returns
    -------
    float
        beta [m].

    Raises
    ------
    InvalidInputError
        If the weights are negative or all zero, or the centre of pressure is not at the
        centroid (the model of eq. (dk) assumes it is).
    """
    kind = _check_kind(kind)
    q = check_array("points", points, last_dim=2)
    w = check_array("weights", weights)
    if w.shape != q.shape[:1]:
        raise InvalidInputError(f"weights: expected shape {q.shape[:1]}, got {w.shape}")
    if np.any(w < 0) or not np.any(w > 0):
        raise InvalidInputError("weights: expected non-negative values, not all zero")
    total = float(w.sum())
    centre = (w[:, None] * q).sum(0) / total
    if np.hypot(*centre) > 1e-6 * scale + 1e-12:
        raise InvalidInputError(
            "rho: expected a pressure whose centre lies at the slider's centroid (the model "
            f"assumes it), got a centre of pressure at ({centre[0]:.3g}, {centre[1]:.3g})"
        )
    r2 = np.einsum("ij,ij->i", q, q)
    if kind == "least_work":
        return float(np.sqrt(w @ r2 / total))
    return float(w @ np.sqrt(r2) / total)


def beta_from_pressure(
    rho: Callable[[NDArray[np.float64], NDArray[np.float64]], npt.ArrayLike],
    width: float,
    length: float,
    kind: BetaKind = "least_work",
    n: int = 96,
) -> float:
    """Geometric factor of a pressure distribution over the rectangle, by quadrature.

    Parameters
    ----------
    rho : callable
        ``rho(qx, qy)``, vectorised over arrays of body-frame coordinates [m], returning the
        non-negative pressure (any unit).
    width, length : float
        Side lengths a and b [m].
    kind : {'least_work', 'limit_surface'}
        Which model's factor: beta_1-type (root mean square distance) or beta_2-type (mean
        distance) under ``rho``.
    n : int
        Gauss-Legendre nodes per axis and quadrant.

    Returns
    -------
    float
        beta [m]. A uniform ``rho`` gives :func:`beta_uniform` or :func:`beta_limit_surface`.

    Examples
    --------
    >>> round(beta_from_pressure(lambda x, y: np.ones_like(x), 1.0, 2.0, "limit_surface"), 7)
    0.5932334
    """
    a = check_positive("width", width)
    b = check_positive("length", length)
    if not callable(rho):
        raise InvalidInputError(f"rho: expected a callable rho(qx, qy), got {rho!r}")
    q, area = rectangle_quadrature(a, b, n)
    values = np.broadcast_to(np.asarray(rho(q[:, 0], q[:, 1]), dtype=np.float64), area.shape)
    if not np.all(np.isfinite(values)):
        raise InvalidInputError("rho: expected finite values over the rectangle")
    return beta_from_points(q, values * area, kind, scale=float(np.hypot(a, b)))


@dataclass(frozen=True)
class MaxEntPressure:
    """A MaxEnt pressure ``rho(q) = mu exp(-lambda ||q||^p)`` on the rectangle.

    Attributes
    ----------
    width, length : float
        Side lengths [m].
    power : int
        2 for rho_1 (matches a least-work factor), 1 for rho_2 (matches a limit-surface factor).
    lam : float
        Lagrange multiplier lambda [m^-power]; negative values push pressure to the rim.
    mu : float
        Normalisation, so that the pressure integrates to ``force``.
    force : float
        Total normal force F.
    """

    width: float
    length: float
    power: int
    lam: float
    mu: float
    force: float

    def __call__(self, qx: npt.ArrayLike, qy: npt.ArrayLike) -> NDArray[np.float64]:
        """Pressure at body-frame points (qx, qy) [m]; zero outside the rectangle."""
        x = np.asarray(qx, dtype=np.float64)
        y = np.asarray(qy, dtype=np.float64)
        r = np.hypot(x, y)
        inside = (np.abs(x) <= 0.5 * self.width) & (np.abs(y) <= 0.5 * self.length)
        return np.where(inside, self.mu * np.exp(-self.lam * r**self.power), 0.0)


def maxent_pressure(
    width: float, length: float, beta: float, kind: BetaKind, force: float = 1.0
) -> MaxEntPressure:
    """The maximum-entropy pressure whose geometric factor of ``kind`` equals ``beta``.

    ``kind='least_work'`` gives rho_1 ~ exp(-lambda ||q||^2) with
    ``sqrt(int ||q||^2 rho / F) = beta``; ``kind='limit_surface'`` gives
    rho_2 ~ exp(-lambda ||q||) with ``int ||q|| rho / F = beta`` (paper appendix C, with
    correction 9). Lambda is found by root bracketing.

    Parameters
    ----------
    width, length : float
        Side lengths a and b [m].
    beta : float
        Target factor [m], strictly between 0 and half the diagonal.
    kind : {'least_work', 'limit_surface'}
        Which moment to match.
    force : float
        Total normal force F the pressure integrates to.

    Returns
    -------
    MaxEntPressure
        A callable pressure.

    Examples
    --------
    >>> from flatpush.geometry import beta_limit_surface
    >>> rho1 = maxent_pressure(1.0, 1.0, beta_limit_surface(1.0, 1.0), "least_work")
    >>> rho1.lam > 0  # concentrated towards the centroid
    True
    """
    a = check_positive("width", width)
    b = check_positive("length", length)
    target = check_positive("beta", beta)
    kind = _check_kind(kind)
    f = check_positive("force", force)
    half_diag = 0.5 * float(np.hypot(a, b))
    if target >= half_diag:
        raise InvalidInputError(
            f"beta: expected a value < half the diagonal ({half_diag:.6g}), got {target!r}"
        )
    power = 2 if kind == "least_work" else 1
    q, area = rectangle_quadrature(a, b, 64)
    r = np.hypot(q[:, 0], q[:, 1])
    rp = r**power
    moment = r**2 if power == 2 else r

    def mismatch(x: float) -> float:
        # lambda = x / half_diag^power keeps the exponent well scaled; shift for stability
        e = -x * rp / half_diag**power
        w = np.exp(e - e.max()) * area
        m = float(w @ moment / w.sum())
        value = np.sqrt(m) if power == 2 else m
        return value - target

    lo, hi = -1.0, 1.0
    while mismatch(lo) < 0:
        lo *= 2.0
        if lo < -1e4:
            raise InvalidInputError(f"beta: value {target!r} is not reachable by a MaxEnt pressure")
    while mismatch(hi) > 0:
        hi *= 2.0
        if hi > 1e4:
            raise InvalidInputError(f"beta: value {target!r} is not reachable by a MaxEnt pressure")
    x = brentq(mismatch, lo, hi, xtol=1e-14, rtol=1e-13)
    lam = x / half_diag**power
    mu = f / float(np.exp(-lam * rp) @ area)
    return MaxEntPressure(a, b, power, float(lam), float(mu), f)


def grid_points(width: float, length: float, n: int | tuple[int, int]) -> NDArray[np.float64]:
    """Centres of an ``nx x ny`` grid of equal cells on the slider's bottom face.

    Parameters
    ----------
    width, length : float
        Slider width a and length b [m].
    n : int or (int, int)
        Points per side (``n x n``) or ``(nx, ny)`` along the width and the length.

    Returns
    -------
    ndarray, shape (nx * ny, 2)
        Body-frame points [m]; their mean is the centroid.

    Examples
    --------
    >>> grid_points(1.0, 1.0, 2).tolist()
    [[-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]]
    """
    a = check_positive("width", width)
    b = check_positive("length", length)
    nx, ny = (n, n) if not isinstance(n, tuple) else n
    nx = check_int("grid", nx, 1)
    ny = check_int("grid", ny, 1)
    xs = ((np.arange(nx) + 0.5) / nx - 0.5) * a
    ys = ((np.arange(ny) + 0.5) / ny - 0.5) * b
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


def _coulomb_ratio(q: NDArray[np.float64], w: NDArray[np.float64], omega: float) -> float:
    """Moment over force of the Coulomb support forces for the body twist ``(0, 1, omega)``."""
    ux = -omega * q[:, 1]
    uy = 1.0 + omega * q[:, 0]
    norm = np.hypot(ux, uy)
    moving = norm > 0.0  # a point exactly at the centre of rotation carries no definite force
    ux = np.where(moving, ux / np.where(moving, norm, 1.0), 0.0)
    uy = np.where(moving, uy / np.where(moving, norm, 1.0), 0.0)
    return float((w * (q[:, 0] * uy - q[:, 1] * ux)).sum() / (w * uy).sum())


def coulomb_beta(points: npt.ArrayLike, weights: npt.ArrayLike, c: npt.ArrayLike) -> NDArray[np.float64]:
    """The exact quasi-static geometric factor of Coulomb point supports, a function of c.

    A frictionless push along the body y-axis through body ``x = c`` on a support that is
    symmetric about both body axes, with point loads ``w_i`` and Coulomb friction, moves the
    slider along its body y-axis (by symmetry) with ``thetadot / ydot_body = c / beta(c)^2``:
    that is eq. (dk) with a beta that depends on c. It solves the equilibrium of the pushing
    force with the support forces ``-mu w_i u_i`` (``u_i`` the unit velocity of point i) by
    root finding; ``beta(0) = sqrt(sum w q_y^2 / sum w)`` (only the spread along the pushing
    direction resists the first rotation). The ellipsoidal limit surface of the paper
    replaces this by a constant, :func:`flatpush.pressure.beta_from_points` with
    ``kind='limit_surface'``.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Support points in the body frame [m], symmetric about both axes.
    weights : array_like, shape (n,)
        Their normal loads (any unit).
    c : array_like
        Contact offsets [m].

    Returns
    -------
    ndarray, shape of ``c``
        beta(c) [m].

    Examples
    --------
    >>> q = grid_points(1.0, 1.0, 9)
    >>> np.round(coulomb_beta(q, np.ones(len(q)), [0.0, 0.25, 0.5]), 3).tolist()
    [0.287, 0.351, 0.408]
    """
    q = check_array("points", points, last_dim=2)
    w = check_array("weights", weights)
    if w.shape != q.shape[:1] or np.any(w < 0) or not np.any(w > 0):
        raise InvalidInputError(f"weights: expected {q.shape[0]} non-negative loads, not all zero")
    cs = np.abs(check_array("c", c))
    beta0 = math.sqrt(float((w * q[:, 1] ** 2).sum() / w.sum()))
    out = np.empty(cs.shape)
    for idx, ci in np.ndenumerate(cs):
        if ci <= 1e-12 * (1.0 + beta0):
            out[idx] = beta0
            continue
        lo, hi = math.log(ci / (100.0 * beta0 * beta0 + 1e-300)), math.log(1e12)
        x = brentq(lambda s, ci=ci: _coulomb_ratio(q, w, math.exp(s)) - ci, lo, hi, xtol=1e-13, rtol=1e-13)
        out[idx] = math.sqrt(ci / math.exp(x))
    return out
