"""The planner: shortest collision-free flat path, its fastest timing, then both together.

``plan(scenario)`` runs, in order:

1. feasibility checks of the start and goal poses (clear messages when a pose collides);
2. candidate routes: visibility graphs of the obstacles inflated by the slider's inscribed
   radius (the least any route needs) and by its full reach (room to turn), grouped by
   homotopy class (:mod:`flatpush.planning.routes.guesses`, :mod:`flatpush.planning.routes.visibility`);
3. step 1 on the candidates, shortest first, until no remaining class can beat the best
   path found (:mod:`flatpush.planning.path.shortest`, or :mod:`flatpush.planning.path.problem`
   with ``method='ipopt'``); by default, IPOPT's step 1 then on every candidate that SCP
   failed on and that could still beat the shortest path;
4. step 2, the time-optimal timing under the pusher's limits
   (:mod:`flatpush.planning.timing.optimal`), slowed down where the fine check finds a limit
   exceeded between grid nodes (all inputs scale with ``tau_dot``);
5. verification on grids ten times finer than the solvers' (:mod:`flatpush.planning.verify.checks`);
   where the geometry fails, step 1 is solved again with a larger margin;
6. the joint stage (:mod:`flatpush.planning.joint.stage`): path and timing together for minimum
   time, on finer splines, from the two-step plan; its paths are timed by step 2 and
   verified like the two-step one, and the fastest verified plan is kept.

The result is a :class:`Plan`; ``success`` is True only when verification passed. Its
trajectory is sampled as ``PlannerOptions.sampling`` says, by default as finely as a
replay of eq. (dk) from row to row needs (:func:`~flatpush.trajectory.sampled_push`). The
whole plan runs within ``PlannerOptions.time_limit``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray

from .._threads import one_blas_thread
from ..errors import InvalidInputError
from ..model import SliderPusher
from ..paths import BSplinePath
from ..scenario import Pose, Scenario
from ..timing import PiecewiseZTimeLaw
from ..trajectory import sampled_push
from . import clock
from .faces.search import plan_faces
from .joint.stage import JointResult, solve_joint
from .obstacles import Obstacles, polygon_array
from .options import PlannerOptions
from .path.problem import GeometricProblem, GeometricResult, solve_geometric, subdivided
from .path.shortest import solve_shortest
from .result import Plan, PlanStatus
from .routes.guesses import ROOMS, Candidate, InitialGuess, candidates, has_heading, initial_guess
from .run import PlanRun, PlanStats, Progress
from .timing.fastest import graded_grid
from .timing.optimal import optimal_timing
from .verify.checks import PushReplay, signed_distance
from .verify.timed import Timed, TimedOutcome, clearance_margin, time_and_verify, verified_with_repairs

__all__ = ["JOINT_GAIN", "Plan", "PlannerOptions", "plan"]

#: The joint stage goes on to a finer spline only where the last one shortened the push by
#: at least this fraction.
JOINT_GAIN = 0.01


def _step1(
    problem: GeometricProblem,
    start: NDArray[np.float64],
    method: str,
    longest: float = np.inf,
    deadline: float = float("inf"),
) -> GeometricResult:
    """Step 1 of ``problem`` from ``start`` control points, by the given method."""
    if method == "scp":
        return solve_shortest(problem, start, longest=longest, deadline=deadline)
    return solve_geometric(problem, start, longest=longest, deadline=deadline)


def _footprint_points(model: SliderPusher, x: float, y: float, heading: NDArray[np.float64]) -> Any:
    """Slider outlines and pusher disks (contact at the foot, c = 0) for several headings."""
    corners = model.outline_at(np.full_like(heading, x), np.full_like(heading, y), heading)
    sliders = shapely.polygons(corners)
    pusher = np.column_stack([x + model.alpha * np.sin(heading), y - model.alpha * np.cos(heading)])
    disks = shapely.buffer(shapely.points(pusher), max(model.pusher_radius, 1e-9), quad_segs=16)
    return sliders, disks


def pose_problem(name: str, pose: Pose, scenario: Scenario, model: SliderPusher) -> str | None:
    """Why a start or goal pose is infeasible, or None."""
    point = shapely.Point(pose.x, pose.y)
    polygons = polygon_array(scenario.obstacles)
    inside = np.flatnonzero(shapely.covers(polygons, point))
    if inside.size:
        return f"{name} is inside obstacle {int(inside[0])}"
    headings = np.array([pose.heading]) if pose.heading is not None else np.linspace(-np.pi, np.pi, 73)[:-1]
    sliders, disks = _footprint_points(model, pose.x, pose.y, headings)
    free = np.ones(headings.size, dtype=bool)
    blocking = -1
    # only obstacles within the footprint's reach (and the clearance) can touch it
    reach = model.circumradius + model.alpha + model.pusher_radius
    near = np.flatnonzero(shapely.distance(polygons, point) < reach + scenario.clearance)
    for i in near.tolist():
        obstacle = polygons[i]
        d = np.minimum(signed_distance(sliders, obstacle), signed_distance(disks, obstacle))
        hit = d < scenario.clearance
        if np.any(hit & free) and blocking < 0:
            blocking = i
        free &= ~hit
    if scenario.workspace is not None:
        w = scenario.workspace
        box = shapely.box(w.xmin, w.ymin, w.xmax, w.ymax).buffer(-scenario.clearance, join_style="mitre")
        inside = np.asarray(shapely.covers(box, sliders)) & np.asarray(shapely.covers(box, disks))
        if not np.any(free & inside) and np.any(free):
            return f"{name} pose does not fit inside the workspace"
        free &= inside
    if not np.any(free):
        which = f"obstacle {blocking}" if blocking >= 0 else "the workspace boundary"
        if pose.heading is None:
            return f"{name} pose collides with {which} for every heading"
        return f"{name} pose collides with {which}"
    return None


# step-2 failures that a finer step-1 grid repairs: the path stops or reverses between points
_DEFECTS_BETWEEN_POINTS = ("requires_pulling", "singular_path")


def _solve_candidate(
    scenario: Scenario,
    model: SliderPusher,
    obstacles: Obstacles,
    candidate: Candidate,
    options: PlannerOptions,
    room: float = 1.0,
    longest: float = np.inf,
    deadline: float = float("inf"),
) -> tuple[GeometricResult, InitialGuess]:
    """Step 1 from a candidate route's initial guess (:func:`~flatpush.planning.routes.guesses.initial_guess`):
    the result and the guess (``longest``: the length of the shortest path solved so far,
    see :func:`~flatpush.planning.path.shortest.solve_shortest`)."""
    guess = initial_guess(scenario, model, obstacles, candidate, options, room=room)
    return _step1(guess.problem, guess.path.control_points, options.method, longest, deadline), guess


def _timed_and_repaired(
    run: PlanRun, method: str, geo: GeometricResult, guess: InitialGuess, t0: float
) -> tuple[GeometricResult, Timed] | Plan:
    """Step 2 and the verification of a step-1 result, repaired where it fails between grid
    points; the failed plan where step 2 or a repair's step 1 fails.

    A repair solves step 1 again by ``method`` from the last path, on a grid twice as
    fine, with margins on what was missed (up to ``max_repairs`` times). ``t0`` is when
    step 1 started.
    """
    opts, stats, say = run.options, run.stats, run.say
    problem = guess.problem
    for repair in range(opts.max_repairs + 1):
        stats["wall_time_geometric"] = run.elapsed(t0)
        with run.stage("wall_time_timing"):
            outcome = time_and_verify(run.scenario, run.model, geo.path, problem, opts.n_timing)
        last = repair == opts.max_repairs or run.late()
        timed = outcome.timed
        if timed is None:
            if outcome.timing.status not in _DEFECTS_BETWEEN_POINTS or last:
                return _failed(
                    run,
                    PlanStatus.TIMING_FAILED,
                    str(outcome.failure),
                    path=geo.path,
                    initial_path=guess.path,
                    geometric=geo,
                    timing=outcome.timing,
                )
            # the path stops or turns back between grid points, where c grows without bound
            clearance, contact_over = [], np.inf
            reason = f"step 2 (timing): {outcome.timing.message}"
        else:
            stats["wall_time_timing"] = timed.wall_time_timing
            stats["wall_time_verification"] = timed.wall_time_verification
            say(
                f"step 2 (timing): {timed.timing.method}, T = {timed.T:.4f} s ({timed.wall_time_timing:.2f} s)"
            )
            misses = [c for c in timed.report.failures if "clearance" in c.name or "contact" in c.name]
            if timed.ok or not misses or last:
                return geo, timed
            contact = [c for c in misses if c.kind == "max"]
            # the pusher's position follows from c: while c is out of bounds, the clearances
            # are not those of the repaired path, so the contact is repaired first
            clearance = [] if contact else [c for c in misses if c.kind == "min"]
            contact_over = max((c.worst / c.limit - 1.0 for c in contact), default=0.0)
            reason = f"verification: {misses[0].name} missed ({misses[0].worst:.4g} vs {misses[0].limit:.4g})"
        margin = problem.options.clearance_margin
        if clearance:
            margin = clearance_margin(margin, clearance, run.model)
        contact_margin = problem.options.contact_margin
        if contact_over > 0.0:
            # c peaks between the grid points, an interpolation error that the twice finer
            # grid quarters (h^2): the margin takes the rest. Beyond twice the bound the path
            # is close to singular there, and only the finer grid helps
            grow = 0.25 * contact_over if contact_over <= 1.0 else 0.0
            contact_margin = min(0.5, contact_margin + grow + 0.01)
        say(
            f"{reason}; re-solving step 1 on a finer grid (clearance margin {margin:.2e} m, "
            f"contact margin {contact_margin:.3f})"
        )
        t0 = clock.now()
        singular = contact_over > 1.0
        finer = replace(
            problem.options,
            n_grid=2 * problem.options.n_grid,
            clearance_margin=margin,
            contact_margin=contact_margin,
            # near-singular between the points: keep the tangent from swinging there
            tangent_rows=problem.options.tangent_rows or singular,
        )
        problem = replace(problem, options=finer)
        # a near-singular path is no start: from the initial guess then
        start = guess.path.control_points if singular else geo.path.control_points
        geo = _step1(problem, start, method, deadline=run.deadline)
        if not geo.success:
            return _failed(
                run,
                PlanStatus.GEOMETRIC_FAILED,
                f"step 1 (geometric) failed while repairing the path between grid points: {geo.status}",
            )
    raise AssertionError("unreachable: the last repair round returns")


@dataclass(frozen=True)
class _JointSettings:
    """How one joint solve runs: see :func:`~flatpush.planning.joint.stage.solve_joint`."""

    first_decrease: float = 0.0
    tol: float = 1e-5
    per_cell: int = 1
    n_timing: int = 1000  # step 2's cells for the result


def _joint_attempt(
    run: PlanRun, problem: GeometricProblem, best: Timed, record: dict[str, Any], settings: _JointSettings
) -> Timed | None:
    """The joint stage on ``problem``'s spline from the best plan, timed and verified
    (:func:`_verified_joint`). None where no verified path comes out."""
    result = solve_joint(
        problem,
        problem.fit(best.path),
        run.scenario.pusher.limits,
        best.law,
        deadline=run.deadline,
        per_cell=settings.per_cell,
        first_decrease=settings.first_decrease,
        tol=settings.tol,
    )
    record.update(status=result.status, iterations=record.get("iterations", 0) + result.iterations)
    if result.status == "no_gain":
        return None
    return _verified_joint(run, problem, result, best.law, record, settings)


def _verified_joint(
    run: PlanRun,
    problem: GeometricProblem,
    result: JointResult,
    law: PiecewiseZTimeLaw,
    record: dict[str, Any],
    settings: _JointSettings,
) -> Timed | None:
    """A joint stage's path timed and verified; where it misses its clearance or its
    contact bound between grid points, the stage solves again from it with margins
    (:func:`~flatpush.planning.verify.timed.verified_with_repairs`). None where no verified
    path comes out."""
    last = [result.path]

    def solve(on: GeometricProblem, repair: int) -> BSplinePath | None:
        if repair == 0:
            return last[0]
        if run.late():
            return None
        again = solve_joint(
            on,
            last[0],
            run.scenario.pusher.limits,
            law,
            deadline=run.deadline,
            per_cell=settings.per_cell,
            tol=settings.tol,
        )
        record["iterations"] = record.get("iterations", 0) + again.iterations
        last[0] = again.path
        return again.path

    def heard(on: GeometricProblem, outcome: TimedOutcome) -> None:
        if outcome.timed is not None:
            record.update(
                T=outcome.timed.T,
                verified=outcome.ok,
                clearance_margin=on.options.clearance_margin,
                contact_margin=on.options.contact_margin,
            )

    return verified_with_repairs(
        run.scenario, run.model, problem, solve, settings.n_timing, run.options.max_repairs, heard
    )


def _joint_stage(
    run: PlanRun, path: BSplinePath, problem: GeometricProblem, law: PiecewiseZTimeLaw, levels: range
) -> tuple[Timed | None, dict[str, Any]]:
    """The joint stage from a path (on ``problem``'s spline, timed by ``law``): its fastest
    path, timed exactly and verified (None where none is verified), and the stage's record.

    Each of ``levels`` inserts a knot in every span of the spline and solves the joint
    stage from the best path so far, while the last level shortened the push by
    :data:`JOINT_GAIN` or more (a smooth spline approaches a bang-bang turn rate only with
    more knots), by the stage's own timing model. Only the fastest path is timed exactly
    and verified, and the next fastest where it fails.
    """
    opts = run.options
    info: dict[str, Any] = {"T_start": law.T, "levels": []}
    with run.timed_into(info):
        settings = _JointSettings(per_cell=opts.joint_nodes_per_cell, n_timing=opts.n_timing)
        found: list[tuple[GeometricProblem, JointResult, dict[str, Any]]] = []
        T = law.T
        for level in levels:
            if run.late():
                info["stopped"] = "time_limit"
                break
            problem = subdivided(problem)
            # a finer spline goes on only where its first step promises a tenth of the gain
            probe = 0.1 * JOINT_GAIN if level > 1 else 0.0
            record: dict[str, Any] = {"level": level, "n_control": problem.n_control}
            with run.timed_into(record):
                result = solve_joint(
                    problem,
                    problem.fit(path),
                    run.scenario.pusher.limits,
                    law,
                    deadline=run.deadline,
                    per_cell=opts.joint_nodes_per_cell,
                    first_decrease=probe,
                )
            record.update(status=result.status, iterations=result.iterations, T_estimate=result.T_estimate)
            info["levels"].append(record)
            run.say(
                f"joint stage, level {level} ({problem.n_control} control points): {result.status}, "
                f"{result.iterations} iterations, T ~ {result.T_estimate:.4f} s ({record['wall_time']:.2f} s)"
            )
            if result.status == "no_gain" or not result.T_estimate < T:
                break
            found.append((problem, result, record))
            gain = 1.0 - result.T_estimate / T
            path, T = result.path, result.T_estimate
            if gain < JOINT_GAIN:
                break
        best: Timed | None = None
        for problem, result, record in reversed(found):  # the fastest first
            best = _verified_joint(run, problem, result, law, record, settings)
            if best is not None:
                break
        info["T"] = None if best is None else best.T
    return best, info


@dataclass(frozen=True, eq=False)
class _JointChoice:
    """The joint stage's fastest verified plan, the step-1 class it came from, and the
    stage's record of that class."""

    timed: Timed
    solved: _Solved
    record: dict[str, Any]


def _joint_over_classes(run: PlanRun, ordered: list[_Solved]) -> _JointChoice | None:
    """The joint stage on the class whose step-1 path has the fastest rough timing (the
    shortest path is not the fastest push where the turns differ; the shortest first among
    equals), or with ``joint_classes`` > 1 on up to that many classes that step 1 solved,
    the fastest rough timing first, while the class's route bound at full speed could
    still beat the fastest plan found; then its finer levels on the fastest class.

    Each class starts from its step-1 path's rough timing (only the stage's result is
    timed exactly). ``stats['joint']`` is the chosen class's record,
    ``stats['joint_classes']`` all of them. With acceleration limits a finer spline's
    velocity phase undoes what the coarser one's acceleration phase found: one level only.
    """
    opts, scenario = run.options, run.scenario
    accel = scenario.pusher.limits.has_accel_limits
    several = _over_classes(opts)
    by_estimate = sorted(ordered, key=lambda r: r.T_estimate)  # stable: the shortest first
    if several:
        classes, first = by_estimate, range(1, 2)
    else:
        classes, first = by_estimate[:1], range(1, 2 if accel else opts.joint_levels + 1)
    best: _JointChoice | None = None
    records: list[dict[str, Any]] = []
    for entry in classes:
        if len(records) == opts.joint_classes or run.late():
            break
        if (
            best is not None
            and entry.guess.candidate.bound / scenario.pusher.limits.max_speed >= best.timed.T
        ):
            continue
        estimate = entry.estimate
        if estimate is None:  # the path cannot be timed
            continue
        if len(classes) > 1:
            run.say(f"joint stage on candidate {entry.candidate + 1}")
        timed, info = _joint_stage(run, entry.geo.path, entry.guess.problem, estimate, first)
        records.append({"candidate": entry.candidate, **info})
        if timed is not None and (best is None or timed.T < best.timed.T):
            best = _JointChoice(timed, entry, records[-1])
    run.stats["joint_classes"] = records
    if best is None:
        run.stats["joint"] = records[0] if records else {}
        return None
    chosen = run.stats["joint"] = best.record
    # the finer levels, where the first ran on several classes and gained enough
    gain = 1.0 - best.timed.T / chosen["T_start"]
    if not several or accel or opts.joint_levels < 2 or gain < JOINT_GAIN:
        return best
    b = best.timed
    timed, finer = _joint_stage(run, b.path, b.problem, b.law, range(2, opts.joint_levels + 1))
    chosen["levels"] += finer["levels"]
    chosen["wall_time"] += finer["wall_time"]
    if timed is not None and timed.T < best.timed.T:
        chosen["T"] = timed.T
        best = _JointChoice(timed, best.solved, chosen)
    return best


def _timing_estimate(
    scenario: Scenario, model: SliderPusher, path: BSplinePath, n_cells: int = 200
) -> PiecewiseZTimeLaw | None:
    """The node-wise optimal timing of a path on a coarse grid (no check between the
    nodes): the joint stage's start."""
    grid = graded_grid(path, n_cells)
    result = optimal_timing(model, path, scenario.pusher.limits, grid=grid, polish=False)
    return result.time_law if result.success else None


def _within_refine_time(run: PlanRun) -> PlanRun:
    """The run with its deadline cut to ``refine_time_limit`` from now, where one is given."""
    limit = run.options.refine_time_limit
    return run if limit is None else replace(run, cutoff=clock.now() + limit)


def _scp_refined(run: PlanRun, start: Timed) -> Timed:
    """The joint optimum to full precision by sequential convex programming.

    From the best plan so far (the joint stage's), and on ever finer splines (a knot in
    every span each time, ``refine_levels`` times at most, while each improves T): the
    joint stage to a tight tolerance, with two timing nodes per grid cell, every path timed
    on ``refine_timing_factor`` times step 2's cells. Each level stops on the joint stage's
    own iteration limits; the refinement also stops at the plan's time limit and at
    ``refine_time_limit`` where given.
    """
    t0 = clock.now()
    run, opts = _within_refine_time(run), run.options
    two_step = run.stats.get("joint", {}).get("T_start", start.T)
    info: dict[str, Any] = {"T_two_step": two_step, "T_start": start.T, "used": False, "attempts": []}
    run.stats["refine"] = info
    n_timing = opts.refine_timing_factor * opts.n_timing
    settings = _JointSettings(tol=1e-9, per_cell=2, n_timing=n_timing)
    best = start
    again = time_and_verify(run.scenario, run.model, start.path, start.problem, n_timing).verified
    if again is not None and again.T < best.T:
        best = again
    info["T_start_fine_timing"] = best.T
    problem = best.problem
    for level in range(opts.refine_levels + 1):
        if run.late():
            break
        if level:
            problem = subdivided(problem)
        record: dict[str, Any] = {"level": level, "n_control": problem.n_control}
        info["attempts"].append(record)
        with run.timed_into(record):
            outcome = _joint_attempt(run, problem, best, record, settings)
        verdict = "no verified path" if outcome is None else f"T = {outcome.T:.4f} s, verified"
        run.say(
            f"refinement level {level} ({problem.n_control} control points): {record.get('status')}, "
            f"{record.get('iterations', 0)} iterations, {verdict} ({run.elapsed(t0):.1f} s)"
        )
        if outcome is None or outcome.T >= best.T:
            break
        best = outcome
        info["used"] = True
    info["status"] = info["attempts"][-1].get("status", "not_run") if info["attempts"] else "not_run"
    info["T_two_step_over_T_refined"] = two_step / best.T
    info["wall_time"] = run.elapsed(t0)
    run.say(
        f"refinement: {info['status']}, T = {best.T:.4f} s (two-step {two_step:.4f} s, ratio "
        f"{info['T_two_step_over_T_refined']:.4f}) ({info['wall_time']:.2f} s)"
    )
    return best


def _refined(run: PlanRun, start: Timed) -> Timed:
    """The joint refinement of a verified plan by IPOPT; the faster verified plan wins.

    Every path here is timed on ``refine_timing_factor`` times step 2's cells, the start
    plan first (the joint stage's, or the two-step plan without it). Level 0 refines on the
    start plan's spline; each further level (``refine_levels``) inserts a knot in every
    span and refines again from the best verified plan so far, as long as the previous
    level improved it and the budgets last: ``refine_max_iter`` IPOPT iterations, the
    plan's time limit and ``refine_time_limit`` where given. A level 0 that does not
    improve on the start plan is solved once more, its rates starting from step 2's
    node-wise optimum. Where the best plan is a converged refinement and the clearance is
    positive, a last solve from it, on its spline and within the iterations that found it,
    drops the separating lines' extra gap (``GeometricOptions.lean_lines``).
    """
    t0 = clock.now()
    run, opts = _within_refine_time(run), run.options
    law = start.law
    info: dict[str, Any] = {"T_two_step": law.T, "used": False, "attempts": []}
    run.stats["refine"] = info
    ipopt = _IpoptRefinement(run, t0, opts.refine_timing_factor * opts.n_timing, info, start)
    if ipopt.n_timing > opts.n_timing:
        again = ipopt.timed_and_verified(start.path, start.problem)
        if again is not None and again.ok and again.T < law.T:
            ipopt.best = again
    info["T_two_step_fine_timing"] = ipopt.best.T
    run.say(
        f"refinement: the start path on {ipopt.n_timing} timing cells, T = {ipopt.best.T:.4f} s ({run.elapsed(t0):.1f} s)"
    )
    ipopt.over_levels(start.problem, start.path)
    ipopt.without_the_lines_gap()
    best = ipopt.best
    # the status of the solve whose plan is kept; where none beat the start plan, the last
    found = ipopt.best_entry or (info["attempts"][-1] if info["attempts"] else None)
    info["status"] = "not_run" if found is None else found["status"]
    info["T_two_step_over_T_refined"] = law.T / best.T
    info["wall_time"] = run.elapsed(t0)
    run.say(
        f"refinement: {info['status']}, T = {best.T:.4f} s (two-step {law.T:.4f} s, ratio "
        f"{info['T_two_step_over_T_refined']:.4f}) ({info['wall_time']:.2f} s)"
    )
    return best


@dataclass
class _IpoptRefinement:
    """The IPOPT refinement under way: its run (with the refinement's deadline), when it
    started, its timing cells, the record of every attempt (``info["attempts"]``), the
    best verified plan so far and its attempt's record (None: the start plan), and the
    IPOPT iterations spent."""

    run: PlanRun
    t0: float
    n_timing: int
    info: dict[str, Any]
    best: Timed
    best_entry: dict[str, Any] | None = None
    used: int = 0

    def timed_and_verified(self, path: BSplinePath, on: GeometricProblem) -> Timed | None:
        """``path`` timed on the refinement's cells and verified; None where it cannot be timed."""
        return time_and_verify(self.run.scenario, self.run.model, path, on, self.n_timing).timed

    def over_levels(self, problem: GeometricProblem, start: BSplinePath) -> None:
        """Level 0 on ``problem``'s spline from ``start``, then finer levels while each
        improves the best plan."""
        level, retried = 0, False
        while level <= self.run.options.refine_levels:
            if level:
                problem = subdivided(problem)
                start = problem.fit(self.best.path)
            T_before = self.best.T
            # the rates start from the best plan's time law; a first level that does not
            # improve on the two-step plan is tried once more from its node-wise optimum
            # (before the slow-down between the nodes): the NLP's start decides whether
            # IPOPT converges or fails in restoration, and neither start is always the better
            node_law = self.best.timing.time_law if retried and level == 0 else None
            self.attempt(
                problem,
                start,
                self.best.law if node_law is None else node_law,
                f"refinement level {level} ({problem.n_control} control points)",
                level > 0,
                level=level,
                start_rates="plan" if node_law is None else "node-wise",
            )
            if self.best.T < T_before:
                level += 1
            elif level == 0 and not retried:  # where a budget ran out, the retry makes no attempt
                retried = True
            else:  # also where a budget ran out: the next level makes no attempt
                break

    def without_the_lines_gap(self) -> None:
        """A last solve from the best refined plan without the separating lines' extra gap.

        The gap (LINE_GAP of the slider's size beyond the clearance) keeps the lines from
        degenerating where the clearance is zero; elsewhere this solve drops it, for the
        scenario's clearance and no more: from a converged optimum only, and within the
        iterations that found it (the NLP can diverge even there, and would otherwise spend
        the whole budget without improving T)."""
        on, found = self.best.problem, self.best_entry
        if found is None or not found["converged"] or on.clearance + on.options.clearance_margin <= 0.0:
            return
        self.attempt(
            replace(on, options=replace(on.options, lean_lines=True)),
            self.best.path,
            self.best.law,
            f"refinement without the lines' extra gap ({on.n_control} control points)",
            True,
            repairs=0,
            max_iter=found["iterations"],
            level=found["level"],
            start_rates="plan",
        )

    def attempt(
        self,
        problem: GeometricProblem,
        start: BSplinePath,
        rates: PiecewiseZTimeLaw,
        label: str,
        from_optimum: bool,
        repairs: int | None = None,
        max_iter: int | None = None,
        **record: Any,
    ) -> None:
        """Refine from ``start``, time and verify, solving again with margins where the path
        misses its contact bound or its clearance between grid points (up to ``repairs``
        times, by default ``max_repairs``,
        :func:`~flatpush.planning.verify.timed.verified_with_repairs`), within ``max_iter``
        IPOPT iterations (by default ``refine_max_iter``) and the budgets; the best plan is
        the verified one where it is faster."""
        from .joint import refine  # CasADi and IPOPT: loaded on first use

        run, opts = self.run, self.run.options
        budget = [opts.refine_max_iter if max_iter is None else max_iter]
        entries: list[dict[str, Any]] = []
        heads: list[str] = []  # each solve's progress line so far

        def solve(on: GeometricProblem, repair: int) -> BSplinePath | None:
            left = run.deadline - clock.now()
            iterations_left = min(opts.refine_max_iter - self.used, budget[0])
            if left <= 0.0 or iterations_left <= 0:
                return None
            ref = refine.refine_path(
                on,
                start,
                rates,
                run.scenario.pusher.limits,
                max_iter=iterations_left,
                time_limit=left,
                from_optimum=from_optimum,
                progress=lambda line: run.say(f"{label}: {line} ({run.elapsed(self.t0):.1f} s)"),
            )
            self.used += ref.iterations
            budget[0] -= ref.iterations
            entry: dict[str, Any] = {
                "n_control": on.n_control,
                "status": ref.status,
                "converged": ref.success,
                "iterations": ref.iterations,
                "wall_time_nlp": ref.wall_time,
                "T_estimate": ref.T_estimate,
                "clearance_margin": on.options.clearance_margin,
                "contact_margin": on.options.contact_margin,
                "lean_lines": on.options.lean_lines,
                **record,
            }
            entries.append(entry)
            heads.append(f"{label}: {ref.status} in {ref.iterations} iterations")
            self.info["attempts"].append(entry)
            # an unsuccessful solve's last iterate is still timed and verified
            if np.all(np.isfinite(ref.path.control_points)):
                return ref.path
            heard(on, None)
            return None

        def heard(on: GeometricProblem, outcome: TimedOutcome | None) -> None:
            entry, head = entries[-1], heads[-1]
            timed = None if outcome is None else outcome.timed
            if timed is None:
                run.say(f"{head}, its path cannot be timed ({run.elapsed(self.t0):.1f} s)")
                return
            entry.update(T_refined=timed.T, verified=timed.ok)
            verdict = "verified" if timed.ok else "not verified"
            run.say(f"{head}, T = {timed.T:.4f} s, {verdict} ({run.elapsed(self.t0):.1f} s)")

        repairs = opts.max_repairs if repairs is None else repairs
        timed = verified_with_repairs(run.scenario, run.model, problem, solve, self.n_timing, repairs, heard)
        if timed is not None and timed.T < self.best.T:
            self.best, self.best_entry = timed, entries[-1]
            self.info["used"] = True


def plan(
    scenario: Scenario,
    options: PlannerOptions | None = None,
    progress: Progress | None = None,
    refine: bool = False,
) -> Plan:
    """Plan the fastest collision-free push of a scenario.

    A rectangle is pushed on face 0 by the two steps; where that fails, and always for a
    polygon slider or a given ``pusher_start``, the face search of
    :func:`flatpush.planning.faces.search.plan_faces` plans pushes on several faces joined by
    pusher transits (``options.face_switching`` overrides the choice).

    Parameters
    ----------
    scenario : Scenario
        From :func:`flatpush.load_scenario` or :func:`flatpush.scenario.parse_scenario`.
    options : PlannerOptions, optional
    progress : callable, optional
        Called with one line of text at each stage.
    refine : bool
        After the plan, optimise path and timing jointly to the exact minimum time, on
        finer splines (by the joint stage to a tight tolerance, or with ``method='ipopt'``
        by IPOPT from the two-step plan, :mod:`flatpush.planning.joint.refine`); the refined plan
        is re-timed exactly, verified, and kept only if it is faster. ``stats['refine']``
        reports ``T_two_step / T_refined``.

    Returns
    -------
    Plan
        Never None; ``success`` is False with a status and a message naming the step that
        failed and why.

    Notes
    -----
    BLAS runs on one thread while planning (``threadpoolctl``): under load, BLAS threads
    that wait for a core make the planner's small products several times slower.
    """
    with one_blas_thread():
        return _plan(scenario, options, progress, refine)


def _plan(
    scenario: Scenario,
    options: PlannerOptions | None = None,
    progress: Progress | None = None,
    refine: bool = False,
) -> Plan:
    """:func:`plan` without its thread limit."""
    if not isinstance(scenario, Scenario):
        raise InvalidInputError(
            f"scenario: expected a Scenario (from load_scenario or parse_scenario), got {type(scenario).__name__}"
        )
    if options is not None and not isinstance(options, PlannerOptions):
        raise InvalidInputError(f"options: expected PlannerOptions, got {type(options).__name__}")
    if scenario.margins.limits > 0.0:
        # the margined limits are the planning problem; the plan keeps the scenario, whose
        # full limits are the controller's to use
        return replace(_plan(scenario.for_planning(), options, progress, refine), scenario=scenario)
    opts = options or PlannerOptions()
    say = progress or (lambda _msg: None)
    switching = replace(opts, face_switching=True)
    if opts.face_switching or (
        opts.face_switching is None and (scenario.slider.is_polygon or scenario.pusher_start is not None)
    ):
        return plan_faces(scenario, switching, say, _plan)
    t_start = clock.now()
    single = _plan_face0(scenario, opts, say, refine)
    if single.success or opts.face_switching is False or single.status in _NO_FACE_SWITCH_REPAIRS:
        return single
    left = opts.time_limit - (clock.now() - t_start)
    if left <= 0.0:
        return single
    say(f"{single.message}; searching over the slider's faces")
    switched = plan_faces(scenario, replace(switching, time_limit=left), say, _plan)
    return switched if switched.success else single


#: Failures of a push on face 0 that no other face repairs (a pose that collides with the
#: pusher on face 0 may be free with the pusher on another).
_NO_FACE_SWITCH_REPAIRS = ("time_limit",)


@dataclass(frozen=True, eq=False)
class _Solved:
    """A step-1 path of one candidate route, its guess, and the method that solved it."""

    geo: GeometricResult
    guess: InitialGuess
    candidate: int
    method: str
    estimate: PiecewiseZTimeLaw | None = None  # its path's rough timing (the joint stage's start)

    @property
    def T_estimate(self) -> float:
        """The rough timing's duration [s] (inf where the path cannot be timed)."""
        return np.inf if self.estimate is None else self.estimate.T


def _over_classes(opts: PlannerOptions) -> bool:
    """Whether the joint stage runs on several classes (and step 1 admits them by time)."""
    return opts.joint and opts.joint_classes > 1


def _may_beat(
    bound: float, solved: list[_Solved], scenario: Scenario, opts: PlannerOptions, longest: float = np.inf
) -> bool:
    """Whether a class whose route bound is ``bound`` [m] may hold a better plan than the
    ``solved`` ones: a path shorter than theirs (or than ``longest`` where there are none),
    or, for the joint stage over several classes, a faster push. At full speed the class
    takes ``bound / max_speed`` at least; where turns or accelerations bind the shortest
    path's push is far slower than that, and a longer class may be faster."""
    if bound < min((r.geo.length for r in solved), default=longest):
        return True
    fastest = min((r.T_estimate for r in solved), default=np.inf)
    return _over_classes(opts) and bound / scenario.pusher.limits.max_speed < fastest


def _step1_on_candidates(
    run: PlanRun,
    obstacles: Obstacles,
    routes: list[tuple[int, Candidate]],
    opts: PlannerOptions,
    tried: list[dict[str, Any]],
    longest: float = np.inf,
) -> list[_Solved]:
    """Step 1 by ``opts.method`` on the numbered candidate routes, shortest first, until no
    remaining class can beat the shortest path found (or ``longest``): the solved paths.
    Each attempt is appended to ``tried``.

    With a heading given, a guess whose leads and turn-around arcs are too tight for its
    spline can leave step 1 locally infeasible: the classes are tried again with both
    twice, then four times as long (:data:`~flatpush.planning.routes.guesses.ROOMS`).
    """
    scenario, model = run.scenario, run.model
    solved: list[_Solved] = []
    for room in ROOMS if has_heading(scenario) else ROOMS[:1]:
        if solved:
            break
        for k, cand in routes:
            shortest = min((r.geo.length for r in solved), default=longest)
            if not _may_beat(cand.bound, solved, scenario, opts, longest):
                continue
            if run.late():
                break
            # a class that only a faster push admits runs to its own shortest path
            cutoff = shortest if cand.bound < shortest else np.inf
            result, guess = _solve_candidate(
                scenario, model, obstacles, cand, opts, room=room, longest=cutoff, deadline=run.deadline
            )
            tried.append(
                {
                    "candidate": k,
                    "method": opts.method,
                    "room": room,
                    "status": result.status,
                    "length": result.length,
                    "iterations": result.iterations,
                    "wall_time": result.wall_time,
                }
            )
            roomier = "" if room == 1.0 else f" (leads and arcs x{room:g})"
            by = "" if opts.method == "scp" else " by IPOPT"
            run.say(
                f"step 1 (geometric){by}, candidate {k + 1}{roomier}: {result.status}, length "
                f"{result.length:.3f} m, {result.iterations} iterations ({result.wall_time:.2f} s)"
            )
            if result.success:
                estimate = _timing_estimate(scenario, model, result.path) if opts.joint else None
                solved.append(_Solved(result, guess, k, opts.method, estimate))
    return solved


def _step1_on_routes(run: PlanRun, found: list[Candidate], tried: list[dict[str, Any]]) -> list[_Solved]:
    """Step 1 on the candidate routes by ``method``; with SCP, then by IPOPT on every
    route that SCP failed on and that could still beat the shortest path found.

    The two methods fail on different problems (SCP's trust region can stall where a
    route squeezes through, IPOPT's restoration phase elsewhere): the default must never
    plan less, nor a longer route, than IPOPT alone would.
    """
    opts = run.options
    obstacles = Obstacles.from_vertices(list(run.scenario.obstacles))
    routes = list(enumerate(found[: opts.max_candidates]))
    solved = _step1_on_candidates(run, obstacles, routes, opts, tried)
    if opts.method != "scp":
        return solved
    done = {r.candidate for r in solved}
    retry = [(k, c) for k, c in routes if k not in done and _may_beat(c.bound, solved, run.scenario, opts)]
    if retry and not run.late():
        which = ", ".join(str(k + 1) for k, _ in retry)
        run.say(f"step 1 (geometric): SCP failed on candidate(s) {which}; trying IPOPT's step 1 on them")
        ipopt = replace(opts, method="ipopt")
        shortest = min((r.geo.length for r in solved), default=np.inf)
        solved += _step1_on_candidates(run, obstacles, retry, ipopt, tried, longest=shortest)
    return solved


def _failed(run: PlanRun, status: PlanStatus, message: str, **extra: Any) -> Plan:
    """A failed plan with the run's statistics so far."""
    run.stats["wall_time_total"] = run.elapsed()
    return Plan(False, status, message, float("inf"), run.scenario, stats=dict(run.stats), **extra)


def _out_of_time(run: PlanRun, stage: str) -> Plan:
    """The plan that the time limit cut during ``stage``."""
    return _failed(
        run, PlanStatus.TIME_LIMIT, f"the time limit of {run.options.time_limit:g} s ran out {stage}"
    )


def _plan_face0(scenario: Scenario, opts: PlannerOptions, say: Progress, refine: bool) -> Plan:
    """The plan of one push on face 0, by the two steps and the joint stage."""
    run = PlanRun(scenario, scenario.model(), opts, say)
    found = _routes(run)
    if isinstance(found, Plan):
        return found
    t0 = clock.now()
    ordered = _shortest_paths(run, found, t0)
    if isinstance(ordered, Plan):
        return ordered
    chosen = _timed_path(run, ordered, t0)
    if isinstance(chosen, Plan):
        return chosen
    geo, guess, best = chosen
    _record_stages(run.stats, geo, best)
    if best.ok:
        say(
            f"verification: {len(best.report.checks)} checks passed on {best.report.n_geometry_samples} path and "
            f"{best.report.n_time_samples} time samples ({best.wall_time_verification:.2f} s)"
        )
        if refine and opts.method == "ipopt":
            best = _refined(run, best)
        elif refine:
            best = _scp_refined(run, best)
    return _finished(run, geo, guess, best)


def _routes(run: PlanRun) -> list[Candidate] | Plan:
    """The candidate routes, after the start and goal poses are checked."""
    scenario, stats = run.scenario, run.stats
    for name, pose, status in (
        ("start", scenario.start, PlanStatus.INFEASIBLE_START),
        ("goal", scenario.goal, PlanStatus.INFEASIBLE_GOAL),
    ):
        why = pose_problem(name, pose, scenario, run.model)
        if why is not None:
            return _failed(run, status, why)
    with run.stage("wall_time_routes"):
        found = candidates(scenario, run.model, run.options)
    stats["candidates"] = [{"bound": c.bound, "guess_length": c.route.length} for c in found]
    if not found:
        return _failed(
            run, PlanStatus.NO_ROUTE, "no route is wide enough for the slider between start and goal"
        )
    run.say(
        f"routes: {len(found)} homotopy class(es), shortest bound {found[0].bound:.3f} m ({stats['wall_time_routes']:.2f} s)"
    )
    if run.late():
        return _out_of_time(run, "while finding the routes")
    return found


def _shortest_paths(run: PlanRun, found: list[Candidate], t0: float) -> list[_Solved] | Plan:
    """Step 1 on the routes (from time ``t0``), its paths shortest first."""
    tried: list[dict[str, Any]] = []
    solved = _step1_on_routes(run, found, tried)
    run.stats["geometric_candidates"] = tried
    run.stats["wall_time_geometric"] = run.elapsed(t0)
    if not solved:
        if run.late():
            return _out_of_time(run, "during step 1 (geometric)")
        statuses = ", ".join(f"{t['status']} ({t['method']})" for t in tried)
        return _failed(
            run,
            PlanStatus.GEOMETRIC_FAILED,
            f"step 1 (geometric) failed on every candidate route ({statuses})",
        )
    return sorted(solved, key=lambda r: r.geo.length)


def _timed_path(
    run: PlanRun, ordered: list[_Solved], t0: float
) -> tuple[GeometricResult, InitialGuess, Timed] | Plan:
    """The joint stage's path, or where it gives none the shortest step-1 path that can be
    timed and repaired (the next shortest where not): its step-1 result, its guess, and the
    path timed and verified."""
    stats, say = run.stats, run.say
    if run.options.joint:
        chosen = _joint_over_classes(run, ordered)
        if chosen is not None:
            stats["method"] = chosen.solved.method
            best = chosen.timed
            say(
                f"step 2 (timing) of the joint path: {best.timing.method}, T = {best.T:.4f} s ({best.wall_time_timing:.2f} s)"
            )
            return chosen.solved.geo, chosen.solved.guess, best
    first_failure: Plan | None = None
    for i, entry in enumerate(ordered):
        # the repairs re-solve step 1 by the method that solved it
        stats["method"] = entry.method
        outcome = _timed_and_repaired(run, entry.method, entry.geo, entry.guess, t0)
        if not isinstance(outcome, Plan):
            geo, best = outcome
            return geo, entry.guess, best
        first_failure = first_failure or outcome
        if i + 1 < len(ordered):
            say(f"{outcome.message}; trying the next homotopy class")
    assert first_failure is not None
    return first_failure


def _record_stages(stats: PlanStats, geo: GeometricResult, best: Timed) -> None:
    """The statistics of the chosen path's step 1, step 2 and verification."""
    stats["wall_time_timing"] = best.wall_time_timing
    stats["wall_time_verification"] = best.wall_time_verification
    stats["geometric"] = {
        "status": geo.status,
        "iterations": geo.iterations,
        "wall_time": geo.wall_time,
        "n_variables": geo.n_variables,
        "n_constraints": geo.n_constraints,
        "n_pairs": geo.n_pairs,
        "n_grid": geo.n_grid,
    }
    stats["timing"] = {
        "status": best.timing.status,
        "method": best.timing.method,
        "wall_time": best.timing.wall_time,
        "n_cells": best.timing.n_cells,
        "scale_between_nodes": best.scale,
    }


def _finished(run: PlanRun, geo: GeometricResult, guess: InitialGuess, best: Timed) -> Plan:
    """The plan of ``best``: sampled, replayed, and judged by its verification."""
    trajectory, replay = sampled_push(run.model, best.path, best.law, run.options.sampling)
    run.stats["wall_time_total"] = run.elapsed()
    report = replace(best.report, replay=(PushReplay(0, 0.0, best.T, replay),))
    if report.ok:
        status, message = (
            PlanStatus.SUCCESS,
            f"planned a push of {best.path.length:.3f} m in T = {best.T:.4f} s",
        )
        if run.stats["method"] != run.options.method:
            message += " (step 1 by IPOPT, on a route where SCP failed)"
    else:
        status, message = PlanStatus.VERIFICATION_FAILED, str(report.failure)
        if run.late():  # the repairs were cut short
            status, message = (
                PlanStatus.TIME_LIMIT,
                f"the time limit of {run.options.time_limit:g} s ran out; {message}",
            )
    return Plan(
        report.ok,
        status,
        message,
        best.T,
        run.scenario,
        trajectory=trajectory,
        path=best.path,
        initial_path=guess.path,
        geometric=geo,
        timing=best.timing,
        time_law=best.law,
        verification=report,
        stats=dict(run.stats),
    )
