"""How well an execution followed its plan: pose errors, path deviation, contact, limits."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .._validate import check_array
from ..errors import InvalidInputError
from ..geometry import distances_to_polyline
from ..limits import Limits
from ..model import SliderPusher
from ..planning.verify.checks import obstacle_clearances
from .reference import Reference, wrap_angle

if TYPE_CHECKING:
    from ..planning.result import Plan

__all__ = ["ExecutionMetrics", "PlannedMotion", "count_contact_losses", "execution_metrics"]


@dataclass(frozen=True)
class ExecutionMetrics:
    """Summary of one execution against its reference.

    Attributes
    ----------
    final_position_error : float
        Distance of the slider's final position to the planned final position [m].
    final_heading_error : float
        ``|theta_s - theta_planned|`` at the end, wrapped to [0, pi] [rad].
    rms_deviation, max_deviation : float
        RMS and largest distance of the slider's centroid to the planned path, over the
        control instants [m].
    contact_losses : int
        Number of times the pusher detached from the slider.
    limit_violations : int
        Number of commands beyond the pusher's limits (0 for every controller here).
    duration : float
        Length of the execution [s].
    planned_duration : float
        The plan's T [s].
    progress : float
        Fraction of the path's arc length reached (at the nearest point of the final position).
    obstacle_contacts : int
        Recorded instants at which the slider's rectangle or the pusher's disk, at their true
        poses, touches or overlaps an obstacle (0 without obstacles).
    min_clearance : float
        The smallest signed distance of slider and pusher to any obstacle over the record
        [m] (``inf`` without obstacles); compare with the plan's ``min_planned_clearance``.
    min_planned_clearance : float
        The same along the planned path [m].
    """

    final_position_error: float
    final_heading_error: float
    rms_deviation: float
    max_deviation: float
    contact_losses: int
    limit_violations: int
    duration: float
    planned_duration: float
    progress: float
    obstacle_contacts: int = 0
    min_clearance: float = float("inf")
    min_planned_clearance: float = float("inf")

    def to_dict(self) -> dict[str, Any]:
        """The metrics as a JSON-ready mapping."""
        return {k: (v if isinstance(v, int) else float(v)) for k, v in asdict(self).items()}


def count_contact_losses(contact: npt.ArrayLike, within: npt.ArrayLike | None = None) -> int:
    """Transitions from contact to no contact in a record of ``c`` (NaN while detached).

    Without ``within`` a record that begins detached counts one. With ``within``, a mask
    of the samples where contact is expected (the pushes of a plan that switches faces),
    only a contact lost between two such samples counts: a push may begin before its touch.

    Examples
    --------
    >>> count_contact_losses([0.0, 0.1, np.nan, np.nan, 0.1, np.nan])
    2
    >>> count_contact_losses([np.nan, 0.1, 0.1, np.nan, np.nan, 0.2], within=[1, 1, 1, 0, 1, 1])
    0
    """
    c = np.asarray(contact, dtype=np.float64).ravel()
    lost = np.isnan(c)
    if within is None:
        return int(np.count_nonzero(lost[1:] & ~lost[:-1]) + (1 if lost.size and lost[0] else 0))
    inside = np.asarray(within, dtype=bool).ravel()
    return int(np.count_nonzero(inside[1:] & inside[:-1] & ~lost[:-1] & lost[1:]))


#: The most planned poses a :class:`PlannedMotion` keeps: enough for the deviation and the
#: clearances, few enough for their distance tables.
MOTION_ROWS = 4001


@dataclass(frozen=True, eq=False)
class PlannedMotion:
    """What an execution is measured against: the slider's planned poses over all its
    pushes, in the body frame, with the slider's outline, the limits and the obstacles.

    Attributes
    ----------
    poses : ndarray, shape (m, 3)
        Planned slider poses ``(x_s, y_s, theta_s)`` in order, body-frame headings.
    model : SliderPusher
        The slider in its body frame (its outline for the clearances).
    limits : Limits
    T : float
        The planned duration [s].
    obstacles : tuple of ndarray, shape (n_i, 2)
    planned_clearance : float
        The smallest clearance of slider and pusher along the plan [m] (``inf`` without
        obstacles).
    """

    poses: NDArray[np.float64]
    model: SliderPusher
    limits: Limits
    T: float
    obstacles: tuple[NDArray[np.float64], ...]
    planned_clearance: float

    @classmethod
    def of_reference(cls, reference: Reference) -> PlannedMotion:
        """The motion of one push on face 0: the reference's own poses."""
        return cls(
            reference.states[:, :3],
            reference.model,
            reference.limits,
            reference.T,
            tuple(np.asarray(o, dtype=np.float64) for o in reference.obstacles),
            float(reference.clearance.min()),
        )

    @classmethod
    def of_plan(cls, plan: Plan, time_scale: float = 1.0) -> PlannedMotion:
        """The motion of a plan of any number of pushes: its pushes' rows (at most
        :data:`MOTION_ROWS` of them, evenly spread), its duration with every push run
        slower by ``time_scale`` (transits as planned)."""
        if not plan.segments:
            return cls.of_reference(Reference.from_plan(plan))
        assert plan.trajectory is not None
        traj, scenario = plan.trajectory, plan.scenario
        rows = np.flatnonzero(traj.faces >= 0)
        rows = rows[np.unique(np.linspace(0, rows.size - 1, min(rows.size, MOTION_ROWS)).round().astype(int))]
        model = scenario.body_model()
        obstacles = tuple(np.asarray(o, dtype=np.float64) for o in scenario.obstacles)
        least = np.inf
        if obstacles:
            states = traj.states[rows]
            d_slider, d_pusher = obstacle_clearances(model, obstacles, states[:, :3], states[:, 4:6])
            least = float(min(d_slider.min(), d_pusher.min()))
        pushing = sum(s.t_end - s.t_start for s in plan.segments if s.kind == "push")
        T = plan.T + pushing * (1.0 / time_scale - 1.0)
        return cls(traj.states[rows, :3], model, scenario.pusher.limits, T, obstacles, least)

    @property
    def arc(self) -> NDArray[np.float64]:
        """Arc length along the planned poses [m], shape (m,)."""
        step = np.hypot(*np.diff(self.poses[:, :2], axis=0).T)
        return np.concatenate([[0.0], np.cumsum(step)])

    def deviation(self, points: npt.ArrayLike) -> NDArray[np.float64]:
        """Distance of each point to the planned path [m], shape (n,)."""
        return distances_to_polyline(self.poses[:, :2], points)

    def progress(self, point: npt.ArrayLike) -> float:
        """The share of the planned path's length up to its vertex nearest to ``point``;
        of the vertices within a hundredth of the slider's size of the nearest, the last
        (a path that comes back, as a turn in place does, ends where it began)."""
        arc = self.arc
        d = np.hypot(*(self.poses[:, :2] - np.asarray(point, dtype=np.float64)[:2]).T)
        near = np.flatnonzero(d <= d.min() + 0.01 * max(self.model.width, self.model.length))
        return float(arc[near[-1]] / max(arc[-1], 1e-12))

    def clearance_of(
        self, slider_poses: npt.ArrayLike, pusher_positions: npt.ArrayLike
    ) -> NDArray[np.float64]:
        """The smallest signed distance of slider and pusher to the obstacles at each pose [m]."""
        poses = np.asarray(slider_poses, dtype=np.float64).reshape(-1, 3)
        if not self.obstacles:
            return np.full(poses.shape[0], np.inf)
        d_slider, d_pusher = obstacle_clearances(self.model, self.obstacles, poses, pusher_positions)
        return np.asarray(np.minimum(d_slider.min(axis=0), d_pusher.min(axis=0)))


