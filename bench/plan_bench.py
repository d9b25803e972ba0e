"""How fast flatpush plans, side by side with the direct transcription, in one run.

Run from the repository's root: ``.venv/bin/python -m bench.plan_bench [--repeats N] [--quick]``.

Sections, each measured in this one run on this machine (named in the output):

1. **Whole plan** (API, no drawing): the median over repeats of each stage's wall time and
   of the whole plan, on the example scenarios, random fields of 2 to 32 obstacles and a
   field of 300 small obstacles (:func:`flatpush.scenario.fields.clutter_field`), with
   the direct transcription (``bench/peers/direct.py``) on the same scenarios: the wall
   ratio and the T ratio flatpush / direct.
2. **Cold against warm**: the first plan in a fresh process (imports excluded) and the
   next one.
3. **Replanning**: :func:`flatpush.replan` from starts moved by up to 5% of the path
   length, against a cold plan from the same start.
4. **Command line**: ``import flatpush``, ``flatpush plan`` end to end (with and without
   ``--no-plots``), and the drawing of the two PNG plots.

Writes ``bench/results/plan_bench.md`` (revision, machine and date in its first line) and
prints the same tables.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import flatpush as fp
from bench.peers.direct import solve_direct
from bench.provenance import machine, measured_by, revision
from flatpush.planning.replan import moved_start
from flatpush.scenario import Pose, Scenario, default_scenario, load_scenario
from flatpush.scenario.fields import clutter_field, random_field

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples" / "scenarios"
RESULTS = ROOT / "bench" / "results"
PYTHON = sys.executable


def scenarios(quick: bool = False) -> list[tuple[str, Callable[[], Scenario]]]:
    """The benchmark's scenarios by name: compare.py's nine and the clutter field."""
    out: list[tuple[str, Callable[[], Scenario]]] = [("default", default_scenario)]
    for name in ("two-blocks",) if quick else ("two-blocks", "slalom", "accel-limits"):
        out.append((name, lambda name=name: load_scenario(EXAMPLES / f"{name}.yaml")))  # type: ignore[misc]
    for n in (2, 8) if quick else (2, 4, 8, 16, 32):
        out.append((f"random-{n}", lambda n=n: random_field(n, seed=n)))  # type: ignore[misc]
    out.append(("clutter-300", lambda: clutter_field(300, seed=0)))
    return out


@dataclass
class Row:
    name: str
    status: str
    T: float
    wall: float
    stages: dict[str, float]
    direct_ok: bool = False
    direct_T: float = float("nan")
    direct_wall: float = float("nan")


STAGES = (
    ("routes", "wall_time_routes"),
    ("step 1", "wall_time_geometric"),
    ("step 2", "wall_time_timing"),
    ("verify", "wall_time_verification"),
)


def whole_plans(names: list[tuple[str, Callable[[], Scenario]]], repeats: int, direct: bool) -> list[Row]:
    rows = []
    for name, make in names:
        scenario = make()
        walls, stages, plan = [], [], None
        for _ in range(repeats):
            t0 = time.perf_counter()
            plan = fp.plan(scenario)
            walls.append(time.perf_counter() - t0)
            s = plan.stats
            stage = {label: float(s.get(key, 0.0)) for label, key in STAGES}
            stage["joint"] = float(s.get("joint", {}).get("wall_time", 0.0))
            stages.append(stage)
        assert plan is not None
        row = Row(
            name,
            plan.status,
            plan.T,
            statistics.median(walls),
            {k: statistics.median(st[k] for st in stages) for k in stages[0]},
        )
        if direct and not name.startswith("clutter"):
            dwalls = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                result = solve_direct(scenario)
                dwalls.append(time.perf_counter() - t0)
            row.direct_ok, row.direct_T, row.direct_wall = result.success, result.T, statistics.median(dwalls)
        print(
            f"{name:14s} {row.status:10s} T {row.T:9.5f} wall {row.wall:7.3f} s"
            + (f"  direct T {row.direct_T:9.5f} wall {row.direct_wall:7.3f} s" if direct else ""),
            flush=True,
        )
        rows.append(row)
    return rows


_COLD = """
import sys, time, json
import flatpush as fp
from flatpush.planning import planner, joint, path, timing, verify, routes  # imports excluded
import flatpush.planning.joint.stage, flatpush.planning.path.shortest, flatpush.planning.timing.optimal, flatpush.planning.verify.checks, flatpush.planning.routes.visibility
from bench.plan_bench import scenarios
make = dict(scenarios())[sys.argv[1]]
scenario = make()
t0 = time.perf_counter(); fp.plan(scenario); t1 = time.perf_counter(); fp.plan(scenario); t2 = time.perf_counter()
print(json.dumps({"cold": t1 - t0, "warm": t2 - t1}))
"""


def cold_and_warm(names: list[str]) -> dict[str, dict[str, float]]:
    out = {}
    for name in names:
        proc = subprocess.run(
            [PYTHON, "-c", _COLD, name], cwd=ROOT, capture_output=True, text=True, check=True
        )
        out[name] = json.loads(proc.stdout.strip().splitlines()[-1])
        print(f"{name:14s} cold {out[name]['cold']:.3f} s, warm {out[name]['warm']:.3f} s", flush=True)
    return out


def replans(count: int, seed: int = 0) -> dict[str, float]:
    """Replans of the default scenario from starts moved by up to 5% of its path length."""
    scenario = default_scenario()
    first = fp.plan(scenario)
    rng = np.random.default_rng(seed)
    walls, ratios, warm = [], [], 0
    for _ in range(count):
        angle, dist = rng.uniform(0.0, 2.0 * np.pi), rng.uniform(0.0, 0.05) * first.path_length
        start = (scenario.start.x + dist * np.cos(angle), scenario.start.y + dist * np.sin(angle))
        t0 = time.perf_counter()
        again = fp.replan(first, start)
        walls.append(time.perf_counter() - t0)
        warm += again.stats.get("replan", {}).get("mode") == "warm"
        cold = fp.plan(moved_start(scenario, Pose(*start)))
        ratios.append(again.T / cold.T)
    out = {
        "count": count,
        "warm": warm,
        "median": statistics.median(walls),
        "max": max(walls),
        "T_ratio_median": statistics.median(ratios),
        "T_ratio_max": max(ratios),
    }
    print(f"replans: {out}", flush=True)
    return out


def _timed_run(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(args, cwd=ROOT, capture_output=True, check=True)
    return time.perf_counter() - t0


_DRAW = """
import time, flatpush as fp
from flatpush.scenario import load_scenario
scenario = load_scenario("examples/scenarios/two-blocks.yaml")
plan = fp.plan(scenario)
t0 = time.perf_counter()
from flatpush.io import write_plan_outputs
import tempfile
with tempfile.TemporaryDirectory() as out:
    write_plan_outputs(plan, out)
