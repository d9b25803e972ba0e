"""How well an execution followed its plan: pose errors, path deviation, contact, limits."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .._validate import check_array
from ..errors import InvalidInputError
from .reference import Reference, wrap_angle

__all__ = ["ExecutionMetrics", "count_contact_losses", "execution_metrics"]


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


def count_contact_losses(contact: npt.ArrayLike) -> int:
    """Transitions from contact to no contact in a record of ``c`` (NaN while detached).

    Examples
    --------
    >>> count_contact_losses([0.0, 0.1, np.nan, np.nan, 0.1, np.nan])
    2
    """
    c = np.asarray(contact, dtype=np.float64).ravel()
    lost = np.isnan(c)
    return int(np.count_nonzero(lost[1:] & ~lost[:-1]) + (1 if lost.size and lost[0] else 0))


def execution_metrics(
    reference: Reference,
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
    goal = reference.states[-1]
    dev = reference.deviation(poses[:, :2])
    tau_end, _ = reference.project(poses[-1, :2])
    clearance = np.full(1, np.inf)
    if pusher_positions is not None and reference.obstacles:
        centres = check_array("pusher_positions", pusher_positions, last_dim=2)
        if centres.shape != (poses.shape[0], 2):
            raise InvalidInputError(
                f"pusher_positions: expected shape ({poses.shape[0]}, 2), got {centres.shape}"
            )
        clearance = reference.clearance_of(poses, centres)
    return ExecutionMetrics(
        final_position_error=float(np.hypot(*(poses[-1, :2] - goal[:2]))),
        final_heading_error=float(abs(wrap_angle(poses[-1, 2] - goal[2]))),
        rms_deviation=float(np.sqrt(np.mean(dev**2))),
        max_deviation=float(dev.max()),
        contact_losses=int(contact_losses),
        limit_violations=int(limit_violations),
        duration=float(times[-1] - times[0]),
        planned_duration=reference.T,
        progress=float(reference.arc_at(tau_end)) / max(reference.length, 1e-12),
        obstacle_contacts=int(np.count_nonzero(clearance <= 0.0)),
        min_clearance=float(clearance.min()),
        min_planned_clearance=float(reference.clearance.min()),
    )
