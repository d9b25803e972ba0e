"""How far the joint refinement gets on ever finer splines with a larger time budget.

For each scenario: the direct transcription (``bench/peers/direct.py``, the peer of
``bench/compare.py``) and ``plan(scenario, PlannerOptions(refine_levels=L,
refine_time_limit=B), refine=True)``, one run each in the same process. Every plan is
checked by the peers' independent dense check. The table gives, per refinement level tried,
the spline's control points, IPOPT's status, the re-timed T and whether it was verified,
and T / direct for the plan that was kept.

Writes ``bench/results/refine_levels.md`` and prints it.

Run: ``.venv/bin/python -m bench.refine_levels [--levels 2] [--budget SECONDS] [names ...]``
(names from ``bench/compare.py``'s scenarios; the examples by default).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from bench.compare import RESULTS, scenarios
from bench.peers.check import check_plan
from bench.peers.direct import solve_direct
from bench.provenance import measured_by
from bench.refine_stats import attempt_label, refine_attempts
from flatpush.planning.planner import PlannerOptions, plan

ROOT = Path(__file__).resolve().parent.parent

EXAMPLES = ("default", "two-blocks", "slalom", "accel-limits")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", default=list(EXAMPLES), help="scenarios (default: the examples)")
    parser.add_argument("--levels", type=int, default=2, help="finer-spline levels after step 1's spline")
    parser.add_argument("--budget", type=float, default=None, help="refinement time budget [s] (none)")
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args()
    known = dict(scenarios())
    unknown = [n for n in args.names if n not in known]
    if unknown:
        parser.error(f"unknown scenario(s) {', '.join(unknown)}; expected some of {', '.join(known)}")
    opts = PlannerOptions(refine_levels=args.levels, refine_time_limit=args.budget)
    lines = [
        measured_by(
            f"python -m bench.refine_levels --levels {args.levels}"
            + ("" if args.budget is None else f" --budget {args.budget:g}")
        )
        + " One run each.",
        "",
        "| scenario | direct T [s] | level | control points | IPOPT status | T refined [s] | verified | "
        "wall [s] | kept T [s] | kept T / direct | dense check |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in args.names:
        sc = known[name]
        direct = solve_direct(sc)
        t0 = time.perf_counter()
        p = plan(sc, opts, refine=True)
        wall = time.perf_counter() - t0
        checked = bool(p.success and check_plan(p).ok)
        d_T = direct.T if direct.success else float("nan")
        kept = [
            name,
            f"{d_T:.5f}",
            f"{wall:.1f}",
            f"{p.T:.5f}",
            f"{p.T / d_T:.4f}",
            "yes" if checked else "no",
        ]
        rows = []
        for i, a in enumerate(refine_attempts(p)):
            head = kept if i == 0 else [""] * len(kept)  # the plan's columns on its first row
            verified = "yes" if a.get("verified") else "no"
            cells = [*head[:2], attempt_label(a), str(a["n_control"]), a["status"]]
            cells += [f"{a.get('T_refined', float('nan')):.5f}", verified, *head[2:]]
            rows.append("| " + " | ".join(cells) + " |")
        print("\n".join(rows) if rows else f"{name}: no refinement", flush=True)
        lines += rows
    text = "\n".join(lines)
    args.output.mkdir(parents=True, exist_ok=True)
    (args.output / "refine_levels.md").write_text(text + "\n")
    print()
    print(text)


if __name__ == "__main__":
    main()