print(time.perf_counter() - t0, plan.stats["wall_time_total"])
"""


def command_line(repeats: int) -> dict[str, float]:
    exe = str(Path(PYTHON).parent / "flatpush")
    scenario = str(EXAMPLES / "two-blocks.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        imports = [_timed_run([PYTHON, "-c", "import flatpush"]) for _ in range(repeats)]
        bare = [_timed_run([PYTHON, "-c", "pass"]) for _ in range(repeats)]
        full = [_timed_run([exe, "plan", scenario, "-o", f"{tmp}/a"]) for _ in range(repeats)]
        quiet = [_timed_run([exe, "plan", scenario, "-o", f"{tmp}/b", "--no-plots"]) for _ in range(repeats)]
    draws, plans = [], []
    for _ in range(repeats):
        proc = subprocess.run([PYTHON, "-c", _DRAW], cwd=ROOT, capture_output=True, text=True, check=True)
        draw, plan_time = map(float, proc.stdout.split())
        draws.append(draw)
        plans.append(plan_time)
    out = {
        "import flatpush (less a bare interpreter)": statistics.median(imports) - statistics.median(bare),
        "flatpush plan two-blocks": statistics.median(full),
        "flatpush plan two-blocks --no-plots": statistics.median(quiet),
        "its plan alone": statistics.median(plans),
        "drawing both PNGs (matplotlib's import included)": statistics.median(draws),
    }
    for key, value in out.items():
        print(f"{key}: {value:.3f} s", flush=True)
    return out


def _report(
    rows: list[Row],
    cold: dict[str, dict[str, float]],
    replan: dict[str, float],
    cli: dict[str, float],
    repeats: int,
) -> str:
    lines = [
        f"{measured_by(f'python -m bench.plan_bench --repeats {repeats}')} Wall times are medians over the repeats, "
        "flatpush and the direct transcription measured one after the other in the same run.",
        "",
        "### Whole plan (API, no drawing)",
        "",
        "| scenario | status | T [s] | whole plan [s] | routes | step 1 | step 2 | verify | joint | "
        "direct T [s] | direct wall [s] | wall ratio direct / flatpush | T flatpush / direct |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        has_direct = np.isfinite(r.direct_wall)
        ratio = f"{r.direct_wall / r.wall:.2f}" if has_direct else "-"
        t_ratio = f"{r.T / r.direct_T:.5f}" if has_direct and r.direct_ok else "-"
        direct = f"{r.direct_T:.5f} | {r.direct_wall:.3f}" if has_direct else "- | -"
        st = r.stages
        lines.append(
            f"| {r.name} | {r.status} | {r.T:.5f} | {r.wall:.3f} | {st['routes']:.3f} | {st['step 1']:.3f} | "
            f"{st['step 2']:.3f} | {st['verify']:.3f} | {st['joint']:.3f} | {direct} | {ratio} | {t_ratio} |"
        )
    lines += [
        "",
        "The stages are the last repeat's (step 2 and the verification of the two-step plan; the joint "
        "stage times and verifies each of its paths itself).",
        "",
        "### Cold against warm (imports excluded)",
        "",
        "| scenario | first plan in a fresh process [s] | next plan [s] | cold / warm |",
        "|---|---|---|---|",
    ]
    for name, c in cold.items():
        lines.append(f"| {name} | {c['cold']:.3f} | {c['warm']:.3f} | {c['cold'] / c['warm']:.2f} |")
    lines += [
        "",
        "### Replanning (default scenario, start moved by up to 5% of the path length)",
        "",
        f"{replan['warm']:.0f} of {replan['count']:.0f} replans warm-started; wall time median "
        f"{replan['median']:.3f} s, max {replan['max']:.3f} s; T replan / T cold plan from the same start: "
        f"median {replan['T_ratio_median']:.5f}, max {replan['T_ratio_max']:.5f}.",
        "",
        "### Command line",
        "",
        "| measured | [s] |",
        "|---|---|",
    ]
    lines += [f"| {key} | {value:.3f} |" for key, value in cli.items()]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="fewer scenarios, no direct transcription")
    parser.add_argument("--replans", type=int, default=20)
    args = parser.parse_args()
    print(f"machine: {machine()}, revision {revision()}", flush=True)
    names = scenarios(args.quick)
    rows = whole_plans(names, args.repeats, direct=not args.quick)
    cold = cold_and_warm([n for n, _ in names if n in ("default", "two-blocks", "random-32")])
    replan = replans(5 if args.quick else args.replans)
    cli = command_line(args.repeats)
    report = _report(rows, cold, replan, cli, args.repeats)
    if not args.quick:
        RESULTS.mkdir(exist_ok=True)
        (RESULTS / "plan_bench.md").write_text(report, encoding="utf-8")
    print(report)


if __name__ == "__main__":
    main()
