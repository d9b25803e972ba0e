"""Solve times of the receding-horizon controller, against the hybrid controller's command time.

For each example scenario that plans (the built-in default too), the plan made for
execution (the default margins) is executed in the quasi-static model at 50 Hz under input
noise sigma 0.05, for a few seeds, by ``mpc`` (one QP per control period; its solve time
is the linearisation, the QP's set-up and DAQP's solve) and by ``hybrid`` (TV-LQR and the
path follower; the time of each command, its design before the run excluded). Both run in
the same process, one after the other, so that the machine's load is shared alike. Run it
alone on the machine:

    .venv/bin/python -m bench.mpc_bench [--seeds 3]

Writes ``bench/results/mpc_bench.md``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bench.provenance import measured_by
from flatpush.execution import Controller, HybridController, Measurement, MPCController, Reference, execute
from flatpush.execution.setup import execution_scenario
from flatpush.planning import default_scenario, load_scenario, plan

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
SCENARIOS = ("default", "two-blocks", "slalom", "accel-limits", "u-turn", "tabletop")
SIGMA = 0.05
RATE = 50.0


class _Timed(HybridController):
    """The hybrid controller with the wall time of every command recorded."""

    def start(self, reference: Reference, dt: float) -> None:
        super().start(reference, dt)
        self.command_times: list[float] = []

    def command(self, measurement: Measurement) -> NDArray[np.float64]:
        t0 = time.perf_counter()
        out = super().command(measurement)
        self.command_times.append(time.perf_counter() - t0)
        return out


def _times(ctrl: Controller) -> list[float]:
    return list(ctrl.solve_times) if isinstance(ctrl, MPCController) else list(ctrl.command_times)  # type: ignore[attr-defined]


def run(n_seeds: int) -> list[dict[str, Any]]:
    rows = []
    for name in SCENARIOS:
        base = (
            default_scenario()
            if name == "default"
            else load_scenario(ROOT / "examples" / "scenarios" / f"{name}.yaml")
        )
        ref = Reference.from_plan(plan(execution_scenario(base)).raise_if_failed())
        # the noise is scaled to the pusher: 0.05 m/s is a quarter of the tabletop's speed
        sigma = min(SIGMA, 0.05 * base.pusher.limits.max_speed)
        for label, make in (("mpc", MPCController), ("hybrid", _Timed)):
            times: list[float] = []
            for seed in range(n_seeds):
                ctrl = make()
                execute(ref, ctrl, rate=RATE, input_noise=sigma, seed=seed)
                times += _times(ctrl)
            t = np.asarray(times)
            rows.append(
                {
                    "scenario": name,
                    "controller": label,
                    "solves": int(t.size),
                    "median": float(np.median(t)),
                    "p95": float(np.percentile(t, 95)),
                    "max": float(np.max(t)),
                    "horizon": MPCController().settings.steps,
                }
            )
            print(
                f"{name:13s} {label:7s} {t.size:6d} commands: median {1e3 * np.median(t):.2f} ms, "
                f"p95 {1e3 * np.percentile(t, 95):.2f} ms, max {1e3 * np.max(t):.1f} ms",
                flush=True,
            )
    return rows


def report(rows: list[dict[str, Any]], n_seeds: int, load: float) -> str:
    mpc = [r for r in rows if r["controller"] == "mpc"]
    out = [
        "# Receding-horizon controller: solve times",
        "",
        measured_by(f"python -m bench.mpc_bench --seeds {n_seeds}"),
        "",
        f"Quasi-static model, {RATE:.0f} Hz, input noise sigma {SIGMA} (5 % of the speed limit where that is "
        f"less), {n_seeds} seeds per scenario, the plans made for execution (default margins). mpc: one QP "
        f"per control period over {mpc[0]['horizon']} steps, its linearisation and set-up included; hybrid: "
        "the time of each command of the hybrid controller (TV-LQR and the path follower), its design "
        f"before the run excluded. Load average at the start: {load:.2f}.",
        "",
        "| scenario | controller | commands | median [ms] | 95th percentile [ms] | max [ms] |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['scenario']} | {r['controller']} | {r['solves']} | {1e3 * r['median']:.2f} | "
            f"{1e3 * r['p95']:.2f} | {1e3 * r['max']:.1f} |"
        )
    worst = max(r["p95"] for r in mpc)
    out += [
        "",
        f"Largest 95th percentile of the mpc solve time over the scenarios: {1e3 * worst:.2f} ms, "
        f"a budget of {1e3 / RATE:.0f} ms per control period at {RATE:.0f} Hz.",
        "",
    ]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    load = os.getloadavg()[0]
    rows = run(args.seeds)
    text = report(rows, args.seeds, load)
    print(text)
    args.output.mkdir(parents=True, exist_ok=True)
    (args.output / "mpc_bench.md").write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
