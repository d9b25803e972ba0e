"""A plan under way: what it plans, its deadline, its progress lines, its stage timer and
the statistics it writes.

Every stage of the planner takes the run instead of the scenario, the model, the options,
the progress callback, the statistics and the deadline one by one. The run's only
wall-clock cutoff is the user's ``PlannerOptions.time_limit``; every other stopping rule
counts iterations.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass, field
from typing import Any, Literal, TypedDict

from ..model import SliderPusher
from ..scenario import Scenario
from . import clock
from .options import PlannerOptions

__all__ = ["PlanRun", "PlanStats", "Progress", "StageTime"]

#: A progress callback: called with one line of text at each stage.
Progress = Callable[[str], None]


#: The wall times [s] that :meth:`PlanRun.stage` writes into the statistics.
StageTime = Literal[
    "wall_time_total", "wall_time_routes", "wall_time_geometric", "wall_time_timing", "wall_time_verification"
]


class PlanStats(TypedDict, total=False):
    """The statistics of a push on face 0 (``Plan.stats``, written to ``plan.json``).

    Each stage's wall time [s] (:data:`StageTime`), the candidate routes (their bounds and
    guesses' lengths), step 1's attempts on them, the method that solved the chosen path,
    its step 1 and step 2 records, and the joint stage's and the refinement's records.
    """

    wall_time_total: float
    wall_time_routes: float
    wall_time_geometric: float
    wall_time_timing: float
    wall_time_verification: float
    candidates: list[dict[str, float]]
    geometric_candidates: list[dict[str, Any]]
    method: str
    geometric: dict[str, Any]
    timing: dict[str, Any]
    joint: dict[str, Any]
    joint_classes: list[dict[str, Any]]
    refine: dict[str, Any]


@dataclass
class PlanRun:
    """A plan under way.

    Attributes
    ----------
    scenario : Scenario
    model : SliderPusher
        The scenario's model.
    options : PlannerOptions
    say : callable
        The progress callback.
    t_start : float
        The clock's time when the run started [s] (:func:`flatpush.planning.clock.now`).
    stats : dict
        The statistics it writes (``Plan.stats``): each stage's record and wall time.
    cutoff : float or None
        Where a stage has a budget of its own, the clock's time at which it stops [s]
        (:attr:`deadline`); such a stage runs on a copy of the run
        (``dataclasses.replace``), which writes the same statistics.
    """

    scenario: Scenario
    model: SliderPusher
    options: PlannerOptions
    say: Progress
    t_start: float = field(default_factory=lambda: clock.now())  # the clock a test stands in
    stats: PlanStats = field(default_factory=lambda: PlanStats())
    cutoff: float | None = None

    @property
    def deadline(self) -> float:
        """The clock's time at which the run stops [s]: the user's time limit from
        ``t_start``, or the earlier ``cutoff``."""
        end = self.t_start + self.options.time_limit
        return end if self.cutoff is None else min(end, self.cutoff)

    def late(self) -> bool:
        """Whether the run's deadline has passed."""
        return clock.now() > self.deadline

    def elapsed(self, since: float | None = None) -> float:
        """Seconds since ``since`` (a clock time), by default since the run started."""
        return clock.now() - (self.t_start if since is None else since)

    def stage(self, key: StageTime) -> AbstractContextManager[None]:
        """Time the ``with`` block: its wall time [s] goes to the statistics' ``key`` where
        the block ends, or raises."""
        return _timer(self.stats, key)  # type: ignore[arg-type]  # a StageTime key of PlanStats

    def timed_into(self, record: dict[str, Any]) -> AbstractContextManager[None]:
        """Time the ``with`` block into a stage's own ``record["wall_time"]`` [s]."""
        return _timer(record, "wall_time")


@contextmanager
def _timer(into: dict[str, Any], key: str) -> Iterator[None]:
    """The ``with`` block's wall time [s] on the planner's clock into ``into[key]``, also
    where the block raises."""
    t0 = clock.now()
    try:
        yield
    finally:
        into[key] = clock.now() - t0
