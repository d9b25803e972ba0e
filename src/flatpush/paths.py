"""Flat paths zeta(tau): B-splines and analytic curves.

A path maps the path coordinate tau in ``domain`` to the slider position (x_s, y_s) [m].
``path(tau, order=k)`` returns the k-th derivative with respect to tau. The heading of the
slider along the path is ``atan2(-x', y')`` (body y-axis along the tangent) and the signed
curvature ``(x' y'' - x'' y') / |zeta'|^3`` is positive for left turns.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.interpolate import BSpline, make_interp_spline, make_lsq_spline

from ._quadrature import CumulativeIntegral
from ._validate import check_array, check_finite, check_int, check_positive
from .errors import InvalidInputError

__all__ = [
    "BSplinePath",
    "FlatPath",
    "TrigonometricPath",
    "clamped_uniform_knots",
    "example_path",
    "figure_eight_path",
]


class FlatPath(ABC):
    """A planar path zeta(tau) with derivatives of order 0 to 4 at least."""

    @property
    @abstractmethod
    def domain(self) -> tuple[float, float]:
        """The interval ``(tau_0, tau_1)`` of the path coordinate."""

    @abstractmethod
    def _evaluate(self, tau: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        """Derivative of the given order at a 1-D array of tau, shape (n, 2)."""

    def breakpoints(self) -> NDArray[np.float64]:
        """Points where the path may be less smooth (cell edges for quadrature)."""
        return np.array(self.domain)

    def __call__(self, tau: npt.ArrayLike, order: int = 0) -> NDArray[np.float64]:
        """Evaluate ``d^order zeta / d tau^order``.

        Parameters
        ----------
        tau : array_like, shape (...)
            Path coordinates inside :attr:`domain` (a relative tolerance of 1e-9 is allowed).
        order : int
            Derivative order, 0 to 4 (or more where the path supports it).

        Returns
        -------
        ndarray, shape (..., 2)
        """
        order = check_int("order", order, 0)
        shape, flat = self._inside(tau)
        return self._evaluate(flat, order).reshape((*shape, 2))

    def derivatives(self, tau: npt.ArrayLike, up_to: int = 4) -> NDArray[np.float64]:
        """zeta and its derivatives of orders 0 to ``up_to``, shape ``(up_to + 1, ..., 2)``."""
        up_to = check_int("up_to", up_to, 0)
        shape, flat = self._inside(tau)
        return np.stack([self._evaluate(flat, k) for k in range(up_to + 1)]).reshape((up_to + 1, *shape, 2))

    def _inside(self, tau: npt.ArrayLike) -> tuple[tuple[int, ...], NDArray[np.float64]]:
        """The shape of ``tau`` and its values, flattened and clipped into :attr:`domain`."""
        t = check_array("tau", tau)
        lo, hi = self.domain
        tol = 1e-9 * max(1.0, hi - lo)
        if t.size and (t.min() < lo - tol or t.max() > hi + tol):
            raise InvalidInputError(
                f"tau: expected values in [{lo:.6g}, {hi:.6g}], got [{t.min():.6g}, {t.max():.6g}]"
            )
        return t.shape, np.clip(t.ravel(), lo, hi)

    def speed(self, tau: npt.ArrayLike) -> NDArray[np.float64]:
        """``|zeta'(tau)|`` [m per unit tau] (``1/psi`` in the paper)."""
        d = self(tau, 1)
        return np.hypot(d[..., 0], d[..., 1])

    def heading(self, tau: npt.ArrayLike) -> NDArray[np.float64]:
        """Slider heading along the path, ``atan2(-x', y')`` [rad], in (-pi, pi]."""
        d = self(tau, 1)
        return np.arctan2(-d[..., 0], d[..., 1])

    def curvature(self, tau: npt.ArrayLike) -> NDArray[np.float64]:
        """Signed curvature ``(x' y'' - x'' y') / |zeta'|^3`` [1/m]."""
        d1, d2 = self(tau, 1), self(tau, 2)
        return (d1[..., 0] * d2[..., 1] - d2[..., 0] * d1[..., 1]) / np.hypot(d1[..., 0], d1[..., 1]) ** 3

    @cached_property
    def _arc(self) -> CumulativeIntegral:
        lo, hi = self.domain
        edges = np.union1d(np.linspace(lo, hi, 513), self.breakpoints())
        return CumulativeIntegral(self.speed, edges[(edges >= lo) & (edges <= hi)])

    @property
    def length(self) -> float:
        """Arc length of the whole path [m]."""
        return self._arc.total

    def arc_length(self, tau: npt.ArrayLike) -> NDArray[np.float64]:
        """Arc length from the start of the domain to ``tau`` [m], shape of ``tau``."""
        return self._arc(check_array("tau", tau))

    def tau_from_arc_length(self, s: npt.ArrayLike) -> NDArray[np.float64]:
        """Inverse of :meth:`arc_length`: the tau at arc length ``s`` [m]."""
        return self._arc.inverse(check_array("s", s))


