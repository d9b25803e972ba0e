"""Wall time of each planner step on the example scenarios and on random obstacle fields.

Run: ``.venv/bin/python bench/plan_bench.py [--repeats N]``. Prints, per scenario, the median
over repeats of the wall time of routes, step 1, step 2, verification and the whole plan
(no plotting), with T, the path length and IPOPT's iterations. The targets of the planner
issue: a whole plan under 1 s median on each example scenario, and under 10 s among 32
obstacles, on the 2-core machine this runs on (name it when reporting figures).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path

from flatpush.planning.fields import random_field
from flatpush.planning.planner import plan
from flatpush.planning.scenario import Scenario, default_scenario, load_scenario

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenarios"


def scenarios() -> list[tuple[str, Scenario]]:
    """The feasible example scenarios, the default, and random fields of 8, 16, 32 obstacles."""
    out = [("default", default_scenario())]
    for name in ("two-blocks", "slalom", "accel-limits"):
        out.append((name, load_scenario(EXAMPLES / f"{name}.yaml")))
    for n in (8, 16, 32):
        out.append((f"random-{n}", random_field(n, seed=n)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(
        f"machine: {platform.machine()}, {platform.processor() or 'cpu'}, python {platform.python_version()}"
    )
    head = f"{'scenario':<14}{'status':<10}{'routes':>8}{'step1':>8}{'step2':>8}{'verify':>8}{'total':>8}{'T [s]':>9}{'L [m]':>9}{'iters':>7}"
    print(head)
    for name, sc in scenarios():
        rows = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            p = plan(sc)
            total = time.perf_counter() - t0
            s = p.stats
            rows.append(
                (
                    s.get("wall_time_routes", 0.0),
                    s.get("wall_time_geometric", 0.0),
                    s.get("wall_time_timing", 0.0),
                    s.get("wall_time_verification", 0.0),
                    total,
                )
            )
        med = [statistics.median(col) for col in zip(*rows, strict=True)]
        iters = p.geometric.iterations if p.geometric is not None else 0
        print(
            f"{name:<14}{p.status[:9]:<10}"
            + "".join(f"{v:8.3f}" for v in med)
            + f"{p.T:9.4f}{p.path_length:9.3f}{iters:7d}"
        )


if __name__ == "__main__":
    main()
