"""Success rate of the planner on varied random scenarios.

Run: ``.venv/bin/python bench/sweep.py [--seeds N] [--first K]``. Each seed draws a
scenario unlike the examples: slider sides 0.3-1.5 m (either pressure model), pusher
radius, speed and turn-rate limits, acceleration limits on about a third, fixed start and
goal headings on about 60% each, a rectangular workspace of 12-30 m sides, and up to 11
obstacles (convex heptagons' hulls and L-shapes, a third of them non-convex). Obstacles
keep 1.3 times the slider's diagonal plus the pusher's diameter from each other and from
the walls, and twice the diagonal plus 1 m from the start and goal, so a route exists.
Prints every plan's status and a summary, and writes ``bench/results/sweep.md``.
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from flatpush.planning.planner import plan
from flatpush.planning.scenario import Scenario, parse_scenario

RESULTS = Path(__file__).resolve().parent / "results"


def _obstacle(rng: np.random.Generator, centre: np.ndarray) -> shapely.Polygon:
    """A convex hull of 7 random points, or (30%) a rotated L-shape."""
    if rng.uniform() < 0.3:
        side, arm = rng.uniform(0.8, 2.0), rng.uniform(0.3, 0.6)
        pts = np.array([[0, 0], [side, 0], [side, arm], [arm, arm], [arm, side], [0, side]]) - side / 2
        a = rng.uniform(0.0, 2.0 * np.pi)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        return shapely.Polygon(centre + pts @ rot.T)
    ang = rng.uniform(0.0, 2.0 * np.pi, 7)
    rad = rng.uniform(0.4, 1.5) * np.sqrt(rng.uniform(0.3, 1.0, 7))
    return shapely.convex_hull(
        shapely.multipoints(centre + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]))
    )


def varied_scenario(seed: int) -> tuple[Scenario, dict[str, Any]]:
    """The scenario of ``seed`` and its data (the scenario file's fields)."""
    rng = np.random.default_rng(seed)
    width, length = rng.uniform(0.3, 1.5, 2)
    radius = min(0.3, rng.uniform(0.05, 0.3) * min(width, length) / 0.5)
    diag = float(np.hypot(width, length))
    n_obstacles = int(rng.integers(1, 12))
    side_x, side_y = rng.uniform(12.0, 30.0, 2)
    start = np.array([3.0, rng.uniform(3.0, side_y - 3.0)])
    goal = np.array([side_x - 3.0, rng.uniform(3.0, side_y - 3.0)])
    gap = 1.3 * (diag + 2.0 * radius) + 0.3
    placed: list[shapely.Polygon] = []
    for _ in range(5000):
        if len(placed) == n_obstacles:
            break
        poly = _obstacle(rng, rng.uniform([1.0, 1.0], [side_x - 1.0, side_y - 1.0]))
        if not isinstance(poly, shapely.Polygon) or poly.area < 0.15:
            continue
        if min(poly.distance(shapely.Point(start)), poly.distance(shapely.Point(goal))) < 2.0 * diag + 1.0:
            continue
        x0, y0, x1, y1 = poly.bounds
        if min(x0, y0, side_x - x1, side_y - y1) < gap or any(poly.distance(q) < gap for q in placed):
            continue
        placed.append(poly)
    pusher = {
        "radius": float(radius),
        "max_speed": float(rng.uniform(0.5, 20.0)),
        "max_turn_rate": float(rng.uniform(1.0, 6.0)),
    }
    if rng.uniform() < 0.3:
        pusher["max_accel"] = float(rng.uniform(1.0, 20.0))
        pusher["max_angular_accel"] = float(rng.uniform(2.0, 20.0))
    poses = []
    for point in (start, goal):
        pose = {"x": float(point[0]), "y": float(point[1])}
        if rng.uniform() < 0.6:
            pose["heading"] = float(rng.uniform(-1.2, 1.2))
        poses.append(pose)
    data = {
        "slider": {
            "width": float(width),
            "length": float(length),
            "beta": ["uniform", "limit_surface"][int(rng.integers(2))],
        },
        "pusher": pusher,
        "start": poses[0],
        "goal": poses[1],
        "clearance": float(rng.uniform(0.0, 0.1)),
        "workspace": {"xmin": 0.0, "xmax": float(side_x), "ymin": 0.0, "ymax": float(side_y)},
        "obstacles": [np.round(np.asarray(p.exterior.coords)[:-1], 4).tolist() for p in placed],
    }
    return parse_scenario(data), data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100, help="number of scenarios")
    parser.add_argument("--first", type=int, default=0, help="first seed")
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args()
    rows = []
    for seed in range(args.first, args.first + args.seeds):
        scenario, data = varied_scenario(seed)
        t0 = time.perf_counter()
        result = plan(scenario)
        wall = time.perf_counter() - t0
        rows.append((seed, result.status, wall, len(data["obstacles"]), result.message))
        print(
            f"{seed:4d} {result.status:20s} {wall:6.2f} s  {len(data['obstacles']):2d} obstacles  {result.message}"
        )
    counts = Counter(r[1] for r in rows)
    walls = np.array([r[2] for r in rows])
    summary = ", ".join(f"{k} {v}" for k, v in counts.most_common())
    print(
        f"{counts['success']}/{len(rows)} succeeded ({summary}); wall median {np.median(walls):.2f} s, max {walls.max():.2f} s"
    )
    revision = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    lines = [
        f"Measured by `bench/sweep.py --seeds {args.seeds} --first {args.first}` at revision `{revision}` "
        f"on {platform.machine()}, Python {platform.python_version()}.",
        "",
        f"**{counts['success']}/{len(rows)} succeeded** ({summary}); wall time median "
        f"{np.median(walls):.2f} s, 90th percentile {np.percentile(walls, 90):.2f} s, max {walls.max():.2f} s.",
        "",
        "| seed | status | wall [s] | obstacles | message |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| {s} | {st} | {w:.2f} | {n} | {m} |" for s, st, w, n, m in rows if st != "success"]
    args.output.mkdir(parents=True, exist_ok=True)
    (args.output / "sweep.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
