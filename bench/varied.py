"""flatpush against the direct transcription on the sweep's varied scenarios, in one run.

The nine scenarios of :mod:`bench.compare` have free headings and loose limits. The
scenarios of :func:`bench.sweep.varied_scenario` fix start and goal headings on about 60%
each, bound turn rates down to 1 rad/s and accelerations on about a third, and draw sliders
of aspect ratio up to 5. Each seed is planned by the default pipeline and by the direct
transcription (:mod:`bench.peers.direct`, from the planner's own candidate routes), one after
the other in the same process, and both are checked apart from the planner
(:func:`bench.peers.check.check_plan`, :func:`bench.peers.direct.check_direct`).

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
from flatpush.planning.planner import plan

RESULTS = Path(__file__).resolve().parent / "results"


def compare_seed(seed: int) -> dict[str, Any]:
    """Plan seed ``seed`` by flatpush and by the direct transcription; one row of the table."""
    scenario, data = varied_scenario(seed)
    t0 = time.perf_counter()
    ours = plan(scenario)
    wall = time.perf_counter() - t0
    checked = bool(ours.success and check_plan(ours).ok)
    direct = solve_direct(scenario)
    return {
        "seed": seed,
        "headings": "".join("s" * ("heading" in data["start"]) + "g" * ("heading" in data["goal"])),
        "accel": "max_accel" in data["pusher"],
        "max_turn_rate": data["pusher"]["max_turn_rate"],
        "status": ours.status,
        "checked": checked,
        "T": float(ours.T),
        "wall": wall,
        "method": ours.stats.get("method", ""),
        "direct_ok": bool(direct.success),
        "T_direct": float(direct.T),
        "wall_direct": float(direct.wall_time),
    }


def _summary(rows: list[dict[str, Any]]) -> list[str]:
    both = [r for r in rows if r["checked"] and r["direct_ok"]]
    ratio = np.array([r["T"] / r["T_direct"] for r in both])
    speed = np.array([r["wall_direct"] / r["wall"] for r in both])
    lines = [
        f"flatpush planned and passed the check on {sum(r['checked'] for r in rows)}/{len(rows)}, "
        f"the direct transcription on {sum(r['direct_ok'] for r in rows)}/{len(rows)}; "
        f"both on {len(both)}.",
    ]
    if both:
        lines += [
            "",
            "Over the seeds both planned: T / direct's T has median "
            f"{np.median(ratio):.4f} and max {ratio.max():.4f}; it is <= 1.01 on "
            f"{int(np.sum(ratio <= 1.01))} and <= 1.03 on {int(np.sum(ratio <= 1.03))}. "
            f"Direct's wall time / flatpush's has median {np.median(speed):.2f} and min "
            f"{speed.min():.2f}; flatpush is faster on {int(np.sum(speed > 1))}.",
        ]
    return lines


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
        print(
            f"{seed:4d} {row['status']:10s} T {row['T']:.5g} ({row['wall']:.2f} s)  direct "
            f"T {row['T_direct']:.5g} ({row['wall_direct']:.2f} s)  ratio {row['T'] / row['T_direct']:.4f}",
            flush=True,
        )
    lines = [
        measured_by(f"python -m bench.varied --seeds {args.seeds} --first {args.first}"),
        "",
        *_summary(rows),
        "",
        "Headings: s = start heading fixed, g = goal heading fixed. Wall times in seconds.",
        "",
        "| seed | headings | accel | max turn rate [rad/s] | flatpush | T [s] | wall | direct | "
        "T direct [s] | wall direct | T ratio |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['seed']} | {r['headings'] or '-'} | {'yes' if r['accel'] else 'no'} | "
            f"{r['max_turn_rate']:.2f} | {r['status'] if not r['status'] == 'success' or r['checked'] else 'check failed'} | "
            f"{r['T']:.5g} | {r['wall']:.2f} | {'yes' if r['direct_ok'] else 'no'} | "
            f"{r['T_direct']:.5g} | {r['wall_direct']:.2f} | {r['T'] / r['T_direct']:.4f} |"
        )
    args.output.mkdir(parents=True, exist_ok=True)
    (args.output / "varied.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (args.output / "varied.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
