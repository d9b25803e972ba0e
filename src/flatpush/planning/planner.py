"""The two-step planner: shortest collision-free flat path, then its fastest timing.

``plan(scenario)`` runs, in order:

1. feasibility checks of the start and goal poses (clear messages when a pose collides);
2. candidate routes: visibility graphs of the obstacles inflated by the slider's inscribed
   radius (the least any route needs) and by its full reach (room to turn), grouped by
   homotopy class (:mod:`flatpush.planning.routes`);
3. step 1 on the candidates, shortest first, until no remaining class can beat the best
   path found (:mod:`flatpush.planning.geometric`);
4. step 2, the time-optimal timing under the pusher's limits
   (:mod:`flatpush.planning.timeopt`), slowed down where the fine check finds a limit
   exceeded between grid nodes (all inputs scale with ``tau_dot``);
5. verification on grids ten times finer than the solvers' (:mod:`flatpush.planning.verify`);
   where the geometry fails, step 1 is solved again with a larger margin.

The result is a :class:`Plan`; ``success`` is True only when verification passed.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray

from .._validate import check_int, check_positive
from ..errors import InvalidInputError
from ..geometry import slider_outline
from ..model import SliderPusher
from ..paths import BSplinePath
from ..timing import PiecewiseZTimeLaw
from ..trajectory import Trajectory, trajectory_from_path
from .geometric import GeometricOptions, GeometricProblem, GeometricResult, kinked, solve_geometric
from .obstacles import Obstacles
from .refine import refine_path, subdivided
from .routes import Route, control_points_from_route, knots_from_route, visibility_routes
from .scenario import Pose, Scenario
from .shortest import solve_shortest
from .timeopt import TimingLimits, TimingResult, fastest_timing
from .verify import Check, VerificationReport, signed_distance, verify

__all__ = ["Plan", "PlannerOptions", "plan"]

Progress = Callable[[str], None]

#: The solvers of step 1 (:attr:`PlannerOptions.method`).
METHODS = ("scp", "ipopt")


def _step1(
    problem: GeometricProblem, start: NDArray[np.float64], method: str, longest: float = np.inf
) -> GeometricResult:
    """Step 1 of ``problem`` from ``start`` control points, by the given method."""
    if method == "scp":
        return solve_shortest(problem, start, longest=longest)
    return solve_geometric(problem, start, longest=longest)


@dataclass(frozen=True)
class PlannerOptions:
    """Settings of the planner.

    Attributes
    ----------
    n_grid : int
        Grid intervals of step 1 (the geometry is verified on 10x as many samples).
    n_timing : int
        Grid cells of step 2 (the limits are verified on 10x as many time samples).
    max_candidates : int
        Homotopy classes tried at most in step 1.
    n_samples : int
        Rows of the output trajectory (>= 500).
    max_repairs : int
        Re-solves of step 1 on a finer grid, with margins, when verification of the
        geometry fails between grid points or step 2 finds the path stopping or turning
        back there.
    refine_max_iter : int
        IPOPT iterations of the joint refinement (``plan(..., refine=True)``), over all its
        levels and solves together. Unlike a wall-clock budget it stops the refinement at
        the same point on any machine, so a run repeats exactly. On the default scenario
        the refinement's three levels (step 1's spline and two finer ones) take 548, 326
        and 704 (1578 in all, at 7ed7caa): with 1000 the last stopped after 126, at
        2.7e-4 above the direct transcription's T instead of 6.7e-5 below it. The last
        solve, without the separating lines' extra gap, takes 167 more (at 6d55d65).
    refine_time_limit : float
        Wall-clock budget of the joint refinement [s], a safety net: where it stops the
        refinement before the iteration budget does, the result depends on the machine.
    refine_levels : int
        Further refinements on ever finer splines (a knot inserted in every span each
        time), each from the best plan of the previous one, while each improves T and the
        budget lasts; 0 refines on step 1's spline only. A smooth spline approaches a
        bang-bang turn rate only with more knots: in ``bench/compare.py`` (at 3926091), two
        levels took slalom from 4.1% above the direct transcription's T to 0.025% below it. The levels
        stop at the budgets: ``refine_max_iter`` on any machine, ``refine_time_limit`` on a slow one.
    refine_timing_factor : int
        The joint refinement times every path, the two-step one first, on this many times
        ``n_timing`` cells (verified on 10x as many time samples): z linear in each cell
        falls short of the continuous optimum by O(h^2), most where an acceleration limit
        binds.
    method : {'scp', 'ipopt'}
        How step 1 is solved: ``'scp'`` by sequential convex programming on the free
        control points (:mod:`flatpush.planning.shortest`), ``'ipopt'`` as one sparse NLP
        with lifted separating lines (:mod:`flatpush.planning.geometric`).
    """

    n_grid: int = 80
    n_timing: int = 1000
    max_candidates: int = 3
    n_samples: int = 1001
    max_repairs: int = 3
    refine_max_iter: int = 2000
    refine_time_limit: float = 240.0
    refine_levels: int = 2
    refine_timing_factor: int = 4
    method: str = "scp"

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InvalidInputError(f"PlannerOptions.method: expected one of {METHODS}, got {self.method!r}")
        for name, minimum in (
            ("n_grid", 2),
            ("n_timing", 2),
            ("max_candidates", 1),
            ("n_samples", 2),
            ("max_repairs", 0),
            ("refine_levels", 0),
            ("refine_max_iter", 1),
            ("refine_timing_factor", 1),
        ):
            check_int(f"PlannerOptions.{name}", getattr(self, name), minimum)
        check_positive("PlannerOptions.refine_time_limit", self.refine_time_limit)


@dataclass(frozen=True, eq=False)
class Plan:
    """The result of :func:`plan`.

    Attributes
    ----------
    success : bool
        True when both steps succeeded and verification passed.
    status : str
        ``'success'``, ``'infeasible_start'``, ``'infeasible_goal'``, ``'no_route'``,
        ``'geometric_failed'``, ``'timing_failed'`` or ``'verification_failed'``.
    message : str
    T : float
        Duration [s] (``inf`` without a timing).
    trajectory : Trajectory or None
        Every state and input sampled uniformly in time on [0, T].
    path : BSplinePath or None
        The step-1 path, tau in [0, 1].
    initial_path : BSplinePath or None
        The initial guess of the chosen candidate.
    geometric : GeometricResult or None
    timing : TimingResult or None
    time_law : PiecewiseZTimeLaw or None
        The time law of the trajectory (after step 2's slow-down between the nodes).
    verification : VerificationReport or None
    scenario : Scenario
    stats : dict
        Wall times of each step [s], candidate routes, solver statistics.
    """

    success: bool
    status: str
    message: str
    T: float
    scenario: Scenario
    trajectory: Trajectory | None = None
    path: BSplinePath | None = None
    initial_path: BSplinePath | None = None
    geometric: GeometricResult | None = None
    timing: TimingResult | None = None
    time_law: PiecewiseZTimeLaw | None = None
    verification: VerificationReport | None = None
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def path_length(self) -> float:
        """Arc length of the slider's path [m] (``nan`` without a path)."""
        return self.path.length if self.path is not None else float("nan")

    def raise_if_failed(self) -> Plan:
        """Return ``self`` on success, else raise :class:`~flatpush.errors.InfeasibleError`."""
        from ..errors import InfeasibleError

        if not self.success:
            raise InfeasibleError(f"{self.status}: {self.message}")
        return self


def _footprint_points(model: SliderPusher, x: float, y: float, heading: NDArray[np.float64]) -> Any:
    """Slider rectangles and pusher disks (contact at the face centre) for several headings."""
    corners = slider_outline(
        np.full_like(heading, x), np.full_like(heading, y), heading, model.width, model.length
    )
    sliders = shapely.polygons(corners)
    pusher = np.column_stack([x + model.alpha * np.sin(heading), y - model.alpha * np.cos(heading)])
    disks = shapely.buffer(shapely.points(pusher), max(model.pusher_radius, 1e-9), quad_segs=16)
    return sliders, disks


def _pose_problem(name: str, pose: Pose, scenario: Scenario, model: SliderPusher) -> str | None:
    """Why a start or goal pose is infeasible, or None."""
    point = shapely.Point(pose.x, pose.y)
    for i, vertices in enumerate(scenario.obstacles):
        if shapely.Polygon(vertices).covers(point):
            return f"{name} is inside obstacle {i}"
    headings = np.array([pose.heading]) if pose.heading is not None else np.linspace(-np.pi, np.pi, 73)[:-1]
    sliders, disks = _footprint_points(model, pose.x, pose.y, headings)
    free = np.ones(headings.size, dtype=bool)
    blocking = -1
    for i, vertices in enumerate(scenario.obstacles):
        obstacle = shapely.Polygon(vertices)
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


@dataclass(frozen=True, eq=False)
class _Candidate:
    signature: tuple[int, ...]
    bound: float  # route length at the inscribed-radius inflation: about a lower bound
    guess: Route  # the route with the most room, used as initial guess


def _candidates(scenario: Scenario, model: SliderPusher, options: PlannerOptions) -> list[_Candidate]:
    clr = scenario.clearance
    inscribed = 0.5 * min(model.width, model.length) + clr
    reach = max(float(np.hypot(0.5 * model.width, 0.5 * model.length)), model.alpha + model.pusher_radius)
    levels = [reach + clr, 0.5 * (reach + inscribed) + clr, inscribed]
    ws = None if scenario.workspace is None else scenario.workspace.bounds
    polygons = tuple(shapely.Polygon(v) for v in scenario.obstacles)
    best: dict[tuple[int, ...], _Candidate] = {}
    for level in levels:
        for route in visibility_routes(
            scenario.start.position,
            scenario.goal.position,
            polygons,
            level,
            0.5 * inscribed,
            ws,
            max_routes=options.max_candidates + 1,
        ):
            old = best.get(route.signature)
            if old is None:
                best[route.signature] = _Candidate(route.signature, route.length, route)
            else:  # smaller inflation: a tighter bound, keep the roomier guess
                best[route.signature] = _Candidate(route.signature, min(old.bound, route.length), old.guess)
    return sorted(best.values(), key=lambda c: c.bound)


def _turn_arc(
    point: NDArray[np.float64], direction: NDArray[np.float64], target: NDArray[np.float64], radius: float
) -> list[NDArray[np.float64]]:
    """Points of a circular arc of ``radius`` leaving ``point`` along ``direction`` and
    turning towards ``target`` until it heads there (within 45 degrees); none when the
    target is already ahead."""
    out: list[NDArray[np.float64]] = []
    d = direction / np.linalg.norm(direction)
    to = target - point
    side = 1.0 if d[0] * to[1] - d[1] * to[0] >= 0 else -1.0  # turn left when the target is left
    centre = point + side * radius * np.array([-d[1], d[0]])
    p = point.copy()
    if np.dot(d, to) >= 0.0:  # the target is ahead: the spline fit rounds such a bend
        return out
    for _ in range(6):  # 30 degree steps, at most half a turn
        to = target - p
        if np.dot(d, to) >= np.cos(np.pi / 4) * np.linalg.norm(to):
            break
        rot = np.array(
            [
                [np.cos(side * np.pi / 6), -np.sin(side * np.pi / 6)],
                [np.sin(side * np.pi / 6), np.cos(side * np.pi / 6)],
            ]
        )
        p = centre + rot @ (p - centre)
        d = rot @ d
        out.append(p)
    return out


def _has_heading(scenario: Scenario) -> bool:
    """Whether a start or goal heading is given (only then are there leads and arcs)."""
    return scenario.start.heading is not None or scenario.goal.heading is not None


def _lead(model: SliderPusher) -> float:
    """The length of a heading lead [m] at ``room`` 1: half the slider's length, at least
    the minimum turning radius."""
    return max(0.5 * model.length, 1.0 / model.max_curvature)


def _with_heading_leads(
    route: Route, scenario: Scenario, model: SliderPusher, room: float = 1.0
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Route points with leads along given start and goal headings, and which are arc points.

    A short straight lead leaves the start along its heading (and reaches the goal along
    its heading); where the route then turns back (by more than 90 degrees), an arc of 1.5 times
    the minimum turning radius turns it around first, so the initial guess never reverses.
    ``room`` scales the lead and the arc.
    """
    pts = route.points
    radius = room * 1.5 / model.max_curvature  # 1.5 x the minimum turning radius
    lead = room * _lead(model)
    head: list[NDArray[np.float64]] = [pts[0]]
    tail: list[NDArray[np.float64]] = [pts[-1]]
    head_arc: list[NDArray[np.float64]] = []
    tail_arc: list[NDArray[np.float64]] = []
    inner = list(pts[1:-1])
    if scenario.start.heading is not None:
        e = np.array([-np.sin(scenario.start.heading), np.cos(scenario.start.heading)])
        head.append(pts[0] + lead * e)
        head_arc = _turn_arc(head[-1], e, inner[0] if inner else pts[-1], radius)
    if scenario.goal.heading is not None:
        e = np.array([-np.sin(scenario.goal.heading), np.cos(scenario.goal.heading)])
        tail.append(pts[-1] - lead * e)
        tail_arc = _turn_arc(tail[-1], -e, inner[-1] if inner else head[-1], radius)
    points = head + head_arc + inner + tail_arc[::-1] + tail[::-1]
    arc = np.zeros(len(points), dtype=bool)
    arc[len(head) : len(head) + len(head_arc)] = True
    arc[len(points) - len(tail) - len(tail_arc) : len(points) - len(tail)] = True
    return np.array(points), arc


def _problem(
    scenario: Scenario,
    model: SliderPusher,
    obstacles: Obstacles,
    n_control: int,
    options: PlannerOptions,
    margin: float = 0.0,
    n_grid: int | None = None,
    knots: NDArray[np.float64] | None = None,
) -> GeometricProblem:
    """The step-1 problem of a scenario for a spline with ``n_control`` control points."""
    return GeometricProblem(
        model,
        (scenario.start.x, scenario.start.y, scenario.start.heading),
        (scenario.goal.x, scenario.goal.y, scenario.goal.heading),
        obstacles,
        scenario.clearance,
        None if scenario.workspace is None else scenario.workspace.bounds,
        n_control,
        GeometricOptions(
            n_grid=n_grid or max(options.n_grid, 6 * n_control),
            clearance_margin=margin,
            activation_distance=max(model.width, model.length),
        ),
        knots,
    )


# the scales of the heading leads and arcs of the initial guesses, tried in turn
_ROOMS = (1.0, 2.0, 4.0)

# step-2 failures that a finer step-1 grid repairs: the path stops or reverses between points
_DEFECTS_BETWEEN_POINTS = ("requires_pulling", "singular_path")


def _solve_candidate(
    scenario: Scenario,
    model: SliderPusher,
    obstacles: Obstacles,
    candidate: _Candidate,
    options: PlannerOptions,
    margin: float = 0.0,
    n_grid: int | None = None,
    room: float = 1.0,
    longest: float = np.inf,
) -> tuple[GeometricResult, BSplinePath, GeometricProblem]:
    """Step 1 from a candidate route: the result, the initial guess and the problem
    (``longest``: the length of the shortest path solved so far, see :func:`solve_geometric`).

    The spline has uniform knot spans, one more per route vertex (8 to 16 control points),
    plus a knot at every point of a turn-around arc (:func:`~flatpush.planning.routes.knots_from_route`):
    uniform knots alone would smooth a tight turn-around away. Few control points overall
    keep the path smooth: with many, the shortest path hugs the obstacles in tight turns
    that the turn-rate limit then makes slow.

    With a heading given, a guess that turns back or sharply between grid points (its
    spline smooths a tight lead and arc, and ``|c|`` overshoots) starts step 1 far from
    feasible, or in a cusp that the tangent rows must then undo: the leads and arcs are
    made twice, then four times as long (``room``) until the guess is smooth, as long as a
    lead stays within a tenth of the route (longer ones distort a short route: step 1
    then ends in a far longer path).
    """

    def guess(r: float) -> tuple[BSplinePath, GeometricProblem]:
        points, arc = _with_heading_leads(candidate.guess, scenario, model, r)
        spans = int(np.clip(1 + (points.shape[0] - 2) - int(arc.sum()), 3, 11))
        knots = knots_from_route(points, spans, dense=arc)
        n_control = knots.size - 6
        path = BSplinePath(knots, control_points_from_route(points, n_control, knots=knots), 5)
        return path, _problem(scenario, model, obstacles, n_control, options, margin, n_grid, knots)

    roomier = (r for r in (2.0 * room, 4.0 * room) if r * _lead(model) <= 0.1 * candidate.guess.length)
    first = guess(room)
    tried = itertools.chain([first], map(guess, roomier) if _has_heading(scenario) else [])
    initial, problem = next((g for g in tried if not kinked(g[0], model, g[1].tau)), first)
    result = _step1(problem, initial.control_points, options.method, longest)
    return result, initial, problem


def _fine(grid: NDArray[np.float64], factor: int = 10) -> NDArray[np.float64]:
    """Every cell of a solver grid cut into ``factor``: the verification's path samples."""
    frac = np.arange(factor) / factor
    return np.append((grid[:-1, None] + np.diff(grid)[:, None] * frac[None, :]).ravel(), grid[-1])


def _timed(
    scenario: Scenario, model: SliderPusher, path: BSplinePath, options: PlannerOptions
) -> tuple[TimingResult, PiecewiseZTimeLaw | None, float]:
    p = scenario.pusher
    limits = TimingLimits(p.max_speed, p.max_turn_rate, p.max_accel, p.max_angular_accel)
    return fastest_timing(model, path, limits, options.n_timing)


def _refined(
    scenario: Scenario,
    model: SliderPusher,
    problem: GeometricProblem,
    geo: GeometricResult,
    law: PiecewiseZTimeLaw,
    timing: TimingResult,
    report: VerificationReport,
    opts: PlannerOptions,
    stats: dict[str, Any],
    say: Progress,
) -> tuple[BSplinePath, PiecewiseZTimeLaw, TimingResult, VerificationReport]:
    """The joint refinement of a verified two-step plan; the faster verified plan wins.

    Every path here is timed on ``opts.refine_timing_factor`` times step 2's cells, the
    two-step path first. Level 0 refines on step 1's spline; each further level
    (``opts.refine_levels``) inserts a knot in every span and refines again from the best
    verified plan so far, as long as the previous level improved it and the budgets
    (iterations, wall-clock time) last. A level 0 that does not improve on the two-step
    plan is solved once more, its rates starting from step 2's node-wise optimum. Where the
    best plan is a converged refinement and the clearance is positive, a last solve from
    it, on its spline and within the iterations that found it, drops the separating
    lines' extra gap (``GeometricOptions.lean_lines``).
    """
    p = scenario.pusher
    limits = TimingLimits(p.max_speed, p.max_turn_rate, p.max_accel, p.max_angular_accel)
    t0 = time.perf_counter()
    info: dict[str, Any] = {"T_two_step": law.T, "used": False, "attempts": []}
    stats["refine"] = info
    fine = replace(opts, n_timing=opts.refine_timing_factor * opts.n_timing)

    def timed_and_verified(
        path: BSplinePath, tau: NDArray[np.float64]
    ) -> tuple[BSplinePath, PiecewiseZTimeLaw, TimingResult, VerificationReport] | None:
        timing_, law_, _ = _timed(scenario, model, path, fine)
        if law_ is None:
            return None
        return path, law_, timing_, verify(scenario, path, law_, _fine(tau), 10 * fine.n_timing + 1)

    best = (geo.path, law, timing, report)
    if fine.n_timing > opts.n_timing:
        again = timed_and_verified(geo.path, problem.tau)
        if again is not None and again[3].ok and again[1].T < law.T:
            best = again
    info["T_two_step_fine_timing"] = best[1].T
    say(
        f"refinement: the two-step path on {fine.n_timing} timing cells, T = {best[1].T:.4f} s "
        f"({time.perf_counter() - t0:.1f} s)"
    )
    used = 0  # IPOPT iterations
    # the spline of the best refined plan, and its attempt's record (None: the two-step plan)
    best_on: tuple[GeometricProblem, dict[str, Any] | None] = (problem, None)

    def attempt(
        problem: GeometricProblem,
        start: BSplinePath,
        rates: PiecewiseZTimeLaw,
        label: str,
        from_optimum: bool,
        margin: float = 0.0,
        repairs: int = opts.max_repairs,
        max_iter: int = opts.refine_max_iter,
        **record: Any,
    ) -> None:
        """Refine, time and verify, solving again with a clearance margin where the path
        dips below the clearance between grid points (up to ``repairs`` times), within
        ``max_iter`` IPOPT iterations and the budgets."""
        nonlocal best, best_on, used
        for _ in range(1 + repairs):
            left = opts.refine_time_limit - (time.perf_counter() - t0)
            iterations_left = min(opts.refine_max_iter - used, max_iter)
            if left <= 0.0 or iterations_left <= 0:
                return
            ref = refine_path(
                replace(problem, options=replace(problem.options, clearance_margin=margin)),
                start,
                rates,
                limits,
                max_iter=iterations_left,
                time_limit=left,
                from_optimum=from_optimum,
                progress=partial(_heard, say, label, t0),
            )
            used += ref.iterations
            max_iter -= ref.iterations
            entry: dict[str, Any] = {
                "n_control": problem.n_control,
                "status": ref.status,
                "converged": ref.success,
                "iterations": ref.iterations,
                "wall_time_nlp": ref.wall_time,
                "T_estimate": ref.T_estimate,
                "clearance_margin": margin,
                "lean_lines": problem.options.lean_lines,
                **record,
            }
            info["attempts"].append(entry)
            head = f"{label}: {ref.status} in {ref.iterations} iterations"
            # an unsuccessful solve's last iterate is still timed and verified
            finite = np.all(np.isfinite(ref.path.control_points))
            outcome = timed_and_verified(ref.path, problem.tau) if finite else None
            if outcome is None:
                say(f"{head}, its path cannot be timed ({time.perf_counter() - t0:.1f} s)")
                return
            _, law2, _, report2 = outcome
            entry.update(T_refined=law2.T, verified=report2.ok)
            verdict = "verified" if report2.ok else "not verified"
            say(f"{head}, T = {law2.T:.4f} s, {verdict} ({time.perf_counter() - t0:.1f} s)")
            if report2.ok:
                if law2.T < best[1].T:
                    best, best_on = outcome, (problem, entry)
                    info["used"] = True
                return
            # a minimum-time path runs close to the obstacles: where it dips below the
            # clearance between grid points, solve again with a margin
            misses = [c for c in report2.failures if c.kind == "min" and "clearance" in c.name]
            if not misses:
                return
            margin = _clearance_margin(margin, misses, model)

    level, retried = 0, False
    while level <= opts.refine_levels:
        if level:
            problem, start = subdivided(problem, best[0])
        else:
            start = geo.path
        T_before = best[1].T
        # the rates start from the best plan's time law; a first level that does not improve
        # on the two-step plan is tried once more from its node-wise optimum (before the
        # slow-down between the nodes), which the NLP's start is sensitive to: sweep seed 4
        # failed in restoration from the one and reached 3.596 s from the other, and
        # two-blocks the other way round
        node_law = best[2].time_law if retried and level == 0 else None
        attempt(
            problem,
            start,
            best[1] if node_law is None else node_law,
            f"refinement level {level} ({problem.n_control} control points)",
            level > 0,
            level=level,
            start_rates="plan" if node_law is None else "node-wise",
        )
        if best[1].T < T_before:
            level += 1
        elif level == 0 and not retried:  # where a budget ran out, the retry makes no attempt
            retried = True
        else:  # also where a budget ran out: the next level makes no attempt
            break
    # the separating lines' extra gap (LINE_GAP of the slider's size beyond the clearance)
    # keeps them from degenerating where the clearance is zero; elsewhere a last solve from
    # the best refined plan drops it, for the scenario's clearance and no more: from an
    # optimum only, and within the iterations that found it (the NLP can diverge even
    # there: on sweep seed 14 it took the 1818 iterations left without improving T, and
    # from seed 5's failed restoration 248 iterations, 64 s, to an unverified path)
    on, found = best_on
    if found is not None and found["converged"] and on.clearance + found["clearance_margin"] > 0.0:
        attempt(
            replace(on, options=replace(on.options, lean_lines=True)),
            best[0],
            best[1],
            f"refinement without the lines' extra gap ({on.n_control} control points)",
            True,
            margin=found["clearance_margin"],
            repairs=0,
            max_iter=found["iterations"],
            level=found["level"],
            start_rates="plan",
        )
    # the status of the solve whose plan is kept; where none beat the two-step plan, the last
    found = best_on[1] or (info["attempts"][-1] if info["attempts"] else None)
    info["status"] = "not_run" if found is None else found["status"]
    info["T_two_step_over_T_refined"] = law.T / best[1].T
    info["wall_time"] = time.perf_counter() - t0
    say(
        f"refinement: {info['status']}, T = {best[1].T:.4f} s (two-step {law.T:.4f} s, ratio "
        f"{info['T_two_step_over_T_refined']:.4f}) ({info['wall_time']:.2f} s)"
    )
    return best


def _heard(say: Progress, label: str, t0: float, line: str) -> None:
    """A progress line of a refinement solve, with its label and the time since ``t0``."""
    say(f"{label}: {line} ({time.perf_counter() - t0:.1f} s)")


def _clearance_margin(margin: float, misses: list[Check], model: SliderPusher) -> float:
    """``margin`` [m] grown by twice the deepest clearance miss, plus 1e-3 of the slider's size."""
    return margin + 2.0 * max(c.limit - c.worst for c in misses) + 1e-3 * max(model.width, model.length)


def _timed_and_repaired(
    scenario: Scenario,
    model: SliderPusher,
    opts: PlannerOptions,
    geo: GeometricResult,
    initial: BSplinePath,
    problem: GeometricProblem,
    t0: float,
    stats: dict[str, Any],
    say: Progress,
    fail: Callable[..., Plan],
) -> (
    tuple[GeometricResult, GeometricProblem, PiecewiseZTimeLaw, TimingResult, VerificationReport, float]
    | Plan
):
    """Step 2 and the verification of a step-1 result, repaired where it fails between grid
    points; the failed plan where step 2 or a repair's step 1 fails.

    A repair solves step 1 again from the last path, on a grid twice as fine, with margins
    on what was missed (up to ``opts.max_repairs`` times). ``t0`` is when step 1 started.
    """
    report: VerificationReport | None = None
    for repair in range(opts.max_repairs + 1):
        stats["wall_time_geometric"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        timing, law, scale = _timed(scenario, model, geo.path, opts)
        stats["wall_time_timing"] = time.perf_counter() - t1
        if law is None:
            if timing.status not in _DEFECTS_BETWEEN_POINTS or repair == opts.max_repairs:
                return fail(
                    "timing_failed",
                    f"step 2 (timing) failed: {timing.message}",
                    path=geo.path,
                    initial_path=initial,
                    geometric=geo,
                    timing=timing,
                )
            # the path stops or turns back between grid points, where c grows without bound
            clearance, contact_over = [], np.inf
            reason = f"step 2 (timing): {timing.message}"
        else:
            say(f"step 2 (timing): {timing.method}, T = {law.T:.4f} s ({stats['wall_time_timing']:.2f} s)")
            t2 = time.perf_counter()
            report = verify(scenario, geo.path, law, _fine(problem.tau), 10 * opts.n_timing + 1)
            stats["wall_time_verification"] = time.perf_counter() - t2
            misses = [c for c in report.failures if "clearance" in c.name or "contact" in c.name]
            if report.ok or not misses or repair == opts.max_repairs:
                return geo, problem, law, timing, report, scale
            contact = [c for c in misses if c.kind == "max"]
            # the pusher's position follows from c: while c is out of bounds, the clearances
            # are not those of the repaired path, so the contact is repaired first
            clearance = [] if contact else [c for c in misses if c.kind == "min"]
            contact_over = max((c.worst / c.limit - 1.0 for c in contact), default=0.0)
            reason = f"verification: {misses[0].name} missed ({misses[0].worst:.4g} vs {misses[0].limit:.4g})"
        margin = problem.options.clearance_margin
        if clearance:
            margin = _clearance_margin(margin, clearance, model)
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
        t0 = time.perf_counter()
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
        geo = _step1(problem, initial.control_points if singular else geo.path.control_points, opts.method)
        if not geo.success:
            return fail(
                "geometric_failed",
                f"step 1 (geometric) failed while repairing the path between grid points: {geo.status}",
            )
    raise AssertionError("unreachable: the last repair round returns")


def plan(
    scenario: Scenario,
    options: PlannerOptions | None = None,
    progress: Progress | None = None,
    refine: bool = False,
) -> Plan:
    """Plan the fastest collision-free push of a scenario (two-step method).

    Parameters
    ----------
    scenario : Scenario
        From :func:`flatpush.load_scenario` or :func:`flatpush.planning.scenario.parse_scenario`.
    options : PlannerOptions, optional
    progress : callable, optional
        Called with one line of text at each stage.
    refine : bool
        After the two-step plan, optimise path and timing jointly for minimum time
        (:mod:`flatpush.planning.refine`); the refined plan is re-timed exactly, verified,
        and kept only if it is faster. ``stats['refine']`` reports ``T_two_step / T_refined``.

    Returns
    -------
    Plan
        Never None; ``success`` is False with a status and a message naming the step that
        failed and why.
    """
    if not isinstance(scenario, Scenario):
        raise InvalidInputError(
            f"scenario: expected a Scenario (from load_scenario or parse_scenario), got {type(scenario).__name__}"
        )
    if options is not None and not isinstance(options, PlannerOptions):
        raise InvalidInputError(f"options: expected PlannerOptions, got {type(options).__name__}")
    opts = options or PlannerOptions()
    say = progress or (lambda _msg: None)
    t_start = time.perf_counter()
    model = scenario.model()
    stats: dict[str, Any] = {}

    def fail(status: str, message: str, **extra: Any) -> Plan:
        stats["wall_time_total"] = time.perf_counter() - t_start
        return Plan(False, status, message, float("inf"), scenario, stats=stats, **extra)

    for name, pose, status in (
        ("start", scenario.start, "infeasible_start"),
        ("goal", scenario.goal, "infeasible_goal"),
    ):
        why = _pose_problem(name, pose, scenario, model)
        if why is not None:
            return fail(status, why)

    t0 = time.perf_counter()
    candidates = _candidates(scenario, model, opts)
    stats["wall_time_routes"] = time.perf_counter() - t0
    stats["candidates"] = [{"bound": c.bound, "guess_length": c.guess.length} for c in candidates]
    if not candidates:
        return fail("no_route", "no route is wide enough for the slider between start and goal")
    say(
        f"routes: {len(candidates)} homotopy class(es), shortest bound {candidates[0].bound:.3f} m ({stats['wall_time_routes']:.2f} s)"
    )

    obstacles = Obstacles.from_vertices(list(scenario.obstacles))
    t0 = time.perf_counter()
    solved: list[tuple[GeometricResult, BSplinePath, GeometricProblem]] = []
    tried: list[dict[str, Any]] = []
    # with a heading given, a guess whose leads and turn-around arcs are too tight for its
    # spline can leave IPOPT locally infeasible: the classes are tried again with both
    # twice, then four times as long
    rooms = _ROOMS if _has_heading(scenario) else _ROOMS[:1]
    for room in rooms:
        if solved:
            break
        for k, cand in enumerate(candidates[: opts.max_candidates]):
            shortest = min((r[0].length for r in solved), default=np.inf)
            if cand.bound >= shortest:
                break
            result, initial, problem = _solve_candidate(
                scenario, model, obstacles, cand, opts, room=room, longest=shortest
            )
            tried.append(
                {
                    "candidate": k,
                    "room": room,
                    "status": result.status,
                    "length": result.length,
                    "iterations": result.iterations,
                    "wall_time": result.wall_time,
                }
            )
            roomier = "" if room == 1.0 else f" (leads and arcs x{room:g})"
            say(
                f"step 1 (geometric), candidate {k + 1}{roomier}: {result.status}, length {result.length:.3f} m, {result.iterations} iterations ({result.wall_time:.2f} s)"
            )
            if result.success:
                solved.append((result, initial, problem))
    stats["geometric_candidates"] = tried
    if not solved:
        stats["wall_time_geometric"] = time.perf_counter() - t0
        statuses = ", ".join(t["status"] for t in tried)
        return fail("geometric_failed", f"step 1 (geometric) failed on every candidate route ({statuses})")

    # the shortest path first; where it cannot be timed or repaired, the next shortest
    first_failure: Plan | None = None
    ordered = sorted(solved, key=lambda r: r[0].length)
    for i, (geo, initial, problem) in enumerate(ordered):
        outcome = _timed_and_repaired(scenario, model, opts, geo, initial, problem, t0, stats, say, fail)
        if not isinstance(outcome, Plan):
            break
        first_failure = first_failure or outcome
        if i + 1 < len(ordered):
            say(f"{outcome.message}; trying the next homotopy class")
    else:
        assert first_failure is not None
        return first_failure
    geo, problem, law, timing, report, scale = outcome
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
        "status": timing.status,
        "method": timing.method,
        "wall_time": timing.wall_time,
        "n_cells": timing.n_cells,
        "scale_between_nodes": scale,
    }
    path = geo.path
    if refine and report.ok:
        path, law, timing, report = _refined(
            scenario, model, problem, geo, law, timing, report, opts, stats, say
        )
    trajectory = trajectory_from_path(model, path, law, n=max(opts.n_samples, 501))
    stats["wall_time_total"] = time.perf_counter() - t_start
    if report.ok:
        status, message = "success", f"planned a push of {path.length:.3f} m in T = {law.T:.4f} s"
        say(
            f"verification: {len(report.checks)} checks passed on {report.n_geometry_samples} path and "
            f"{report.n_time_samples} time samples ({stats['wall_time_verification']:.2f} s)"
        )
    else:
        worst = report.failures[0]
        status = "verification_failed"
        message = f"verification failed: {worst.name} = {worst.worst:.6g} against limit {worst.limit:.6g}"
    return Plan(
        report.ok,
        status,
        message,
        law.T,
        scenario,
        trajectory=trajectory,
        path=path,
        initial_path=initial,
        geometric=geo,
        timing=timing,
        time_law=law,
        verification=report,
        stats=stats,
    )
