"""The reference of an execution: a planned path, its time law, the model and the limits.

:class:`Reference` tabulates everything the controllers and the metrics need along the
path coordinate tau once (states, unit-rate inputs, arc length, curvature, the planned
rate ``tau_dot`` as a function of tau) and evaluates it by interpolation, so a control
step costs a few array look-ups. By Theorem 2 the states along the path do not depend
on the timing, and by correction 4 the inputs are ``tau_dot`` times their unit-rate values:
re-timing the path online (a controller moving along it at another rate) only rescales
the inputs.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .._validate import check_array, check_fraction, check_int
from ..errors import InvalidInputError
from ..flatness import states_inputs_along_path
from ..geometry import distances_to_polyline
from ..limits import Limits
from ..model import SliderPusher, wrap_angle
from ..paths import FlatPath
from ..planning.verify.checks import obstacle_clearances
from ..timing import TimeLaw

if TYPE_CHECKING:
    from ..planning.planner import Plan
    from ..scenario import Scenario

__all__ = ["Reference", "ScaledTimeLaw", "load_plan_dir", "wrap_angle"]


@dataclass(frozen=True, eq=False)
class ScaledTimeLaw(TimeLaw):
    """A time law run slower by a constant factor: ``tau(t) = law.tau(scale t)``.

    By correction 4 every input scales with ``scale`` and every input rate with ``scale^2``,
    so a factor below 1 leaves that much margin to the velocity limits (and its square to
    the acceleration limits) for feedback.
    """

    law: TimeLaw
    scale: float
    T: float = field(init=False)

    def __post_init__(self) -> None:
        scale = check_fraction("time_scale", self.scale)
        object.__setattr__(self, "T", float(self.law.T) / scale)

    def tau(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        return self.law.tau(np.clip(check_array("t", t), 0.0, self.T) * self.scale)

    def tau_dot(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        return self.scale * self.law.tau_dot(np.clip(check_array("t", t), 0.0, self.T) * self.scale)


@dataclass(frozen=True, eq=False)
class Reference:
    """A planned push, tabulated along its path coordinate.

    Parameters
    ----------
    model : SliderPusher
        The model the plan was made with (the controller's model).
    path : FlatPath
        The slider's path zeta(tau).
    time_law : TimeLaw
        ``tau(t)`` on ``[0, T]``.
    limits : Limits
        The pusher's limits (speed, turn rate, optional accelerations).
    n_table : int
        Samples of the tables along tau (more are added at the time law's grid nodes).
    obstacles : sequence of array_like, shape (n_i, 2)
        The scenario's obstacle polygons [m] (none by default): the controllers that keep
        clear of them and the execution metrics read them.
    source : Plan, optional
        The plan this reference was made from (:meth:`from_plan`): a controller that
        replans starts from it.

    Attributes
    ----------
    tau : ndarray, shape (m,)
        The table's path coordinates, increasing.
    states : ndarray, shape (m, 7)
        ``x_s, y_s, theta_s, c, x_p, y_p, theta_p`` along the path (angles unwrapped).
    unit_inputs : ndarray, shape (m, 4)
        ``v_t, v_n, v_p, omega_p`` at unit rate ``tau_dot = 1``.
    arc : ndarray, shape (m,)
        Arc length from the start [m].
    curvature : ndarray, shape (m,)
        Signed curvature of the slider's path [1/m].
    curvature_slope : ndarray, shape (m,)
        ``d kappa / d tau`` (finite differences on the table) [1/m].
    speed : ndarray, shape (m,)
        ``|zeta'(tau)|``, metres of path per unit tau [m].
    rate : ndarray, shape (m,)
        The planned ``tau_dot`` at each tau [1/s].
    clearance : ndarray, shape (m,)
        The planned clearance: the smallest signed distance of the slider and the pusher
        to any obstacle at each tau [m] (``inf`` without obstacles).

    Examples
    --------
    >>> from flatpush.paths import example_path
    >>> from flatpush.limits import Limits
    >>> from flatpush.timing import path_time
    >>> p = example_path(1)
    >>> ref = Reference(SliderPusher(1.0, 1.0, 0.2), p, path_time(p), Limits(2.0, 2.0))
    >>> round(ref.T, 6), ref.states.shape[1]
    (20.0, 7)
    """

    model: SliderPusher
    path: FlatPath
    time_law: TimeLaw
    limits: Limits
    n_table: int = 4001
    obstacles: Sequence[npt.ArrayLike] = ()
    source: Plan | None = field(default=None, repr=False)
    tau: NDArray[np.float64] = field(init=False, repr=False)
    states: NDArray[np.float64] = field(init=False, repr=False)
    unit_inputs: NDArray[np.float64] = field(init=False, repr=False)
    arc: NDArray[np.float64] = field(init=False, repr=False)
    curvature: NDArray[np.float64] = field(init=False, repr=False)
    curvature_slope: NDArray[np.float64] = field(init=False, repr=False)
    speed: NDArray[np.float64] = field(init=False, repr=False)
    rate: NDArray[np.float64] = field(init=False, repr=False)
    clearance: NDArray[np.float64] = field(init=False, repr=False)
    _retimed: dict[float, Reference] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.model, SliderPusher):
            raise InvalidInputError(f"model: expected a SliderPusher, got {self.model!r}")
        if not isinstance(self.path, FlatPath):
            raise InvalidInputError(f"path: expected a FlatPath, got {self.path!r}")
        if not isinstance(self.time_law, TimeLaw):
            raise InvalidInputError(f"time_law: expected a TimeLaw, got {self.time_law!r}")
        n = check_int("n_table", self.n_table, 16)
        lo, hi = self.path.domain
        tau = np.linspace(lo, hi, n)
        grid = getattr(self.time_law, "grid", None)
        if grid is not None:
            tau = np.union1d(tau, np.clip(np.asarray(grid, dtype=np.float64), lo, hi))
        states, inputs = states_inputs_along_path(self.model, self.path.derivatives(tau), np.ones_like(tau))
        states[:, 2] = np.unwrap(states[:, 2])
        states[:, 6] = np.unwrap(states[:, 6])
        # The planned rate as a function of tau: sample the time law densely in time.
        t = np.linspace(0.0, self.T, max(4 * n, 2001))
        tau_t, rate_t = self.time_law.tau(t), self.time_law.tau_dot(t)
        keep = np.concatenate([[True], np.diff(tau_t) > 0])
        rate = np.interp(tau, tau_t[keep], rate_t[keep])
        curvature = self.path.curvature(tau)
        obstacles = tuple(
            check_array(f"obstacles[{i}]", poly, last_dim=2) for i, poly in enumerate(self.obstacles)
        )
        object.__setattr__(self, "obstacles", obstacles)
        for name, value in (
            ("tau", tau),
            ("states", states),
            ("unit_inputs", inputs),
            ("arc", self.path.arc_length(tau)),
            ("curvature", curvature),
            ("curvature_slope", np.gradient(curvature, tau)),
            ("speed", self.path.speed(tau)),
            ("rate", rate),
            ("clearance", self.clearance_of(states[:, :3], states[:, 4:6])),
        ):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    # -- construction --------------------------------------------------------------------
    @classmethod
    def from_plan(cls, plan: Plan, n_table: int = 4001) -> Reference:
        """The reference of a successful :class:`~flatpush.planning.planner.Plan`."""
        if not plan.success or plan.path is None or plan.time_law is None:
            raise InvalidInputError(
                f"plan: expected a successful plan with a path and a time law, got status '{plan.status}'"
            )
        s = plan.scenario
        return cls(s.model(), plan.path, plan.time_law, s.pusher.limits, n_table, s.obstacles, plan)

    @classmethod
    def from_plan_dir(cls, directory: str | os.PathLike[str], n_table: int = 4001) -> Reference:
        """Read ``plan.json`` from a directory written by ``flatpush plan`` (or the file itself)."""
        return load_plan_dir(directory, n_table)[0]

    @property
    def time_scale(self) -> float:
        """The factor the plan's time law runs slower by (1 as planned)."""
        return float(self.time_law.scale) if isinstance(self.time_law, ScaledTimeLaw) else 1.0

    def retimed(self, time_scale: float) -> Reference:
        """The same path run slower: the time law scaled by ``time_scale`` in (0, 1]."""
        scale = check_fraction("time_scale", time_scale)
        if scale == 1.0:
            return self
        if scale not in self._retimed:  # kept, so that controllers can cache their designs
            law = ScaledTimeLaw(self.time_law, scale)
            self._retimed[scale] = Reference(
                self.model, self.path, law, self.limits, self.n_table, self.obstacles, self.source
            )
        return self._retimed[scale]

    # -- evaluation ----------------------------------------------------------------------
    def clearance_of(
        self, slider_poses: npt.ArrayLike, pusher_positions: npt.ArrayLike
    ) -> NDArray[np.float64]:
        """The smallest signed distance of slider and pusher to the obstacles [m].

        Parameters
        ----------
        slider_poses : array_like, shape (n, 3)
            ``(x_s, y_s, theta_s)``.
        pusher_positions : array_like, shape (n, 2)

        Returns
        -------
        ndarray, shape (n,)
            Negative where either overlaps an obstacle; ``inf`` without obstacles.
        """
        poses = np.asarray(slider_poses, dtype=np.float64).reshape(-1, 3)
        if not self.obstacles:
            return np.full(poses.shape[0], np.inf)
        d_slider, d_pusher = obstacle_clearances(self.model, self.obstacles, poses, pusher_positions)
        return np.minimum(d_slider.min(axis=0), d_pusher.min(axis=0))

    @property
    def T(self) -> float:
        """Planned duration [s]."""
        return float(self.time_law.T)

    @property
    def length(self) -> float:
        """Arc length of the path [m]."""
        return float(self.arc[-1])

    @property
    def domain(self) -> tuple[float, float]:
        """The path coordinate's interval."""
        return float(self.tau[0]), float(self.tau[-1])

    def _interp(self, tau: npt.ArrayLike, table: NDArray[np.float64]) -> NDArray[np.float64]:
        x = np.clip(check_array("tau", tau), self.tau[0], self.tau[-1])
        if table.ndim == 1:
            return np.interp(x, self.tau, table)
        out = np.empty((*x.shape, table.shape[1]))
        for j in range(table.shape[1]):
            out[..., j] = np.interp(x, self.tau, table[:, j])
        return out

    def states_at(self, tau: npt.ArrayLike) -> NDArray[np.float64]:
        """States ``x_s, y_s, theta_s, c, x_p, y_p, theta_p`` at path coordinates, shape (..., 7)."""
        return self._interp(tau, self.states)

    def unit_inputs_at(self, tau: npt.ArrayLike) -> NDArray[np.float64]:
        """Inputs ``v_t, v_n, v_p, omega_p`` at unit rate, shape (..., 4)."""
        return self._interp(tau, self.unit_inputs)

    def rate_at(self, tau: npt.ArrayLike) -> NDArray[np.float64]:
        """The planned ``tau_dot`` at path coordinates [1/s]."""
        return self._interp(tau, self.rate)

    def arc_at(self, tau: npt.ArrayLike) -> NDArray[np.float64]:
        """Arc length at path coordinates [m]."""
        return self._interp(tau, self.arc)

    def curvature_at(self, tau: npt.ArrayLike) -> NDArray[np.float64]:
        """Signed curvature at path coordinates [1/m]."""
        return self._interp(tau, self.curvature)

    def tau_at_time(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        """The planned path coordinate at times ``t`` [s] (clipped to [0, T])."""
        return np.asarray(self.time_law.tau(t), dtype=np.float64)

    def states_at_time(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        """Planned states at times ``t`` [s], shape (..., 7)."""
        return self.states_at(self.tau_at_time(t))

    def inputs_at_time(self, t: npt.ArrayLike) -> NDArray[np.float64]:
        """Planned inputs ``v_t, v_n, v_p, omega_p`` at times ``t`` [s], shape (..., 4)."""
        rate = np.asarray(self.time_law.tau_dot(t), dtype=np.float64)
        return self.unit_inputs_at(self.tau_at_time(t)) * rate[..., None]

    def mean_inputs(self, t0: float, t1: float, n: int = 9) -> NDArray[np.float64]:
        """Mean of the planned ``(v_p, omega_p)`` over ``[t0, t1]`` (Simpson's rule), shape (2,).

        The mean turn rate makes the pusher's heading change over the interval exact, so a
        zero-order hold of the means follows the plan better than one of point samples.
        """
        n = n + 1 - n % 2
        ts = np.linspace(t0, t1, n)
        w = np.ones(n)
        w[1:-1:2], w[2:-1:2] = 4.0, 2.0
        u = self.inputs_at_time(ts)[:, 2:]
        return np.asarray(w @ u / w.sum(), dtype=np.float64)

    def project(
        self, point: npt.ArrayLike, tau_guess: float | None = None, window: float | None = None
    ) -> tuple[float, float]:
        """The nearest point of the path to ``point``: its tau and the distance [m].

        Parameters
        ----------
        point : array_like, shape (2,)
            A position [m].
        tau_guess : float, optional
            Search only within ``window`` metres of arc length around this coordinate.
        window : float, optional
            Half width of the search window [m]; by default two slider lengths.

        Returns
        -------
        (float, float)
            ``tau`` of the nearest point and the distance to it.
        """
        p = check_array("point", point)
        xy = self.states[:, :2]
        if tau_guess is None:
            lo, hi = 0, self.tau.size
        else:
            half = 2.0 * (self.model.length + self.model.width) if window is None else float(window)
            s0 = float(np.interp(tau_guess, self.tau, self.arc))
            lo = int(np.searchsorted(self.arc, s0 - half, side="left"))
            hi = int(np.searchsorted(self.arc, s0 + half, side="right"))
            lo, hi = max(lo - 1, 0), min(hi + 1, self.tau.size)
        seg_a, seg_b = xy[lo : hi - 1], xy[lo + 1 : hi]
        if seg_a.shape[0] == 0:
            d = float(np.hypot(*(xy[lo] - p)))
            return float(self.tau[lo]), d
        d_ab = seg_b - seg_a
        len2 = np.einsum("ij,ij->i", d_ab, d_ab)
        with np.errstate(invalid="ignore", divide="ignore"):
            w = np.where(len2 > 0, np.einsum("ij,ij->i", p - seg_a, d_ab) / len2, 0.0)
        w = np.clip(w, 0.0, 1.0)
        foot = seg_a + w[:, None] * d_ab
        dist = np.hypot(foot[:, 0] - p[0], foot[:, 1] - p[1])
        i = int(np.argmin(dist))
        tau = self.tau[lo + i] + w[i] * (self.tau[lo + i + 1] - self.tau[lo + i])
        return float(tau), float(dist[i])

    def deviation(self, points: npt.ArrayLike) -> NDArray[np.float64]:
        """Distance of each point to the path (the planned polyline, finely sampled) [m].

        Parameters
        ----------
        points : array_like, shape (n, 2)

        Returns
        -------
        ndarray, shape (n,)
        """
        p = check_array("points", points, last_dim=2).reshape(-1, 2)
        xy = self.states[:: max(1, self.tau.size // 2000), :2]
        if not np.array_equal(xy[-1], self.states[-1, :2]):
            xy = np.vstack([xy, self.states[-1:, :2]])
        return distances_to_polyline(xy, p)


def load_plan_dir(directory: str | os.PathLike[str], n_table: int = 4001) -> tuple[Reference, Scenario]:
    """The reference and the scenario of a saved plan.

    Parameters
    ----------
    directory : str or path
        A directory written by ``flatpush plan -o DIR`` (holding ``plan.json``), or the
        ``plan.json`` file itself.
    n_table : int
        Samples of the reference tables.

    Returns
    -------
    (Reference, Scenario)
    """
    from ..planning.result import Plan

    saved = Plan.load(directory)
    return Reference.from_plan(saved, n_table), saved.scenario