def execution_metrics(
    reference: Reference | PlannedMotion,
    t: npt.ArrayLike,
    slider_poses: npt.ArrayLike,
    *,
    contact_losses: int,
    limit_violations: int,
    pusher_positions: npt.ArrayLike | None = None,
) -> ExecutionMetrics:
    """Compare a slider trajectory with the reference.

    Parameters
    ----------
    reference : Reference
    t : array_like, shape (n,)
        Times [s].
    slider_poses : array_like, shape (n, 3)
        True slider poses ``(x_s, y_s, theta_s)``.
    contact_losses, limit_violations : int
        Counted by the caller (the simulator knows its detachments).
    pusher_positions : array_like, shape (n, 2), optional
        The pusher's centre at each time; with the slider poses, the obstacle clearance is
        checked (geometrically, whatever the simulator) where the reference has obstacles.

    Returns
    -------
    ExecutionMetrics
    """
    times = check_array("t", t)
    poses = check_array("slider_poses", slider_poses, last_dim=3)
    if poses.ndim != 2 or times.shape != poses.shape[:1] or times.size < 1:
        raise InvalidInputError(
            f"slider_poses: expected shape (n, 3) with one row per time, got {poses.shape} for {times.shape}"
        )
    planned = reference if isinstance(reference, PlannedMotion) else PlannedMotion.of_reference(reference)
    goal = planned.poses[-1]
    dev = planned.deviation(poses[:, :2])
    clearance = np.full(1, np.inf)
    if pusher_positions is not None and planned.obstacles:
        centres = check_array("pusher_positions", pusher_positions, last_dim=2)
        if centres.shape != (poses.shape[0], 2):
            raise InvalidInputError(
                f"pusher_positions: expected shape ({poses.shape[0]}, 2), got {centres.shape}"
            )
        clearance = planned.clearance_of(poses, centres)
    if isinstance(reference, Reference):  # along the path's own coordinate
        tau_end, _ = reference.project(poses[-1, :2])
        progress = float(reference.arc_at(tau_end)) / max(reference.length, 1e-12)
    else:
        progress = planned.progress(poses[-1])
    return ExecutionMetrics(
        final_position_error=float(np.hypot(*(poses[-1, :2] - goal[:2]))),
        final_heading_error=float(abs(wrap_angle(poses[-1, 2] - goal[2]))),
        rms_deviation=float(np.sqrt(np.mean(dev**2))),
        max_deviation=float(dev.max()),
        contact_losses=int(contact_losses),
        limit_violations=int(limit_violations),
        duration=float(times[-1] - times[0]),
        planned_duration=planned.T,
        progress=progress,
        obstacle_contacts=int(np.count_nonzero(clearance <= 0.0)),
        min_clearance=float(clearance.min()),
        min_planned_clearance=planned.planned_clearance,
    )
