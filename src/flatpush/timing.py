"""Time laws tau(t) along a flat path (paper section 4.2).

By Theorem 2 the states along a path do not depend on how it is timed, and by correction 4 the
inputs are ``tau_dot`` times their unit-rate values, so a time law only has to provide
``tau(t)`` and ``tau_dot(t)`` on ``[0, T]``. Three kinds cover the paper and the planner:

* a slider speed profile in time ``v(t) = eta vhat(t)`` (constant, trapezoidal, any
  callable): the travelled arc length is ``s(t) = eta int_0^t vhat`` and
  ``tau(t) = tau(s(t))``; ``eta`` imposes ``s(T)`` = path length;
* a rate given along the path, ``tau_dot = f(tau)`` (the curvature-dependent speed
  ``chi``): ``t(tau) = int dtau / f`` scaled to the total time T, inverted numerically;
* ``z = tau_dot^2`` piecewise linear on a grid (the time-optimal law of the planner), for
  which ``tau_dot`` is piecewise linear in t and everything is in closed form.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ._quadrature import CumulativeIntegral
from ._validate import check_array, check_positive
from .errors import InvalidInputError
from .paths import FlatPath

__all__ = [
    "PathRateTimeLaw",
    "PathTimeLaw",
    "PiecewiseZTimeLaw",
    "SpeedProfileTimeLaw",
    "TimeLaw",
    "cell_duration_residuals",
    "cell_durations",
    "constant_speed",
    "curvature_speed",
    "path_time",
    "piecewise_z",
    "speed_profile",
    "trapezoidal_speed",
]


class TimeLaw(ABC):
    """A monotone map ``t -> tau`` from ``[0, T]`` onto a path's domain."""

    T: float

    @abstractmethod
    def tau(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        """Path coordinate at times ``t`` [s] (clipped to [0, T])."""

    @abstractmethod
    def tau_dot(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        """``d tau / dt`` at times ``t`` [1/s]."""


def _times(t: npt.ArrayLike, T: float) -> NDArray[np.float64]:
    return np.clip(check_array("t", t), 0.0, T)


@dataclass(frozen=True, eq=False)
class PathTimeLaw(TimeLaw):
    """``tau = tau_0 + t``: the path coordinate is time (paths given as zeta(t))."""

    path: FlatPath
    T: float = field(init=False)

    def __post_init__(self) -> None:
        lo, hi = self.path.domain
        object.__setattr__(self, "T", hi - lo)

    def tau(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        return self.path.domain[0] + _times(t, self.T)

    def tau_dot(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        return np.ones_like(_times(t, self.T))


@dataclass(frozen=True, eq=False)
class SpeedProfileTimeLaw(TimeLaw):
    """The slider moves at speed ``eta * vhat(t)`` along the path; see :func:`speed_profile`."""

    path: FlatPath
    T: float
    vhat: Callable[[NDArray[np.float64]], NDArray[np.float64]]
    eta: float
    distance: CumulativeIntegral

    def tau(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        return self.path.tau_from_arc_length(self.eta * self.distance(_times(t, self.T)))

    def speed(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        """Slider speed ``eta vhat(t)`` [m/s]."""
        return self.eta * np.asarray(self.vhat(_times(t, self.T)), dtype=np.float64)

    def tau_dot(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        return self.speed(t) / self.path.speed(self.tau(t))


@dataclass(frozen=True, eq=False)
class PathRateTimeLaw(TimeLaw):
    """``tau_dot = f(tau) T_f / T``: a rate given along the path, scaled to total time T."""

    path: FlatPath
    T: float
    rate: Callable[[NDArray[np.float64]], NDArray[np.float64]]
    elapsed: CumulativeIntegral  # t(tau) at unit scaling: int dtau / f

    def tau(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        scale = self.elapsed.total / self.T
        return self.elapsed.inverse(_times(t, self.T) * scale)

    def tau_dot(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        scale = self.elapsed.total / self.T
        return np.asarray(self.rate(self.tau(t)), dtype=np.float64) * scale


def cell_durations(h: Any, rate: Any) -> Any:
    """Durations of the cells of a path whose ``z = tau_dot^2`` is linear in tau on each.

    ``sqrt(z)`` then grows linearly in time across a cell, which takes
    ``2 h_k / (tau_dot_k + tau_dot_{k+1})``.

    Parameters
    ----------
    h : array_like or casadi.SX, shape (K,)
        The cells' widths in tau.
    rate : array_like or casadi.SX, shape (K + 1,)
        ``tau_dot = sqrt(z)`` at the nodes [1/s].

    Returns
    -------
    ndarray or casadi.SX, shape (K,)
        [s]; infinite (numpy) where both of a cell's rates are zero.
    """
    return 2.0 * h / (rate[:-1] + rate[1:])


def cell_duration_residuals(dt: Any, h: Any, rate: Any) -> Any:
    """:func:`cell_durations` as equations, zero exactly when ``dt`` are the durations:
    ``dt_k (tau_dot_k + tau_dot_{k+1}) - 2 h_k``, shape (K,), bilinear in ``dt`` and the rates
    (for an NLP, whose Hessian the quotient's ``1 / rate^3`` would make stiff towards rest)."""
    return dt * (rate[:-1] + rate[1:]) - 2.0 * h


@dataclass(frozen=True, eq=False)
class PiecewiseZTimeLaw(TimeLaw):
    """``z = tau_dot^2`` linear in tau between grid nodes; exact in closed form.

    On each cell ``sqrt(z)`` grows linearly in time, ``tau_dot(t) = sqrt(z_k) + m (t - t_k)/2``
    with ``m = (z_{k+1} - z_k) / h``, and the cell takes ``2 h / (sqrt(z_k) + sqrt(z_{k+1}))``.

    Attributes
    ----------
    grid : ndarray, shape (K + 1,)
        Increasing path coordinates tau_k.
    z : ndarray, shape (K + 1,)
        ``tau_dot^2`` at the nodes [1/s^2], >= 0, never two zeros in a row.
    """

    grid: NDArray[np.float64]
    z: NDArray[np.float64]
    T: float = field(init=False)
    times: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        g = check_array("grid", self.grid)
        z = check_array("z", self.z)
        if g.ndim != 1 or g.size < 2 or z.shape != g.shape or np.any(np.diff(g) <= 0):
            raise InvalidInputError("grid: expected increasing nodes with one z per node")
        if np.any(z < 0):
            raise InvalidInputError("z: expected values >= 0")
        root = np.sqrt(z)
        if np.any(root[:-1] + root[1:] <= 0):
            raise InvalidInputError("z: expected no two consecutive zeros (the motion would stall)")
        times = np.concatenate([[0.0], np.cumsum(cell_durations(np.diff(g), root))])
        object.__setattr__(self, "grid", g)
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "T", float(times[-1]))

    def _cell(
        self, t: npt.ArrayLike
    ) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """The cell of each time, the time from the cell's nearer end (negative from its
        end), the slope of z in it, and whether that end is the cell's start."""
        ts = _times(t, self.T)
        k = np.clip(np.searchsorted(self.times, ts, side="right") - 1, 0, self.grid.size - 2)
        slope = (self.z[k + 1] - self.z[k]) / (self.grid[k + 1] - self.grid[k])
        # from the nearer end: at rest at the last node, t = T gives tau_dot = 0 exactly
        from_start = ts - self.times[k] <= self.times[k + 1] - ts
        dt = np.where(from_start, ts - self.times[k], ts - self.times[k + 1])
        return k, dt, slope, from_start

    def tau(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        k, dt, slope, from_start = self._cell(t)
        node = np.where(from_start, k, k + 1)
        tau = self.grid[node] + np.sqrt(self.z[node]) * dt + 0.25 * slope * dt * dt
        return np.clip(tau, self.grid[k], self.grid[k + 1])

    def tau_dot(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        k, dt, slope, from_start = self._cell(t)
        node = np.where(from_start, k, k + 1)
        return np.maximum(np.sqrt(self.z[node]) + 0.5 * slope * dt, 0.0)

    def tau_ddot(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        """``d^2 tau / dt^2 = z'/2``, constant on each cell [1/s^2]."""
        return 0.5 * self._cell(t)[2]


def path_time(path: FlatPath) -> PathTimeLaw:
    """The identity time law, for paths parametrised by time (``T`` = domain length)."""
    return PathTimeLaw(path)


def speed_profile(
    path: FlatPath,
    vhat: Callable[[NDArray[np.float64]], npt.ArrayLike],
    T: float,
    breakpoints: npt.ArrayLike = (),
) -> SpeedProfileTimeLaw:
    """A slider speed profile ``v(t) = eta vhat(t)`` whose scale ``eta`` makes it last ``T``.

    ``eta int_0^T vhat dt`` equals the path length (the paper's scaling, section 4.2).

    Parameters
    ----------
    path : FlatPath
    vhat : callable
        Non-negative speed primitive, vectorised over times [s]; only its shape matters.
    T : float
        Total time [s], > 0.
    breakpoints : array_like
        Times where ``vhat`` has kinks, for exact quadrature.

    Examples
    --------
    >>> from flatpush.paths import example_path
    >>> law = speed_profile(example_path(1), lambda t: np.ones_like(t), T=10.0)
    >>> round(float(law.speed(3.0)), 6) == round(example_path(1).length / 10.0, 6)
    True
    """
    T = check_positive("T", T)
    if not callable(vhat):
        raise InvalidInputError(f"vhat: expected a callable speed profile vhat(t), got {vhat!r}")

    def f(t: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(vhat(t), dtype=np.float64) * np.ones_like(t)

    probe = f(np.linspace(0.0, T, 257))
    if not np.all(np.isfinite(probe)) or np.any(probe < 0):
        raise InvalidInputError("vhat: expected finite values >= 0 on [0, T]")
    edges = np.concatenate([np.linspace(0.0, T, 257), np.asarray(breakpoints, dtype=np.float64)])
    distance = CumulativeIntegral(f, edges[(edges >= 0) & (edges <= T)])
    if distance.total <= 0:
        raise InvalidInputError("vhat: expected a speed profile with a positive integral over [0, T]")
    return SpeedProfileTimeLaw(path, T, f, path.length / distance.total, distance)


def constant_speed(path: FlatPath, T: float | None = None, speed: float | None = None) -> SpeedProfileTimeLaw:
    """Constant slider speed, given either the total time ``T`` [s] or the ``speed`` [m/s]."""
    if (T is None) == (speed is None):
        raise InvalidInputError("T: expected exactly one of T or speed")
    total = path.length / check_positive("speed", speed) if T is None else check_positive("T", T)
    return speed_profile(path, np.ones_like, total)


def trapezoidal_speed(path: FlatPath, T: float, ramp: float = 1.0 / 3.0) -> SpeedProfileTimeLaw:
    """Trapezoidal slider speed: accelerate for ``ramp T``, cruise, decelerate for ``ramp T``.

    ``ramp = 1/3`` is the paper's profile (three equal phases of length Delta = T/3).

    Parameters
    ----------
    path : FlatPath
    T : float
        Total time [s].
    ramp : float
        Fraction of T spent on each ramp, in (0, 0.5].
    """
    T = check_positive("T", T)
    ramp = check_positive("ramp", ramp)
    if ramp > 0.5:
        raise InvalidInputError(f"ramp: expected a fraction in (0, 0.5], got {ramp!r}")
    tr = ramp * T

    def vhat(t: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.clip(np.minimum(t, T - t) / tr, 0.0, 1.0)

    return speed_profile(path, vhat, T, breakpoints=(tr, T - tr))


def curvature_speed(path: FlatPath, T: float, kappa0: float) -> PathRateTimeLaw:
    """Slider speed proportional to ``1 / (kappa0 + |kappa|)`` (the paper's chi), lasting T.

    Parameters
    ----------
    path : FlatPath
    T : float
        Total time [s].
    kappa0 : float
        Curvature offset [1/m], > 0; it bounds the speed on straight stretches.
    """
    T = check_positive("T", T)
    k0 = check_positive("kappa0", kappa0)

    def rate(tau: NDArray[np.float64]) -> NDArray[np.float64]:
        return 1.0 / ((k0 + np.abs(path.curvature(tau))) * path.speed(tau))

    lo, hi = path.domain
    edges = np.union1d(np.linspace(lo, hi, 513), path.breakpoints())
    elapsed = CumulativeIntegral(lambda tau: 1.0 / rate(tau), edges[(edges >= lo) & (edges <= hi)])
    return PathRateTimeLaw(path, T, rate, elapsed)


def piecewise_z(grid: npt.ArrayLike, z: npt.ArrayLike) -> PiecewiseZTimeLaw:
    """The time law of ``z = tau_dot^2`` given at grid nodes, linear in between."""
    return PiecewiseZTimeLaw(np.asarray(grid, dtype=np.float64), np.asarray(z, dtype=np.float64))
