"""Success rate of the planner on varied random scenarios.

Run: ``.venv/bin/python -m bench.sweep [--seeds N] [--first K]``. Each seed draws a
scenario unlike the examples: slider sides 0.3-1.5 m (either pressure model), pusher
radius, speed and turn-rate limits, acceleration limits on about a third, fixed start and
goal headings on about 60% each, a rectangular workspace of 12-30 m sides, and up to 11
obstacles (convex heptagons' hulls and L-shapes, a third of them non-convex). Obstacles
keep 1.3 times the slider's diagonal plus the pusher's diameter from each other and from
the walls, and twice the diagonal plus 1 m from the start and goal, so a route exists.
Prints every plan's status and a summary, and writes ``bench/results/sweep.md``, with how
closely each plan's ``trajectory.csv`` replays its motion (the worst push of each plan's
``verification.replay``; the worst over all plans is reported).

With ``--refine`` each scenario is planned with ``refine=True`` instead, and every plan is
also checked by :func:`bench.peers.check.check_plan` (shapely and the flat maps, apart from
the planner's verification); the table of every seed's two-step and refined T goes to
``bench/results/sweep_refine.md``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from bench.peers.check import check_plan
from bench.provenance import measured_by
from bench.refine_stats import attempt_label, refine_attempts
from flatpush.planning.planner import Plan, plan
from flatpush.planning.result import PlanStatus
from flatpush.scenario import Scenario, parse_scenario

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


def _refined_row(seed: int, result: Plan, wall: float) -> dict[str, Any]:
    """One seed's refined plan: its T against the two-step T, the levels' IPOPT statuses and
    the independent check."""
    info = result.stats.get("refine", {})
    levels = " ".join(f"{attempt_label(a)}:{a['status']}" for a in refine_attempts(result))
    checked = check_plan(result).ok if result.status == "success" else False
    T2 = info.get("T_two_step", float("nan"))
    return {
        "seed": seed,
        "status": result.status,
        "checked": checked,
        "wall": wall,
        "T_two_step": T2,
        "T": result.T,
        "ratio": T2 / result.T if result.status == "success" else float("nan"),
        "levels": levels or "not run",
    }


def _refine_report(rows: list[dict[str, Any]], args: argparse.Namespace) -> list[str]:
    ok = [r for r in rows if r["status"] == "success"]
    checked = sum(r["checked"] for r in ok)
    ratios = np.array([r["ratio"] for r in rows])  # NaN where no plan
    walls = np.array([r["wall"] for r in rows])
    improved = int(np.sum(ratios > 1.0 + 1e-9))
    lines = [
        measured_by(f"python -m bench.sweep --refine --seeds {args.seeds} --first {args.first}"),
        "",
        f"**{len(ok)}/{len(rows)} planned, {checked}/{len(ok)} pass the independent check**; the refinement "
        f"made {improved} faster. T two-step / T refined: median {np.nanmedian(ratios):.4f}, "
        f"max {np.nanmax(ratios):.4f}. Wall time (refinement included) median {np.median(walls):.1f} s, "
        f"max {walls.max():.1f} s.",
        "",
        "'levels' lists each refinement attempt as level:IPOPT status ('lean': the last solve, "
        "without the separating lines' extra gap); a plan that the refinement did not make faster "
        "is the two-step plan.",
        "",
        "| seed | status | checked | wall [s] | T two-step [s] | T refined [s] | two-step / refined | levels |",
        "|---|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {r['seed']} | {r['status']} | {'yes' if r['checked'] else 'no'} | {r['wall']:.1f} | "
        f"{r['T_two_step']:.7g} | {r['T']:.7g} | {r['ratio']:.4f} | {r['levels']} |"
        for r in rows
    ]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100, help="number of scenarios")
    parser.add_argument("--first", type=int, default=0, help="first seed")
    parser.add_argument("--refine", action="store_true", help="plan with refine=True and check each plan")
    parser.add_argument("--output", type=Path, default=RESULTS)
    parser.add_argument(
        "--compare",
        type=Path,
        default=None,
        help="a sweep.json of another run over the same seeds: report the change of T against it",
    )
    args = parser.parse_args()
    args.output.mkdir(parents=True, exist_ok=True)
    rows, refined = [], []
    replays: dict[int, dict[str, Any] | None] = {}
    for seed in range(args.first, args.first + args.seeds):
        scenario, data = varied_scenario(seed)
        t0 = time.perf_counter()
        result = plan(scenario, refine=args.refine)
        wall = time.perf_counter() - t0
        if args.refine:
            row = _refined_row(seed, result, wall)
            refined.append(row)
            print(
                f"{seed:4d} {row['status']:10s} checked {row['checked']!s:5s} {wall:6.1f} s  "
                f"T {row['T_two_step']:.7g} -> {row['T']:.7g} s  {row['levels']}",
                flush=True,
            )
            continue
        rows.append((seed, result.status, wall, len(data["obstacles"]), result.message, result.T))
        replays[seed] = _replay_of(result)
        print(
            f"{seed:4d} {result.status:20s} {wall:6.2f} s  {len(data['obstacles']):2d} obstacles  {result.message}"
        )
    if args.refine:
        (args.output / "sweep_refine.md").write_text("\n".join(_refine_report(refined, args)) + "\n")
        return
    counts = Counter(r[1] for r in rows)
    walls = np.array([r[2] for r in rows])
    summary = ", ".join(f"{k} {v}" for k, v in counts.most_common())
    print(
        f"{counts[PlanStatus.SUCCESS]}/{len(rows)} succeeded ({summary}); wall median {np.median(walls):.2f} s, max {walls.max():.2f} s"
    )
    lines = [
        measured_by(f"python -m bench.sweep --seeds {args.seeds} --first {args.first}"),
        "",
        f"**{counts[PlanStatus.SUCCESS]}/{len(rows)} succeeded** ({summary}); wall time median "
        f"{np.median(walls):.2f} s, 90th percentile {np.percentile(walls, 90):.2f} s, max {walls.max():.2f} s.",
        "",
        "| seed | status | wall [s] | obstacles | message |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| {s} | {st} | {w:.2f} | {n} | {m} |" for s, st, w, n, m, _ in rows if st != "success"]
    lines += ["", *_replay_summary(replays)]
    record = [
        {"seed": s, "status": st, "wall": w, "T": T, "replay": replays[s]} for s, st, w, _, _, T in rows
    ]
    if args.compare is not None:
        lines += [
            "",
            *_comparison(record, json.loads(args.compare.read_text(encoding="utf-8")), args.compare),
        ]
    (args.output / "sweep.md").write_text("\n".join(lines) + "\n")
    (args.output / "sweep.json").write_text(json.dumps(record, indent=1) + "\n")


def _replay_of(result: Plan) -> dict[str, Any] | None:
    """How the rows of a plan's trajectory.csv replay it: its worst push's entry of
    ``verification.replay``, with the miss over the tolerance (None without a plan)."""
    report = result.verification
    worst = None if report is None or not result.success else report.worst_replay
    if worst is None:
        return None
    return {**worst.to_dict(), "ratio": worst.error.ratio}


def _replay_summary(replays: dict[int, dict[str, Any] | None]) -> list[str]:
    """The worst replay of the rows over every plan, against the tolerances."""
    done = {seed: r for seed, r in replays.items() if r is not None}
    if not done:
        return []
    seed = max(done, key=lambda k: done[k]["ratio"])
    worst = done[seed]
    position = max(r["position_error"] / r["position_tolerance"] for r in done.values())
    heading = max(r["heading_error"] / r["heading_tolerance"] for r in done.values())
    rows = np.array([r["rows"] for r in done.values()])
    within = sum(r["ok"] for r in done.values())
    return [
        "**trajectory.csv replays its motion** (each row integrated under eq. (dk) to the next, the "
        f"inputs linear between them): within the tolerances on {within}/{len(done)} plans. The worst "
        f"position miss is {position:.3g} of its tolerance (1e-4 of the slider's size), the worst heading "
        f"miss {heading:.3g} of its (1e-3 rad); the worst plan, seed {seed}, misses by "
        f"{worst['position_error']:.3g} m and {worst['heading_error']:.3g} rad on {worst['rows']} rows. "
        f"Rows per plan: median {np.median(rows):.0f}, max {rows.max()}.",
    ]


def _comparison(rows: list[dict[str, Any]], other: list[dict[str, Any]], source: Path) -> list[str]:
    """The change of T against another run's, over the seeds both planned."""
    before = {r["seed"]: r for r in other}
    both = [(r, before[r["seed"]]) for r in rows if r["seed"] in before]
    ok = [(r["T"], b["T"]) for r, b in both if r["status"] == "success" and b["status"] == "success"]
    change = np.array([t / u - 1.0 for t, u in ok])
    walls = np.array([r["wall"] / b["wall"] for r, b in both])
    q = np.percentile(change, [0, 10, 50, 90, 100]) if change.size else np.full(5, np.nan)
    return [
        f"Against `{source}` ({len(both)} seeds in both runs; {len(ok)} planned by both; the other run's "
        f"successes {sum(b['status'] == 'success' for _, b in both)}):",
        "",
        "| T / T other - 1 | min | 10th pct | median | 90th pct | max |",
        "|---|---|---|---|---|---|",
        "| | " + " | ".join(f"{v:+.4f}" for v in q) + " |",
        "",
        f"Shorter on {int(np.sum(change < -1e-6))}, within 1e-6 on {int(np.sum(np.abs(change) <= 1e-6))}, "
        f"longer on {int(np.sum(change > 1e-6))}. Wall time / the other run's: median "
        f"{np.median(walls):.3f}, 90th percentile {np.percentile(walls, 90):.3f}.",
    ]


if __name__ == "__main__":
    main()
