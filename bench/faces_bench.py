"""Plans that switch faces: the examples, the planning time, the regression, MuJoCo.

Run from the repository's root: ``.venv/bin/python -m bench.faces_bench [--repeats N] [--mujoco]``.

Sections, each measured in this one run on this machine (named in the output):

1. **The face-switching examples** (``examples/scenarios/{box-turn-in-place,
   pentagon-half-turn, triangle-around-block, box-into-slot}.yaml``), planned by
   :func:`flatpush.plan` with its defaults: the segments, T, the verification, and the
   median wall time over repeats. Beside it, the same run's time of planning each push of
   the chosen sequence alone (the two-step planner in its face's frame, no search): the
   search's cost on top of the pushes it keeps.
2. **Regression** on the examples that plan without face switching: T of today's
   single-face plan (``face_switching=False``), of the default (face 0 first, the face
   search only where face 0 fails) and of the face search forced on
   (``face_switching=True``), which keeps a multi-face plan only where it is faster.
3. **Random polygons** (``--random N``, default 24): convex polygons of 3 to 7 vertices
   about 1 m across, each turned in place, or pushed to a random pose or position, some
   past a block: the plan's status, segments and verification, with a 30 s budget.
4. With ``--mujoco``: each face-switching example as ``flatpush execute --sim mujoco``
   runs it (planned with the execution margins and MuJoCo's quasi-static speed cap, run
   segment by segment under the default controller, by :func:`flatpush.execution.execute`):
   the final errors against the targets of 5% of the slider's size and 0.05 rad.

Writes ``bench/results/faces_bench.md`` (revision, machine and date in its first line) and
prints the same tables.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry.polygon import orient

import flatpush as fp
from bench.provenance import measured_by
from flatpush.planning.options import PlannerOptions
from flatpush.scenario import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "scenarios"
RESULTS = ROOT / "bench" / "results"

SWITCHING = ("box-turn-in-place", "pentagon-half-turn", "triangle-around-block", "box-into-slot")
SINGLE = ("two-blocks", "slalom", "accel-limits", "tabletop", "u-turn")


def _timed(scenario: fp.Scenario, options: PlannerOptions | None = None) -> tuple[fp.Plan, float]:
    t0 = time.perf_counter()
    plan = fp.plan(scenario, options)
    return plan, time.perf_counter() - t0


def _pushes_alone(plan: fp.Plan) -> float:
    """Wall time [s] of planning the plan's pushes again, each alone in its face's frame."""
    return sum(_timed(push.scenario, PlannerOptions(face_switching=False))[1] for push in plan.pushes)


def examples(repeats: int) -> list[str]:
    lines = [
        "## The face-switching examples",
        "",
        f"Median wall time over {repeats} plans; *pushes alone*: the same run's time of planning the chosen "
        "pushes again, each on its own (no search).",
        "",
        "| scenario | status | segments | T [s] | verified | plan wall [s] (median) | pushes alone [s] |",
        "|---|---|---|---:|---|---:|---:|",
    ]
    three: list[float] = []
    for name in SWITCHING:
        scenario = load_scenario(EXAMPLES / f"{name}.yaml")
        runs = [_timed(scenario) for _ in range(repeats)]
        plan = runs[0][0]
        wall = statistics.median(w for _, w in runs)
        alone = _pushes_alone(plan) if plan.success else math.nan
        ok = plan.verification is not None and plan.verification.ok
        kinds = ", ".join(f"{s.kind} {s.face}" if s.kind == "push" else "transit" for s in plan.all_segments)
        lines.append(f"| {name} | {plan.status} | {kinds} | {plan.T:.4f} | {ok} | {wall:.2f} | {alone:.2f} |")
        if len(plan.all_segments) == 3:
            three.append(wall)
        print(lines[-1], flush=True)
    if three:
        lines += [
            "",
            f"Median wall time of the {len(three)} three-segment plans: {statistics.median(three):.2f} s.",
        ]
    return lines


def regression() -> list[str]:
    lines = [
        "## Regression: the examples without face switching",
        "",
        "| scenario | T, face 0 only [s] | T, default [s] | T, face search forced [s] | forced search returns |",
        "|---|---:|---:|---:|---|",
    ]
    for name in SINGLE:
        scenario = load_scenario(EXAMPLES / f"{name}.yaml")
        single, _ = _timed(scenario, PlannerOptions(face_switching=False))
        default, _ = _timed(scenario)
        forced, _ = _timed(scenario, PlannerOptions(face_switching=True))
        what = forced.extent if forced.segments and len(forced.segments) > 1 else "one push"
        if forced.segments and len(forced.segments) == 1:
            what = f"one push on face {forced.segments[0].face}"
        lines.append(f"| {name} | {single.T:.4f} | {default.T:.4f} | {forced.T:.4f} | {what} |")
        print(lines[-1], flush=True)
    return lines


def _random_scenario(rng: np.random.Generator) -> fp.Scenario:
    """A convex polygon (its centroid at the origin), a start heading, and a goal: a
    heading only (turn in place), a pose, or a position, past a block half the time."""
    n = int(rng.integers(3, 8))
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, n))
    radii = rng.uniform(0.3, 0.6, n)
    points = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    hull = shapely.MultiPoint(points).convex_hull
    vertices = np.asarray(orient(hull, 1.0).exterior.coords)[:-1]  # counter-clockwise
    vertices = np.round(vertices - np.asarray(hull.centroid.coords)[0], 6)
    kind = int(rng.integers(0, 3))
    start = {"x": 0.0, "y": 0.0, "heading": float(rng.uniform(-np.pi, np.pi))}
    goal: dict[str, float] = {"heading": float(rng.uniform(-np.pi, np.pi))}
    obstacles: list[list[list[float]]] = []
    if kind > 0:
        x, y = float(rng.uniform(-3.0, 3.0)), float(rng.uniform(1.0, 4.0))
        goal = {"x": x, "y": y, **({"heading": goal["heading"]} if kind == 1 else {})}
        if rng.uniform() < 0.5:
            mx, my = 0.5 * x, 0.5 * y
            obstacles = [
                [[mx - 0.4, my - 0.2], [mx + 0.4, my - 0.2], [mx + 0.4, my + 0.2], [mx - 0.4, my + 0.2]]
            ]
    return parse_scenario(
        {
            "slider": {"polygon": vertices.tolist()},
            "pusher": {"radius": 0.1, "max_speed": 1.0, "max_turn_rate": 3.0},
            "start": start,
            "goal": goal,
            "obstacles": obstacles,
        }
    )


def random_polygon_scenarios(count: int, seed: int = 0) -> list[fp.Scenario]:
    """The first ``count`` random polygon scenarios of ``seed``, as :func:`random_polygons` draws them."""
    rng = np.random.default_rng(seed)
    return [_random_scenario(rng) for _ in range(count)]


def random_polygons(count: int, seed: int = 0) -> list[str]:
    lines = [
        f"## {count} random polygons (seed {seed})",
        "",
        "| # | vertices | goal | status | segments | T [s] | verified | wall [s] |",
        "|---:|---:|---|---|---|---:|---|---:|",
    ]
    ok = 0
    for i, scenario in enumerate(random_polygon_scenarios(count, seed)):
        goal = (
            "heading"
            if scenario.goal.x == scenario.start.x
            else ("pose" if scenario.goal.heading is not None else "position")
        )
        goal += ", past a block" if scenario.obstacles else ""
        plan, wall = _timed(scenario, PlannerOptions(time_limit=30.0))
        verified = plan.verification is not None and plan.verification.ok
        ok += plan.success and verified
        lines.append(
            f"| {i} | {len(scenario.slider.shape.vertices)} | {goal} | {plan.status} | {plan.extent if plan.success else ''} | "
            f"{plan.T:.3f} | {verified} | {wall:.1f} |"
        )
        print(lines[-1], flush=True)
    lines += ["", f"Planned and verified: {ok} of {count}."]
    return lines


def mujoco() -> list[str]:
    from flatpush.execution import execute, judge
    from flatpush.execution.mujoco_sim import MujocoSimulator
    from flatpush.execution.setup import plan_for_execution, quasi_static_speed, quasi_static_time_scale

    lines = [
        "## MuJoCo, closed loop (default controller, segment by segment)",
        "",
        "| scenario | plan | T [s] | run [s] | position error [m] | / size | heading error [rad] | "
        "obstacle contacts | within 5% and 0.05 rad |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for name in SWITCHING:
        scenario = load_scenario(EXAMPLES / f"{name}.yaml")
        cap = quasi_static_speed(min(scenario.slider.width, scenario.slider.length))
        plan = plan_for_execution(scenario, max_speed=cap)
        if not plan.success:
            lines.append(f"| {name} | {plan.status} | | | | | | | no |")
            continue
        sim = MujocoSimulator(plan.scenario)
        run = execute(plan, simulator=sim, time_scale=quasi_static_time_scale(plan))
        verdict = judge(run, scenario.goal, scenario.slider.width, scenario.slider.length)
        pos, head, duration = verdict.position_error, verdict.heading_error or 0.0, run.metrics.duration
        size = scenario.slider.shape.size
        ok = pos <= 0.05 * size and head <= 0.05
        lines.append(
            f"| {name} | {plan.extent} | {plan.T:.2f} | {duration:.2f} | {pos:.4f} | {pos / size:.2%} | {head:.4f} | "
            f"{sim.obstacle_contacts()} | {'yes' if ok else 'no'} |"
        )
        print(lines[-1], flush=True)
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="plans per example for the median (default 5)")
    parser.add_argument("--random", type=int, default=24, help="random polygon scenarios (default 24)")
    parser.add_argument("--mujoco", action="store_true", help="also run the examples closed loop in MuJoCo")
    args = parser.parse_args()
    command = "python -m bench.faces_bench" + (f" --repeats {args.repeats}" if args.repeats != 5 else "")
    command += f" --random {args.random}" if args.random != 24 else ""
    command += " --mujoco" if args.mujoco else ""
    lines = ["# Face switching", "", measured_by(command), ""]
    lines += [*examples(args.repeats), "", *regression()]
    if args.random:
        lines += ["", *random_polygons(args.random)]
    if args.mujoco:
        lines += ["", *mujoco()]
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "faces_bench.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {RESULTS / 'faces_bench.md'}")


if __name__ == "__main__":
    main()
