"""Random obstacle fields for benchmarks and tests (fixed seeds, reproducible)."""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray

from .files import parse_scenario
from .spec import Scenario

__all__ = ["clutter_field", "pocket_field", "random_field"]


def random_field(n_obstacles: int, seed: int, spacing: float = 4.2) -> Scenario:
    """A square workspace with ``n_obstacles`` random convex polygons between start and goal.

    The slider is the paper's (a = b = 1 m, r = 0.2 m, |v_p| < 20 m/s, |omega_p| < 5 rad/s).
    Polygons are convex hulls of 6 random points in disks of radius 0.5-1.3 m, placed by
    rejection so that every two are at least 2.2 m apart (more than the 1.8 m a slider and
    its pusher sweep) and the start and goal stay 2.5 m clear: a route always exists. The
    workspace side grows with ``sqrt(n_obstacles)`` to keep the density comparable.

    Parameters
    ----------
    n_obstacles : int
        Number of polygons, >= 0.
    seed : int
        Seed of ``numpy.random.default_rng``.
    spacing : float
        Workspace side per square root of the obstacle count [m].

    Returns
    -------
    Scenario

    Examples
    --------
    >>> len(random_field(8, seed=1).obstacles)
    8
    """
    rng = np.random.default_rng(seed)
    side = spacing * np.sqrt(max(n_obstacles, 1)) + 6.0
    start, goal = np.array([1.5, 1.5]), np.array([side - 1.5, side - 1.5])
    placed: list[shapely.Polygon] = []
    attempts = 0
    while len(placed) < n_obstacles and attempts < 20000:
        attempts += 1
        centre = rng.uniform(1.0, side - 1.0, 2)
        radius = rng.uniform(0.5, 1.3)
        angle = rng.uniform(0.0, 2 * np.pi, 6)
        rad = radius * np.sqrt(rng.uniform(0.3, 1.0, 6))
        pts = centre + np.column_stack([rad * np.cos(angle), rad * np.sin(angle)])
        poly = shapely.convex_hull(shapely.multipoints(pts))
        if not isinstance(poly, shapely.Polygon) or poly.area < 0.2:
            continue
        if min(poly.distance(shapely.Point(start)), poly.distance(shapely.Point(goal))) < 2.5:
            continue
        if (
            poly.bounds[0] < 0.3
            or poly.bounds[1] < 0.3
            or poly.bounds[2] > side - 0.3
            or poly.bounds[3] > side - 0.3
        ):
            continue
        if any(poly.distance(q) < 2.2 for q in placed):
            continue
        placed.append(poly)
    obstacles = [np.round(np.asarray(p.exterior.coords)[:-1], 4).tolist() for p in placed]
    data = {
        "slider": {"width": 1.0, "length": 1.0, "beta": "uniform"},
        "pusher": {"radius": 0.2, "max_speed": 20.0, "max_turn_rate": 5.0},
        "start": {"x": float(start[0]), "y": float(start[1])},
        "goal": {"x": float(goal[0]), "y": float(goal[1])},
        "clearance": 0.01,
        "workspace": {"xmin": 0.0, "xmax": float(side), "ymin": 0.0, "ymax": float(side)},
        "obstacles": obstacles,
    }
    return parse_scenario(data)


