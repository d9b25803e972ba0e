"""Replanning from a moved start, warm-started from the previous plan.

Inside a control loop the slider rarely is where the plan says; a new plan from where it is
should cost a fraction of a plan from scratch. :func:`replan` keeps the previous plan's
spline and route: it moves the spline's start onto the new start (the displacement fading
out over the first control points), runs the joint stage from there, times the result
exactly and verifies it like any plan. Where that fails (the start moved too far for the
old route, say), it plans from scratch.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._threads import one_blas_thread
from .._validate import check_finite
from ..errors import InvalidInputError
from ..paths import BSplinePath
from ..scenario import Pose, Scenario
from ..trajectory import sampled_push
from . import clock
from .joint.stage import solve_joint
from .obstacles import Obstacles
from .options import PlannerOptions
from .path.problem import DEGREE
from .planner import Plan, plan, pose_problem
from .result import PlanStatus
from .routes.guesses import step1_problem
from .run import Progress
from .verify.checks import PushReplay
from .verify.timed import time_and_verify

__all__ = ["moved_start", "replan"]

#: The start's displacement fades out over this share of the control points.
FADE = 0.3


def moved_start(scenario: Scenario, start: Pose) -> Scenario:
    """``scenario`` with another start pose (its record too)."""
    raw = dict(scenario.raw)
    raw["start"] = scenario.file_pose(start)
    return replace(scenario, start=start, raw=raw)


def _as_pose(start: Pose | tuple[float, ...] | Any) -> Pose:
    if isinstance(start, Pose):
        return start
    try:
        values = [check_finite(f"start[{k}]", v) for k, v in enumerate(start)]
    except TypeError:
        values = []
    if len(values) not in (2, 3):
        raise InvalidInputError(f"start: expected a Pose or (x, y[, heading]), got {start!r}")
    return Pose(*values)


def _warm_points(path: BSplinePath, start: NDArray[np.float64]) -> NDArray[np.float64]:
    """The previous path's control points with its start moved to ``start``, the shift
    fading out linearly over the first :data:`FADE` of them."""
    P = path.control_points.copy()
    n = P.shape[0]
    fade = max(2, int(np.ceil(FADE * n)))
    weight = np.clip(1.0 - np.arange(n) / fade, 0.0, 1.0)
    return P + weight[:, None] * (start - P[0])[None, :]


def replan(
    previous: Plan,
    start: Pose | tuple[float, ...],
    options: PlannerOptions | None = None,
    progress: Progress | None = None,
) -> Plan:
    """A plan of ``previous``'s scenario from another start, warm-started from ``previous``.

    Parameters
    ----------
    previous : Plan
        A successful plan of the scenario.
    start : Pose or (x, y) or (x, y, heading)
        The new start [m, m, rad]; a heading only where the scenario gives one.
    options : PlannerOptions, optional
        As for :func:`~flatpush.planning.planner.plan` (also for the plan from scratch
        that a failed warm start falls back to).
    progress : callable, optional

    Returns
    -------
    Plan
        ``stats['replan']`` says whether the warm start gave it (``'warm'``) or a plan from
        scratch did (``'cold'``), and why.

    Examples
    --------
    >>> import flatpush as fp
    >>> first = fp.plan(fp.load_scenario("examples/scenarios/two-blocks.yaml"))  # doctest: +SKIP
    >>> again = fp.replan(first, (0.3, -0.2))  # doctest: +SKIP
    """
    with one_blas_thread():
        return _replan(previous, start, options, progress)


def _replan(
    previous: Plan,
    start: Pose | tuple[float, ...],
    options: PlannerOptions | None,
    progress: Progress | None,
) -> Plan:
    """:func:`replan` on one BLAS thread."""
    if isinstance(previous, Plan) and previous.segments:
        raise InvalidInputError(
            f"previous: expected a plan of one push, got one that switches faces ({previous.extent}); "
            "plan it again with flatpush.plan"
        )
    if not isinstance(previous, Plan) or not previous.success or previous.path is None:
        raise InvalidInputError("previous: expected a successful Plan")
    if options is not None and not isinstance(options, PlannerOptions):
        raise InvalidInputError(f"options: expected PlannerOptions, got {type(options).__name__}")
    if previous.scenario.margins.limits > 0.0:  # as in plan(): the margined limits are the problem
        inner = replace(previous, scenario=previous.scenario.for_planning())
        return replace(_replan(inner, start, options, progress), scenario=previous.scenario)
    opts = options or PlannerOptions()
    say = progress or (lambda _msg: None)
    t0 = clock.now()
    pose = _as_pose(start)
    scenario = moved_start(previous.scenario, pose)
    model = scenario.model()

    def cold(why: str) -> Plan:
        say(f"replan: {why}; planning from scratch")
        result = plan(scenario, opts, progress)
        result.stats["replan"] = {"mode": "cold", "reason": why, "wall_time": clock.now() - t0}
        return result

    why = pose_problem("start", scenario.start, scenario, model)
    if why is not None:
        return plan(scenario, opts, progress)  # reports the infeasible start
    old = previous.path
    problem = step1_problem(
        scenario,
        model,
        Obstacles.from_vertices(list(scenario.obstacles)),
        old.control_points.shape[0],
        opts,
        knots=old.knots,
    )
    warm = BSplinePath(old.knots, _warm_points(old, pose.position), DEGREE)
    assert previous.time_law is not None
    result = solve_joint(
        problem, warm, scenario.pusher.limits, previous.time_law, deadline=t0 + opts.time_limit
    )
    outcome = time_and_verify(scenario, model, result.path, problem, opts.n_timing).verified
    if outcome is None:
        return cold(f"the warm start gave no verified path ({result.status})")
    wall = clock.now() - t0
    say(
        f"replan: warm start, {result.status} in {result.iterations} iterations, T = {outcome.T:.4f} s ({wall:.3f} s)"
    )
    stats: dict[str, Any] = {
        "replan": {
            "mode": "warm",
            "status": result.status,
            "iterations": result.iterations,
            "wall_time": wall,
        },
        "wall_time_total": wall,
    }
    trajectory, replay = sampled_push(model, outcome.path, outcome.law, opts.sampling)
    return Plan(
        True,
        PlanStatus.SUCCESS,
        f"planned a push of {outcome.path.length:.3f} m in T = {outcome.T:.4f} s",
        outcome.T,
        scenario,
        trajectory=trajectory,
        path=outcome.path,
        initial_path=warm,
        timing=outcome.timing,
        time_law=outcome.law,
        verification=replace(outcome.report, replay=(PushReplay(0, 0.0, outcome.T, replay),)),
        stats=stats,
    )
