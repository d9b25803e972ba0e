"""Initial guesses of step 1: candidate routes, with heading leads, fitted by B-splines.

The planner's step 1 starts from a route of each candidate homotopy class
(:mod:`flatpush.planning.routes.visibility`): where a start or goal heading is given, the route gets
a short lead along it and, where it then turns back, an arc; a clamped degree-5 B-spline
fitted to it is the initial path, on a knot vector that follows the route. The same guesses
are what a peer method needs to start from the planner's own point
(:func:`initial_guesses`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from ...model import SliderPusher
from ...paths import BSplinePath
from ...scenario import Scenario
from ..obstacles import Obstacles
from ..options import PlannerOptions
from ..path.problem import DEGREE, GeometricOptions, GeometricProblem, kinked
from .visibility import Route, control_points_from_route, knots_from_route, visibility_routes

__all__ = [
    "ROOMS",
    "Candidate",
    "InitialGuess",
    "candidates",
    "has_heading",
    "initial_guess",
    "initial_guesses",
]


@dataclass(frozen=True, eq=False)
class Candidate:
    """A homotopy class of routes from start to goal.

    Attributes
    ----------
    signature : tuple of int
        The class (:func:`~flatpush.planning.routes.visibility.homotopy_signature`).
    bound : float
        The class's route length at the slider's inscribed radius [m]: about a lower bound
        on any path in it.
    route : Route
        Its route with the most room, the initial guess.
    """

    signature: tuple[int, ...]
    bound: float
    route: Route


def candidates(scenario: Scenario, model: SliderPusher, options: PlannerOptions) -> list[Candidate]:
    """The candidate homotopy classes of a scenario, shortest bound first: routes in
    visibility graphs of the obstacles inflated by the slider's full reach with the pusher
    (room to turn), by its inscribed radius (the least any route needs), and in between."""
    clr = scenario.clearance
    inscribed = 0.5 * min(model.width, model.length) + clr
    reach = max(model.circumradius, model.alpha + model.pusher_radius)
    levels = [reach + clr, 0.5 * (reach + inscribed) + clr, inscribed]
    ws = None if scenario.workspace is None else scenario.workspace.bounds
    polygons = tuple(shapely.Polygon(v) for v in scenario.obstacles)
    best: dict[tuple[int, ...], Candidate] = {}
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
                best[route.signature] = Candidate(route.signature, route.length, route)
            else:  # smaller inflation: a tighter bound, keep the roomier guess
                best[route.signature] = Candidate(route.signature, min(old.bound, route.length), old.route)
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


def has_heading(scenario: Scenario) -> bool:
    """Whether a start or goal heading is given (only then are there leads and arcs)."""
    return scenario.start.heading is not None or scenario.goal.heading is not None


def lead_length(model: SliderPusher) -> float:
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
    lead = room * lead_length(model)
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


def step1_problem(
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
            contact_margin=max(GeometricOptions.contact_margin, scenario.margins.contact),
            activation_distance=max(model.width, model.length),
        ),
        knots,
    )


#: The scales of the heading leads and arcs of the initial guesses, tried in turn.
ROOMS = (1.0, 2.0, 4.0)


@dataclass(frozen=True, eq=False)
class InitialGuess:
    """The start of step 1 on a candidate route.

    Attributes
    ----------
    candidate : Candidate
    room : float
        The scale of its heading leads and arcs.
    path : BSplinePath
        The initial path, on the problem's spline.
    problem : GeometricProblem
        Step 1's problem on that spline.
    """

    candidate: Candidate
    room: float
    path: BSplinePath
    problem: GeometricProblem


def _fitted(
    scenario: Scenario,
    model: SliderPusher,
    obstacles: Obstacles,
    candidate: Candidate,
    options: PlannerOptions,
    room: float,
    margin: float,
    n_grid: int | None,
) -> InitialGuess:
    points, arc = _with_heading_leads(candidate.route, scenario, model, room)
    spans = int(np.clip(1 + (points.shape[0] - 2) - int(arc.sum()), 3, 11))
    knots = knots_from_route(points, spans, dense=arc)
    n_control = knots.size - DEGREE - 1
    path = BSplinePath(knots, control_points_from_route(points, n_control, knots=knots), DEGREE)
    problem = step1_problem(scenario, model, obstacles, n_control, options, margin, n_grid, knots)
    return InitialGuess(candidate, room, path, problem)


def initial_guess(
    scenario: Scenario,
    model: SliderPusher,
    obstacles: Obstacles,
    candidate: Candidate,
    options: PlannerOptions,
    room: float = 1.0,
    margin: float = 0.0,
    n_grid: int | None = None,
) -> InitialGuess:
    """The initial path and step-1 problem of a candidate route.

    The spline has uniform knot spans, one more per route vertex (8 to 16 control points),
    plus a knot at every point of a turn-around arc (:func:`~flatpush.planning.routes.visibility.knots_from_route`):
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
    first = _fitted(scenario, model, obstacles, candidate, options, room, margin, n_grid)
    if not has_heading(scenario):
        return first
    rooms = (r for r in (2.0 * room, 4.0 * room) if r * lead_length(model) <= 0.1 * candidate.route.length)
    roomier = (_fitted(scenario, model, obstacles, candidate, options, r, margin, n_grid) for r in rooms)
    tried = itertools.chain([first], roomier)
    return next((g for g in tried if not kinked(g.path, model, g.problem.tau)), first)


def initial_guesses(scenario: Scenario, options: PlannerOptions | None = None) -> list[InitialGuess]:
    """The planner's first initial guess of each candidate class it would try, shortest
    bound first (at most ``options.max_candidates``)."""
    opts = options or PlannerOptions()
    model = scenario.model()
    obstacles = Obstacles.from_vertices(list(scenario.obstacles))
    return [
        initial_guess(scenario, model, obstacles, c, opts)
        for c in candidates(scenario, model, opts)[: opts.max_candidates]
    ]