def clutter_field(
    n_obstacles: int = 300,
    seed: int = 0,
    side: float = 10.0,
    square: float = 0.05,
    goal_outside: bool = False,
) -> Scenario:
    """A field cluttered with many small square obstacles, for the planner's scaling.

    ``n_obstacles`` squares of side ``square`` [m] at uniformly random positions on a
    ``side`` x ``side`` m field, none within 0.6 m of the start (near one corner) or the
    goal (near the opposite one, or 2 m beyond the field with ``goal_outside``). The slider
    is 0.30 x 0.25 m (limit-surface beta), the pusher a 0.05 m disk at up to 1 m/s and
    3 rad/s; there is no workspace.

    Examples
    --------
    >>> len(clutter_field(50, seed=1).obstacles)
    50
    """
    rng = np.random.default_rng(seed)
    start = np.array([0.5, 0.5])
    goal = np.array([side + 2.0, side + 2.0]) if goal_outside else np.array([side - 0.5, side - 0.5])
    centres: list[NDArray[np.float64]] = []
    while len(centres) < n_obstacles:
        c = rng.uniform(0.0, side, 2)
        if min(np.linalg.norm(c - start), np.linalg.norm(c - goal)) >= 0.6:
            centres.append(c)
    h = 0.5 * square
    corners = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    data = {
        "slider": {"width": 0.30, "length": 0.25, "beta": "limit_surface"},
        "pusher": {"radius": 0.05, "max_speed": 1.0, "max_turn_rate": 3.0},
        "start": {"x": float(start[0]), "y": float(start[1])},
        "goal": {"x": float(goal[0]), "y": float(goal[1])},
        "clearance": 0.01,
        "obstacles": [np.round(c + corners, 4).tolist() for c in centres],
    }
    return parse_scenario(data)


def pocket_field(seed: int) -> Scenario:
    """A goal with a heading inside a U-shaped pocket, one non-convex obstacle open
    towards the start.

    The slider is a rectangle of sides 0.4-0.8 m (either beta), the pusher a disk of
    0.05-0.15 m at up to 1-3 m/s and 2-5 rad/s. The pocket's inside is 2-3.2 times the
    slider's reach wide (its diagonal plus the pusher's diameter) and 1.6-2.6 reaches
    deep, behind a mouth turned anywhere; its walls are 0.3 m thick: room for the slider
    to turn in. The goal lies in the middle of the inside, at any heading; the start is
    3-6 m out of the mouth, within 45 degrees of its axis, heading free.

    Examples
    --------
    >>> scenario = pocket_field(3)
    >>> len(scenario.obstacles), scenario.goal.heading is not None
    (1, True)
    """
    rng = np.random.default_rng(seed)
    width, length = (float(v) for v in np.round(rng.uniform(0.4, 0.8, 2), 3))
    radius = float(np.round(rng.uniform(0.05, 0.15), 3))
    reach = float(np.hypot(width, length)) + 2.0 * radius
    half = reach * rng.uniform(1.0, 1.6)
    depth = reach * rng.uniform(1.6, 2.6)
    wall = 0.3
    # the pocket in its own frame: the mouth at x = 0, the inside towards +x
    outline = np.array(
        [
            [0.0, -half - wall],
            [depth + wall, -half - wall],
            [depth + wall, half + wall],
            [0.0, half + wall],
            [0.0, half],
            [depth, half],
            [depth, -half],
            [0.0, -half],
        ]
    )
    turn = rng.uniform(-np.pi, np.pi)
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    goal = np.array([0.5 * depth, 0.0])
    away = rng.uniform(3.0, 6.0)
    bearing = np.pi + rng.uniform(-0.25 * np.pi, 0.25 * np.pi)
    start = away * np.array([np.cos(bearing), np.sin(bearing)])
    data = {
        "slider": {"width": width, "length": length, "beta": str(rng.choice(["uniform", "limit_surface"]))},
        "pusher": {
            "radius": radius,
            "max_speed": float(np.round(rng.uniform(1.0, 3.0), 2)),
            "max_turn_rate": float(np.round(rng.uniform(2.0, 5.0), 2)),
        },
        "start": dict(zip(("x", "y"), np.round(rot @ start, 4).tolist(), strict=True)),
        "goal": {
            **dict(zip(("x", "y"), np.round(rot @ goal, 4).tolist(), strict=True)),
            "heading": float(np.round(rng.uniform(-np.pi, np.pi), 4)),
        },
        "clearance": 0.02,
        "obstacles": [np.round(outline @ rot.T, 4).tolist()],
    }
    return parse_scenario(data)
