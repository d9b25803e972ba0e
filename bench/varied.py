"""flatpush against the direct transcription on the sweep's varied scenarios, in one run.

The nine scenarios of :mod:`bench.compare` have free headings and loose limits. The
scenarios of :func:`bench.sweep.varied_scenario` fix start and goal headings on about 60%
each, bound turn rates down to 1 rad/s and accelerations on about a third. Each seed is
planned by the default pipeline, by the pipeline with the joint stage over several classes
and on finer timing nodes (:data:`THOROUGH`), and by the direct transcription
(:mod:`bench.peers.direct`, from the planner's own candidate routes), one after the other
in the same process; flatpush's plans are checked apart from the planner
(:func:`bench.peers.check.check_plan`), the transcription's by its dense check.

Writes ``bench/results/varied.md`` (summary and one row per seed) and ``varied.json``.

Run: ``.venv/bin/python -m bench.varied [--seeds 100] [--first 0]``
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.peers.check import check_plan
from bench.peers.direct import solve_direct
from bench.provenance import measured_by
from bench.sweep import varied_scenario
from flatpush.planning.options import PlannerOptions
from flatpush.planning.planner import plan
from flatpush.scenario import Scenario

RESULTS = Path(__file__).resolve().parent / "results"

#: The settings compared with the default, by name.
SETTINGS = {
    "default": PlannerOptions(),
    "thorough": PlannerOptions(joint_classes=3, joint_nodes_per_cell=2, joint_levels=3),
}
THOROUGH = SETTINGS["thorough"]


def _planned(scenario: Scenario, options: PlannerOptions) -> dict[str, Any]:
    t0 = time.perf_counter()
    result = plan(scenario, options)
    wall = time.perf_counter() - t0
    checked = bool(result.success and check_plan(result).ok)
    return {"status": result.status, "checked": checked, "T": float(result.T), "wall": wall}


def compare_seed(seed: int) -> dict[str, Any]:
    """Plan seed ``seed`` by every setting and by the direct transcription."""
    scenario, data = varied_scenario(seed)
    row: dict[str, Any] = {
        "seed": seed,
        "headings": "s" * ("heading" in data["start"]) + "g" * ("heading" in data["goal"]),
        "accel": "max_accel" in data["pusher"],
        "max_turn_rate": data["pusher"]["max_turn_rate"],
    }
    for name, options in SETTINGS.items():
        row[name] = _planned(scenario, options)
    direct = solve_direct(scenario)
    row["direct"] = {"ok": bool(direct.success), "T": float(direct.T), "wall": float(direct.wall_time)}
    return row


def _summary(rows: list[dict[str, Any]], name: str) -> str:
    both = [r for r in rows if r[name]["checked"] and r["direct"]["ok"]]
    ratio = np.array([r[name]["T"] / r["direct"]["T"] for r in both])
    speed = np.array([r["direct"]["wall"] / r[name]["wall"] for r in both])
    walls = np.array([r[name]["wall"] for r in rows])
    text = (
        f"**{name}**: planned and passed the check on {sum(r[name]['checked'] for r in rows)}/{len(rows)}; "
        f"wall time median {np.median(walls):.2f} s, max {walls.max():.2f} s."
    )
    if both:
        text += (
            f" Over the {len(both)} seeds that both planned, T / direct's T has median {np.median(ratio):.4f} "
            f"and max {ratio.max():.4f}; it is <= 1.01 on {int(np.sum(ratio <= 1.01))} and <= 1.03 on "
            f"{int(np.sum(ratio <= 1.03))}. Direct's wall time / flatpush's has median "
            f"{np.median(speed):.2f} and min {speed.min():.2f}; flatpush is faster on {int(np.sum(speed > 1))}."
        )
    return text


def _cell(entry: dict[str, Any], direct: dict[str, Any]) -> str:
    if not entry["checked"]:
        return (
            f"{entry['status'] if entry['status'] != 'success' else 'check failed'} | | {entry['wall']:.2f}"
        )
    return f"{entry['T']:.5g} | {entry['T'] / direct['T']:.4f} | {entry['wall']:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100, help="number of scenarios")
    parser.add_argument("--first", type=int, default=0, help="first seed")
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args()
    rows = []
    for seed in range(args.first, args.first + args.seeds):
        row = compare_seed(seed)
        rows.append(row)
        d = row["direct"]
        parts = [f"{n} T {row[n]['T']:.5g} ({row[n]['wall']:.2f} s)" for n in SETTINGS]
        print(f"{seed:4d} " + "  ".join(parts) + f"  direct T {d['T']:.5g} ({d['wall']:.2f} s)", flush=True)
    thorough = ", ".join(
        f"{k}={getattr(THOROUGH, k)}" for k in ("joint_classes", "joint_nodes_per_cell", "joint_levels")
    )
    lines = [
        measured_by(f"python -m bench.varied --seeds {args.seeds} --first {args.first}"),
        "",
        f"Settings: **default** is `PlannerOptions()`; **thorough** is `PlannerOptions({thorough})`. "
        f"The direct transcription planned {sum(r['direct']['ok'] for r in rows)}/{len(rows)}.",
        "",
        *(f"- {_summary(rows, name)}" for name in SETTINGS),
        "",
        "Headings: s = start heading given, g = goal heading given. Ratios are T / direct's T; "
        "wall times in seconds.",
        "",
        "| seed | headings | accel | max turn rate [rad/s] | default T [s] | ratio | wall | "
        "thorough T [s] | ratio | wall | direct T [s] | wall |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        d = r["direct"]
        direct = f"{d['T']:.5g} | {d['wall']:.2f}" if d["ok"] else f"failed | {d['wall']:.2f}"
        lines.append(
            f"| {r['seed']} | {r['headings'] or '-'} | {'yes' if r['accel'] else 'no'} | "
            f"{r['max_turn_rate']:.2f} | {_cell(r['default'], d)} | {_cell(r['thorough'], d)} | {direct} |"
        )
    args.output.mkdir(parents=True, exist_ok=True)
    (args.output / "varied.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (args.output / "varied.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
