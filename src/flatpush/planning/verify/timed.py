"""A path with its exact timing and its independent verification: what every stage of the
planner produces and compares."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ...model import SliderPusher
from ...paths import BSplinePath
from ...scenario import Scenario
from ...timing import PiecewiseZTimeLaw
from .. import clock
from ..path.problem import GeometricOptions, GeometricProblem
from ..timing.fastest import fastest_timing
from ..timing.optimal import TimingResult
from .checks import Check, VerificationReport, verify

__all__ = [
    "Timed",
    "TimedOutcome",
    "clearance_margin",
    "contact_margin",
    "fine_samples",
    "repair_margins",
    "time_and_verify",
    "verified_with_repairs",
]


@dataclass(frozen=True, eq=False)
class Timed:
    """A path, timed by step 2 and verified.

    Attributes
    ----------
    path : BSplinePath
    problem : GeometricProblem
        The problem whose spline and grid the path lives on (its grid, cut in ten, is the
        verification's).
    timing : TimingResult
        Step 2's node-wise optimum.
    law : PiecewiseZTimeLaw
        The time law after step 2's slow-down between the nodes.
    scale : float
        That slow-down (>= 1).
    report : VerificationReport
    wall_time_timing, wall_time_verification : float
        Seconds spent in step 2 and in the verification.
    """

    path: BSplinePath
    problem: GeometricProblem
    timing: TimingResult
    law: PiecewiseZTimeLaw
    scale: float
    report: VerificationReport
    wall_time_timing: float = 0.0
    wall_time_verification: float = 0.0

    @property
    def T(self) -> float:
        """The duration [s]."""
        return self.law.T

    @property
    def ok(self) -> bool:
        """Whether verification passed."""
        return self.report.ok


@dataclass(frozen=True)
class TimedOutcome:
    """What :func:`time_and_verify` gives: step 2's result, and the path timed and verified
    where step 2 found a timing.

    Attributes
    ----------
    timing : TimingResult
        Step 2's node-wise result, failed or not.
    timed : Timed or None
        The timed and verified path; None where step 2 failed.
    """

    timing: TimingResult
    timed: Timed | None = None

    @property
    def ok(self) -> bool:
        """Whether the path was timed and passed the verification."""
        return self.timed is not None and self.timed.ok

    @property
    def verified(self) -> Timed | None:
        """The timed path where it passed the verification, else None."""
        return self.timed if self.ok else None

    @property
    def failure(self) -> str | None:
        """Why the path is not timed and verified, in one line; None where it is."""
        if self.timed is None:
            return f"step 2 (timing) failed: {self.timing.message}"
        return self.timed.report.failure


def fine_samples(grid: NDArray[np.float64], factor: int = 10) -> NDArray[np.float64]:
    """Every cell of a solver grid cut into ``factor``: the verification's path samples."""
    frac = np.arange(factor) / factor
    return np.append((grid[:-1, None] + np.diff(grid)[:, None] * frac[None, :]).ravel(), grid[-1])


def time_and_verify(
    scenario: Scenario, model: SliderPusher, path: BSplinePath, problem: GeometricProblem, n_timing: int
) -> TimedOutcome:
    """Step 2 on ``n_timing`` cells and the verification of a path.

    The geometry is verified on the problem's grid with every cell cut in ten, the limits
    on ``10 n_timing + 1`` time samples.
    """
    t0 = clock.now()
    timing, law, scale = fastest_timing(model, path, scenario.pusher.limits, n_timing)
    if law is None:
        return TimedOutcome(timing)
    t1 = clock.now()
    report = verify(scenario, path, law, fine_samples(problem.tau), 10 * n_timing + 1)
    return TimedOutcome(timing, Timed(path, problem, timing, law, scale, report, t1 - t0, clock.now() - t1))


def clearance_margin(margin: float, misses: list[Check], model: SliderPusher) -> float:
    """``margin`` [m] grown by twice the deepest clearance miss, plus 1e-3 of the slider's size."""
    return margin + 2.0 * max(c.limit - c.worst for c in misses) + 1e-3 * max(model.width, model.length)


def contact_margin(margin: float, misses: list[Check]) -> float:
    """The contact margin (a share of the contact range's ends) grown by the largest
    relative excess of ``|c|`` over its bound, plus 0.01, and at most 0.5."""
    over = max(c.worst / c.limit - 1.0 for c in misses)
    return min(0.5, margin + over + 0.01)


def repair_margins(
    options: GeometricOptions, failures: Sequence[Check], model: SliderPusher
) -> GeometricOptions | None:
    """The margins with which a path is solved again on the same grid where the
    verification finds it missing its contact bound or its clearance between grid points;
    None where it misses neither.

    The contact comes first: the pusher's position follows from ``c``, so while ``c`` is
    out of bounds the clearances are not those of the repaired path.
    """
    contact = [c for c in failures if c.kind == "max" and "contact" in c.name]
    if contact:
        return replace(options, contact_margin=contact_margin(options.contact_margin, contact))
    clearance = [c for c in failures if c.kind == "min" and "clearance" in c.name]
    if clearance:
        return replace(options, clearance_margin=clearance_margin(options.clearance_margin, clearance, model))
    return None


def verified_with_repairs(
    scenario: Scenario,
    model: SliderPusher,
    problem: GeometricProblem,
    solve: Callable[[GeometricProblem, int], BSplinePath | None],
    n_timing: int,
    repairs: int,
    heard: Callable[[GeometricProblem, TimedOutcome], None] | None = None,
) -> Timed | None:
    """A path solved on ``problem``, timed on ``n_timing`` cells and verified; solved
    again with margins where it misses its contact bound or its clearance between grid
    points (:func:`repair_margins`, up to ``repairs`` times).

    A minimum-time path runs close to its bounds, so it can miss one between the grid
    points that its solver sees. ``solve(problem, repair)`` gives the path of ``problem``
    in round ``repair`` (0 first), or None where its budget is spent or it has none;
    ``heard(problem, outcome)``, where given, sees each round's outcome. None where no
    verified path comes out.
    """
    for repair in range(repairs + 1):
        path = solve(problem, repair)
        if path is None:
            return None
        outcome = time_and_verify(scenario, model, path, problem, n_timing)
        if heard is not None:
            heard(problem, outcome)
        timed = outcome.timed
        if timed is None or timed.ok:
            return timed
        margins = repair_margins(problem.options, timed.report.failures, model)
        if margins is None:
            return None
        problem = replace(problem, options=margins)
    return None