def clamped_uniform_knots(
    n_control: int, degree: int, domain: tuple[float, float] = (0.0, 1.0)
) -> NDArray[np.float64]:
    """Clamped knot vector with uniformly spaced interior knots.

    Parameters
    ----------
    n_control : int
        Number of control points, >= degree + 1.
    degree : int
        Spline degree k.
    domain : (float, float)
        Parameter interval.

    Returns
    -------
    ndarray, shape (n_control + degree + 1,)
    """
    k = check_int("degree", degree, 1)
    n = check_int("n_control", n_control, k + 1)
    lo, hi = domain
    inner = np.linspace(lo, hi, n - k + 1)
    return np.concatenate([np.full(k, lo), inner, np.full(k, hi)])


@dataclass(frozen=True, eq=False)
class BSplinePath(FlatPath):
    """A B-spline flat path ``zeta(tau) = sum_i B_{i,k}(tau) P_i`` (scipy's BSpline).

    Parameters
    ----------
    knots : array_like, shape (n + k + 1,)
        Non-decreasing knot vector.
    control_points : array_like, shape (n, 2)
        Control points P_i [m].
    degree : int
        Degree k >= 1; derivatives of order > k are zero.

    Examples
    --------
    >>> p = BSplinePath.from_waypoints([[0, 0], [1, 0], [2, 1], [3, 1], [4, 0], [5, 0]])
    >>> p(0.0).tolist(), p.degree
    ([0.0, 0.0], 5)
    """

    knots: NDArray[np.float64]
    control_points: NDArray[np.float64]
    degree: int = 5
    _spline: BSpline = field(init=False, repr=False)

    def __post_init__(self) -> None:
        k = check_int("degree", self.degree, 1)
        t = check_array("knots", self.knots)
        c = check_array("control_points", self.control_points, last_dim=2)
        if t.ndim != 1 or c.ndim != 2:
            raise InvalidInputError("knots: expected a 1-D array and control_points shape (n, 2)")
        if c.shape[0] < k + 1:
            raise InvalidInputError(
                f"control_points: expected at least degree + 1 = {k + 1} points, got {c.shape[0]}"
            )
        if t.size != c.shape[0] + k + 1:
            raise InvalidInputError(
                f"knots: expected {c.shape[0] + k + 1} knots (n + degree + 1), got {t.size}"
            )
        if np.any(np.diff(t) < 0) or not t[c.shape[0]] > t[k]:
            raise InvalidInputError("knots: expected a non-decreasing vector with a non-empty domain")
        object.__setattr__(self, "degree", k)
        object.__setattr__(self, "knots", t)
        object.__setattr__(self, "control_points", c)
        object.__setattr__(self, "_spline", BSpline(t, c, k, extrapolate=False))

    @classmethod
    def from_waypoints(
        cls,
        points: npt.ArrayLike,
        degree: int = 5,
        tau: npt.ArrayLike | None = None,
    ) -> BSplinePath:
        """Interpolating spline through waypoints (not-a-knot ends, scipy make_interp_spline).

        Parameters
        ----------
        points : array_like, shape (m, 2)
            Waypoints [m], m >= degree + 1.
        degree : int
            Spline degree (5, as in the paper's Example 1).
        tau : array_like, shape (m,), optional
            Increasing parameter values of the waypoints; uniform on [0, 1] by default.
        """
        k = check_int("degree", degree, 1)
        pts = check_array("points", points, last_dim=2, min_rows=k + 1)
        if tau is None:
            par = np.linspace(0.0, 1.0, pts.shape[0])
        else:
            par = check_array("tau", tau)
            if par.shape != (pts.shape[0],) or np.any(np.diff(par) <= 0):
                raise InvalidInputError("tau: expected strictly increasing values, one per waypoint")
        spl = make_interp_spline(par, pts, k=k)
        return cls(spl.t, spl.c, k)

    @classmethod
    def fit(
        cls,
        tau: npt.ArrayLike,
        points: npt.ArrayLike,
        n_control: int,
        degree: int = 5,
    ) -> BSplinePath:
        """Least-squares spline on clamped uniform knots (scipy make_lsq_spline).

        Parameters
        ----------
        tau : array_like, shape (m,)
            Non-decreasing parameter values of the samples.
        points : array_like, shape (m, 2)
            Samples [m].
        n_control : int
            Number of control points.
        degree : int
            Spline degree.
        """
        par = check_array("tau", tau)
        pts = check_array("points", points, last_dim=2)
        knots = clamped_uniform_knots(n_control, degree, (float(par[0]), float(par[-1])))
        spl = make_lsq_spline(par, pts, knots, k=degree)
        return cls(spl.t, spl.c, degree)

    @property
    def domain(self) -> tuple[float, float]:
        n = self.control_points.shape[0]
        return float(self.knots[self.degree]), float(self.knots[n])

    @property
    def spline(self) -> BSpline:
        """The underlying :class:`scipy.interpolate.BSpline`."""
        return self._spline

    @cached_property
    def _derivative_splines(self) -> list[BSpline]:
        # tau is clipped into the domain first, so extrapolating only settles the right end:
        # it is evaluated from the last piece, whatever extrapolate=False would give there
        out = [BSpline(self.knots, self.control_points, self.degree, extrapolate=True)]
        for _ in range(self.degree):
            out.append(out[-1].derivative())
        return out

    def _evaluate(self, tau: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        if order > self.degree:
            return np.zeros((*tau.shape, 2))
        return np.asarray(self._derivative_splines[order](tau), dtype=np.float64)

    def breakpoints(self) -> NDArray[np.float64]:
        return np.unique(self.knots)


@dataclass(frozen=True, eq=False)
class TrigonometricPath(FlatPath):
    """``zeta(tau) = offset + sum_j A_j cos(w_j tau) + B_j sin(w_j tau)``, derivatives in closed form.

    Parameters
    ----------
    frequencies : array_like, shape (m,)
        Angular frequencies w_j [rad per unit tau].
    cos_coefficients, sin_coefficients : array_like, shape (m, 2)
        A_j and B_j [m].
    offset : array_like, shape (2,)
        Constant term [m].
    tau_range : (float, float)
        The domain.
    """

    frequencies: NDArray[np.float64]
    cos_coefficients: NDArray[np.float64]
    sin_coefficients: NDArray[np.float64]
    offset: NDArray[np.float64]
    tau_range: tuple[float, float]

    def __post_init__(self) -> None:
        w = check_array("frequencies", self.frequencies)
        a = check_array("cos_coefficients", self.cos_coefficients, last_dim=2).reshape(-1, 2)
        b = check_array("sin_coefficients", self.sin_coefficients, last_dim=2).reshape(-1, 2)
        if w.ndim != 1 or a.shape != (w.size, 2) or b.shape != (w.size, 2):
            raise InvalidInputError("frequencies: expected shape (m,) with coefficients (m, 2)")
        lo = check_finite("tau_range[0]", self.tau_range[0])
        hi = check_finite("tau_range[1]", self.tau_range[1])
        if hi <= lo:
            raise InvalidInputError(f"tau_range: expected lo < hi, got {self.tau_range!r}")
        object.__setattr__(self, "frequencies", w)
        object.__setattr__(self, "cos_coefficients", a)
        object.__setattr__(self, "sin_coefficients", b)
        object.__setattr__(self, "offset", check_array("offset", self.offset, last_dim=2))
        object.__setattr__(self, "tau_range", (lo, hi))

    @property
    def domain(self) -> tuple[float, float]:
        return self.tau_range

    def _evaluate(self, tau: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        w = self.frequencies
        phase = np.outer(tau, w) + 0.5 * np.pi * order  # (n, m)
        scale = w**order
        out = (np.cos(phase) * scale) @ self.cos_coefficients + (
            np.sin(phase) * scale
        ) @ self.sin_coefficients
        if order == 0:
            out = out + self.offset
        return out


def example_path(number: int, T: float = 20.0) -> FlatPath:
    """The flat paths of the paper's Example 1, parametrised by time on [0, T].

    1. ``zeta_1 = (2 cos wt, sin wt)``, an ellipse;
    2. ``zeta_2 = (2 cos wt, 2 cos wt sin wt)``, a figure-eight (lemniscate of Gerono);
    3. the degree-5 B-spline interpolating (-2,-1), (-2,1), (0,1), (0,-1), (2,-1), (2,1) at
       equidistant times;

    with ``w = 2 pi / T``.

    Parameters
    ----------
    number : {1, 2, 3}
    T : float
        Duration [s].
    """
    T = check_positive("T", T)
    w = 2.0 * np.pi / T
    if number == 1:
        return TrigonometricPath(
            np.array([w]), np.array([[2.0, 0.0]]), np.array([[0.0, 1.0]]), np.zeros(2), (0.0, T)
        )
    if number == 2:
        # 2 cos(wt) sin(wt) = sin(2wt)
        return TrigonometricPath(
            np.array([w, 2 * w]),
            np.array([[2.0, 0.0], [0.0, 0.0]]),
            np.array([[0.0, 0.0], [0.0, 1.0]]),
            np.zeros(2),
            (0.0, T),
        )
    if number == 3:
        pts = [(-2, -1), (-2, 1), (0, 1), (0, -1), (2, -1), (2, 1)]
        return BSplinePath.from_waypoints(pts, degree=5, tau=np.linspace(0.0, T, len(pts)))
    raise InvalidInputError(f"number: expected 1, 2 or 3, got {number!r}")


def figure_eight_path(n_control: int = 40) -> BSplinePath:
    """The figure-eight of the paper's velocity-profile examples, made C3 (correction 8).

    The paper's curve, corrected to be continuous, is ``(4 cos tau, 2 sin tau + 2)`` for
    tau in [0, 3 pi/2] and ``(4 cos tau, -2 sin tau - 2)`` for tau in [3 pi/2, 3 pi]. Its
    curvature jumps at the joint, so this returns a least-squares degree-5 B-spline fit on
    the same domain, whose inputs are smooth.
    """
    tau = np.linspace(0.0, 3.0 * np.pi, 3001)
    first = tau <= 1.5 * np.pi
    y = np.where(first, 2.0 * np.sin(tau) + 2.0, -2.0 * np.sin(tau) - 2.0)
    return BSplinePath.fit(tau, np.column_stack([4.0 * np.cos(tau), y]), n_control, degree=5)
