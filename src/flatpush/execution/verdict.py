"""The verdict of an execution: whether the push reached its goal, and if not, why.

Every run ends with one :class:`RunStatus`, checked in this order:

``collided``
    The slider or the pusher touched an obstacle (at their true poses).
``reached``
    The slider ends within the position tolerance of the goal, and within the heading
    tolerance where the goal gives a heading.
``transit_blocked``
    Not reached, and a plan that switches faces ended early: no collision-free transit
    led the pusher from where it was to the next push.
``contact_lost``
    Not reached, and the pusher is off the slider at the end.
``stalled``
    Not reached, and the slider came to rest short of the goal: over the last second of the
    run it moved less than the position tolerance.
``timeout``
    Not reached, and the slider was still moving when the run's clock ran out.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING, Any

import numpy as np

from .._validate import check_member, check_positive
from ..model import wrap_angle

if TYPE_CHECKING:
    from ..scenario import Pose
    from .execute import Execution

__all__ = [
    "HEADING_TOLERANCE",
    "POSITION_TOLERANCE",
    "STATUSES",
    "GoalTolerance",
    "RunStatus",
    "Verdict",
    "judge",
]


class RunStatus(StrEnum):
    """How a run ended (the module's docstring says when each applies); each member equals
    its string, as ``execution.json`` and ``runs.csv`` write it."""

    REACHED = "reached"
    STALLED = "stalled"
    CONTACT_LOST = "contact_lost"
    COLLIDED = "collided"
    TIMEOUT = "timeout"
    TRANSIT_BLOCKED = "transit_blocked"


#: The values of :class:`RunStatus`.
STATUSES = tuple(s.value for s in RunStatus)

#: Default position tolerance, as a share of the slider's smaller side.
POSITION_TOLERANCE = 0.05
#: Default heading tolerance [rad], checked where the goal gives a heading.
HEADING_TOLERANCE = 0.05
#: The window at the end of a run over which a slider counts as at rest [s].
_REST_WINDOW = 1.0


@dataclass(frozen=True)
class GoalTolerance:
    """How close to the goal counts as reached.

    Attributes
    ----------
    position : float or None
        Largest distance of the slider's centroid to the goal [m]; None for
        :data:`POSITION_TOLERANCE` of the slider's smaller side.
    heading : float
        Largest heading error [rad] where the goal gives a heading.
    """

    position: float | None = None
    heading: float = HEADING_TOLERANCE

    def __post_init__(self) -> None:
        if self.position is not None:
            object.__setattr__(self, "position", check_positive("goal tolerance", self.position))
        object.__setattr__(self, "heading", check_positive("heading tolerance", self.heading))

    def position_for(self, width: float, length: float) -> float:
        """The position tolerance [m] for a slider of sides ``width`` and ``length``."""
        return self.position if self.position is not None else POSITION_TOLERANCE * min(width, length)


@dataclass(frozen=True)
class Verdict:
    """The status of a run, its reason, and the final errors against the goal.

    Attributes
    ----------
    status : RunStatus
        How the run ended; a string of :class:`RunStatus` is converted.
    reason : str
        One line that says why, with the numbers.
    position_error : float
        Final distance of the slider's centroid to the goal [m].
    heading_error : float or None
        Final heading error [rad], None where the goal gives no heading.
    position_tolerance, heading_tolerance : float
        The tolerances applied [m, rad].
    """

    status: RunStatus
    reason: str
    position_error: float
    heading_error: float | None
    position_tolerance: float
    heading_tolerance: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", check_member("status", self.status, RunStatus))

    @property
    def reached(self) -> bool:
        """Whether the goal was reached."""
        return self.status == RunStatus.REACHED

    def to_dict(self) -> dict[str, Any]:
        """The entries of ``execution.json``."""
        return {
            "status": self.status,
            "reason": self.reason,
            "goal_position_error": self.position_error,
            "goal_heading_error": self.heading_error,
            "goal_tolerance": self.position_tolerance,
            "heading_tolerance": self.heading_tolerance,
        }


def judge(
    execution: Execution, goal: Pose, width: float, length: float, tolerance: GoalTolerance | None = None
) -> Verdict:
    """The verdict of ``execution`` against the scenario's ``goal``.

    Parameters
    ----------
    execution : Execution
    goal : Pose
        The scenario's goal; its heading, where given, is checked too.
    width, length : float
        The slider's sides [m], for the default position tolerance.
    tolerance : GoalTolerance, optional

    Returns
    -------
    Verdict
    """
    tol = tolerance if tolerance is not None else GoalTolerance()
    pos_tol = tol.position_for(width, length)
    final = execution.slider[-1]
    pos_err = float(np.hypot(final[0] - goal.x, final[1] - goal.y))
    head_err = None if goal.heading is None else float(abs(wrap_angle(final[2] - goal.heading)))
    m = execution.metrics
    where = f"{pos_err:.3g} m from the goal (tolerance {pos_tol:.3g} m)"
    if head_err is not None:
        where += f", heading off by {head_err:.3g} rad (tolerance {tol.heading:.3g} rad)"
    where += f", progress {m.progress:.2f} after {m.duration:.3g} s"
    if m.obstacle_contacts > 0:
        status, reason = (
            RunStatus.COLLIDED,
            f"the slider or the pusher touched an obstacle at {m.obstacle_contacts} instant(s); {where}",
        )
    elif pos_err <= pos_tol and (head_err is None or head_err <= tol.heading):
        status, reason = RunStatus.REACHED, where
    elif execution.status == "transit_blocked":
        status, reason = RunStatus.TRANSIT_BLOCKED, f"no collision-free transit led to the next push; {where}"
    elif np.isnan(execution.contact[-1]):
        status, reason = (
            RunStatus.CONTACT_LOST,
            f"the pusher is off the slider at the end ({m.contact_losses} loss(es)); {where}",
        )
    elif _moved_at_the_end(execution) < pos_tol:
        status, reason = RunStatus.STALLED, f"the slider came to rest short of the goal; {where}"
    else:
        status, reason = RunStatus.TIMEOUT, f"the run's clock ran out with the slider still moving; {where}"
    return Verdict(status, reason, pos_err, head_err, pos_tol, tol.heading)


def _moved_at_the_end(execution: Execution) -> float:
    """How far the slider's centroid moved over the run's last :data:`_REST_WINDOW` [m]."""
    t, xy = execution.t, execution.slider[:, :2]
    recent = xy[t >= t[-1] - _REST_WINDOW]
    return float(np.max(np.hypot(*(recent - recent[-1]).T), initial=0.0))
