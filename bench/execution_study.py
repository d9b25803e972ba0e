"""Open loop against feedback on every example scenario, under input noise and model mismatch.

For each scenario (``examples/scenarios/{two-blocks,slalom,accel-limits}.yaml`` and
:func:`flatpush.planning.default_scenario`) and each case below, every controller executes
the plan in the quasi-static model (:class:`flatpush.execution.ModelSimulator`) at 50 Hz,
with Gaussian noise of sigma 0.05 on ``(v_p, omega_p)`` per control period (the paper's
Example 1), for 20 seeds; the same seed gives every controller the same noise. Cases:

``noise``
    The plan and the simulated slider share the scenario's beta.
``beta2``
    The plan is made with beta_1 (uniform pressure, least work); the simulated slider has
    beta_2 (limit surface, uniform pressure): 6-8 % smaller.
``rim``
    Plan with beta_1; the slider rests on a concave base, pressure ``1 + 3 |q|^2 / R^2``
    (``R`` half the diagonal), beta from :func:`flatpush.pressure.beta_from_pressure`: +10-12 %.
``feet``
    Plan with beta_1; the slider stands on four feet near its corners (Gaussian pressure
    bumps at 0.38 a, 0.38 b): +30-32 %.

Each controller runs the plan as planned (time scale 1) and 20 % slower (time scale 0.8,
the same path with every input scaled by 0.8: a margin for feedback on a time-optimal plan).

Run from the repository root::

    MPLBACKEND=Agg .venv/bin/python -m bench.execution_study [--seeds 20] [--jobs 2]

It prints the tables and writes ``bench/results/execution_study.md``,
``bench/results/execution_study.png`` and the raw numbers ``bench/results/execution_study.json``.
"""

from __future__ import annotations

import argparse
import copy
import json
import multiprocessing as mp
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.provenance import measured_by
from flatpush.execution import Reference, execute, make_controller
from flatpush.model import SliderPusher
from flatpush.planning import default_scenario, load_scenario, parse_scenario, plan
from flatpush.planning.scenario import Scenario
from flatpush.pressure import beta_from_pressure

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
SCENARIOS = ("two-blocks", "slalom", "accel-limits", "default")
CASES = ("noise", "beta2", "rim", "feet")
CONTROLLERS = ("open_loop", "tvlqr", "flatness", "hybrid")
TIME_SCALES = (1.0, 0.8)
METRICS = ("final_position_error", "final_heading_error", "max_deviation")
SIGMA = 0.05
RATE = 50.0
FAIL_DISTANCE = 0.1  # a run "fails" when it ends this far [m] from the goal

_REFERENCES: dict[tuple[str, str], tuple[Reference, SliderPusher]] = {}


def _scenario(name: str) -> Scenario:
    if name == "default":
        return default_scenario()
    return load_scenario(ROOT / "examples" / "scenarios" / f"{name}.yaml")


def _with_beta(scenario: Scenario, beta: str) -> Scenario:
    raw = copy.deepcopy(dict(scenario.raw))
    raw["slider"] = {**dict(raw["slider"]), "beta": beta}
    return parse_scenario(raw)


def rim_pressure(a: float, b: float) -> Any:
    """A concave base: pressure ``1 + 3 |q|^2 / R^2`` (R = half the diagonal)."""
    r2 = 0.25 * (a * a + b * b)
    return lambda x, y: 1.0 + 3.0 * (x * x + y * y) / r2


def feet_pressure(a: float, b: float) -> Any:
    """Four feet near the corners: Gaussian bumps at ``(+-0.38 a, +-0.38 b)``."""
    s = 0.08 * min(a, b)

    def rho(x: Any, y: Any) -> Any:
        out = 0.0
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                out = out + np.exp(-((x - sx * 0.38 * a) ** 2 + (y - sy * 0.38 * b) ** 2) / (2 * s * s))
        return out

    return rho


def true_model(case: str, model: SliderPusher) -> SliderPusher:
    """The simulated slider of a case, for a plan made with ``model``."""
    a, b, r = model.width, model.length, model.pusher_radius
    if case == "noise":
        return model
    if case == "beta2":
        return SliderPusher(a, b, r, "limit_surface")
    if case == "rim":
        return SliderPusher(a, b, r, beta_from_pressure(rim_pressure(a, b), a, b))
    if case == "feet":
        return SliderPusher(a, b, r, beta_from_pressure(feet_pressure(a, b), a, b))
    raise ValueError(f"case: expected one of {', '.join(CASES)}, got {case!r}")


def prepare(scenarios: tuple[str, ...], cases: tuple[str, ...]) -> dict[str, dict[str, Any]]:
    """Plan every scenario as given and with beta_1; fill the module's reference table."""
    info: dict[str, dict[str, Any]] = {}
    for name in scenarios:
        base = _scenario(name)
        plans = {"own": plan(base)}
        if any(c != "noise" for c in cases):
            plans["beta1"] = plan(_with_beta(base, "uniform"))
        info[name] = {}
        for key, p in plans.items():
            p.raise_if_failed()
            info[name][key] = {"T": p.T, "beta": p.scenario.model().beta, "length": p.path_length}
        for case in cases:
            ref = Reference.from_plan(plans["own" if case == "noise" else "beta1"])
            _REFERENCES[(name, case)] = (ref, true_model(case, ref.model))
            info[name].setdefault("beta_true", {})[case] = _REFERENCES[(name, case)][1].beta
        print(
            f"planned {name}: T = {plans['own'].T:.3f} s"
            + (f" (beta_1 plan: {plans['beta1'].T:.3f} s)" if "beta1" in plans else ""),
            flush=True,
        )
    return info


def _task(
    job: tuple[str, str, str, float, int],
) -> tuple[tuple[str, str, str, float], list[dict[str, float]]]:
    name, case, controller, scale, n_seeds = job
    ref, model = _REFERENCES[(name, case)]
    ctrl = make_controller(controller)  # one instance for every seed: TV-LQR keeps its design
    rows = []
    for seed in range(n_seeds):
        run = execute(ref, ctrl, true_model=model, rate=RATE, input_noise=SIGMA, seed=seed, time_scale=scale)
        rows.append(run.metrics.to_dict())
    return (name, case, controller, scale), rows


def run_study(n_seeds: int, jobs: int, scenarios: tuple[str, ...], cases: tuple[str, ...]) -> dict[str, Any]:
    """Every scenario x case x controller x time scale, ``n_seeds`` seeds each."""
    info = prepare(scenarios, cases)
    tasks = [
        (s, c, k, ts, n_seeds) for s in scenarios for c in cases for k in CONTROLLERS for ts in TIME_SCALES
    ]
    start = time.perf_counter()
    results: dict[str, list[dict[str, float]]] = {}
    if jobs > 1:
        with mp.get_context("fork").Pool(jobs) as pool:
            for key, rows in pool.imap_unordered(_task, tasks):
                results["|".join(map(str, key))] = rows
    else:
        for task in tasks:
            key, rows = _task(task)
            results["|".join(map(str, key))] = rows
    print(f"{len(tasks) * n_seeds} executions in {time.perf_counter() - start:.0f} s", flush=True)
    return {"seeds": n_seeds, "sigma": SIGMA, "rate": RATE, "plans": info, "runs": results}


def _stats(rows: list[dict[str, float]], metric: str) -> tuple[float, float]:
    v = np.array([r[metric] for r in rows], dtype=np.float64)
    return float(np.median(v)), float(np.percentile(v, 90))


def _fails(rows: list[dict[str, float]]) -> int:
    return sum(1 for r in rows if r["final_position_error"] > FAIL_DISTANCE or r["progress"] < 0.99)


def _touching(rows: list[dict[str, float]]) -> int:
    """Runs in which the slider or the pusher touched an obstacle (checked on the true poses)."""
    return sum(1 for r in rows if r.get("obstacle_contacts", 0) > 0)


def tables(data: dict[str, Any]) -> str:
    """The markdown report: one table per scenario, then the summary over all of them."""
    runs = data["runs"]
    scenarios = list(dict.fromkeys(k.split("|")[0] for k in runs))
    cases = list(dict.fromkeys(k.split("|")[1] for k in runs))
    out = [
        "# Execution study: open loop vs feedback under noise and model mismatch",
        "",
        f"Quasi-static model, {data['rate']:.0f} Hz measurement and control, input noise sigma "
        f"{data['sigma']} on (v_p, omega_p) per period, {data['seeds']} seeds per cell (the same "
        "noise for every controller). Cells: median / 90th percentile. pos: final position error "
        "[m]; head: final heading error [rad]; dev: max distance to the planned path [m]; fail: "
        f"runs ending > {FAIL_DISTANCE} m from the goal or short of the path's end; loss: median "
        "contact losses; obst: runs in which the slider or the pusher touched an obstacle (their "
        "true poses against the obstacle polygons, at every control instant); T/T_plan: median "
        "duration over the plan's (time scale 1).",
        "",
        measured_by(f"python -m bench.execution_study --seeds {data['seeds']}"),
        "",
    ]
    for name in scenarios:
        p = data["plans"][name]
        own = p["own"]
        line = f"## {name}: plan T = {own['T']:.3f} s, path {own['length']:.2f} m, beta = {own['beta']:.4f}"
        if "beta1" in p:
            bt = ", ".join(f"{c} {b:.4f}" for c, b in p["beta_true"].items() if c != "noise")
            line += f"; mismatch plans with beta_1 = {p['beta1']['beta']:.4f} (T = {p['beta1']['T']:.3f} s), true beta: {bt}"
        out += [line, ""]
        out.append("| case | controller | scale | pos | head | dev | fail | loss | obst | T/T_plan |")
        out.append("|---|---|---|---|---|---|---|---|---|---|")
        for case in cases:
            for ctrl in CONTROLLERS:
                for scale in TIME_SCALES:
                    rows = runs.get(f"{name}|{case}|{ctrl}|{scale}")
                    if rows is None:
                        continue
                    cells = [" / ".join(f"{v:.3g}" for v in _stats(rows, m)) for m in METRICS]
                    loss = float(np.median([r["contact_losses"] for r in rows]))
                    dur = float(np.median([r["duration"] / (r["planned_duration"] * scale) for r in rows]))
                    out.append(
                        f"| {case} | {ctrl} | {scale} | {' | '.join(cells)} | {_fails(rows)}/{len(rows)} "
                        f"| {loss:.0f} | {_touching(rows)} | {dur:.2f} |"
                    )
        out.append("")
    out += ["## Summary over all scenarios and cases", ""]
    out.append(
        "| controller | scale | median pos | 90th pos | median dev | 90th dev | fail | obst "
        "| median T/T_plan |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|")
    for ctrl in CONTROLLERS:
        for scale in TIME_SCALES:
            rows = [r for k, v in runs.items() if k.endswith(f"|{ctrl}|{scale}") for r in v]
            if not rows:
                continue
            pos, dev = _stats(rows, "final_position_error"), _stats(rows, "max_deviation")
            dur = float(np.median([r["duration"] / (r["planned_duration"] * scale) for r in rows]))
            out.append(
                f"| {ctrl} | {scale} | {pos[0]:.3g} | {pos[1]:.3g} | {dev[0]:.3g} | {dev[1]:.3g} "
                f"| {_fails(rows)}/{len(rows)} | {_touching(rows)}/{len(rows)} | {dur:.2f} |"
            )
    out.append("")
    return "\n".join(out)


def figure(data: dict[str, Any], path: Path) -> Path:
    """Scatter of every run: one row per scenario, one column per metric, log scale."""
    from matplotlib.figure import Figure

    runs = data["runs"]
    scenarios = list(dict.fromkeys(k.split("|")[0] for k in runs))
    cases = list(dict.fromkeys(k.split("|")[1] for k in runs))
    fig = Figure(figsize=(15, 3.0 * len(scenarios) + 0.8), layout="constrained")
    axes = fig.subplots(len(scenarios), len(METRICS), squeeze=False)
    series = [(c, s) for c in CONTROLLERS for s in TIME_SCALES]
    colors = {"open_loop": "tab:red", "tvlqr": "tab:orange", "flatness": "tab:blue", "hybrid": "tab:green"}
    width = 0.8 / len(series)
    rng = np.random.default_rng(0)
    for i, name in enumerate(scenarios):
        for j, metric in enumerate(METRICS):
            ax = axes[i, j]
            for k, (ctrl, scale) in enumerate(series):
                for x, case in enumerate(cases):
                    rows = runs.get(f"{name}|{case}|{ctrl}|{scale}")
                    if rows is None:
                        continue
                    v = np.maximum([r[metric] for r in rows], 1e-5)
                    pos = x - 0.4 + width * (k + 0.5)
                    ax.scatter(
                        pos + rng.uniform(-0.3, 0.3, v.size) * width,
                        v,
                        s=6,
                        color=colors[ctrl],
                        alpha=0.35 if scale == 1.0 else 0.8,
                        marker="o" if scale == 1.0 else "^",
                        label=f"{ctrl}, time scale {scale}" if (x == 0 and i == 0 and j == 0) else None,
                    )
                    ax.plot([pos - 0.45 * width, pos + 0.45 * width], [np.median(v)] * 2, color="k", lw=1.2)
            ax.set_yscale("log")
            ax.set_xticks(range(len(cases)), cases)
            ax.grid(True, axis="y", lw=0.4, alpha=0.5)
            if i == 0:
                ax.set_title(metric.replace("_", " ") + (" [rad]" if "heading" in metric else " [m]"))
            if j == 0:
                ax.set_ylabel(name)
    fig.legend(loc="outside lower center", ncol=len(series), fontsize=8)
    fig.suptitle(
        f"execution study: {data['seeds']} seeds, sigma {data['sigma']} on (v_p, omega_p), "
        f"{data['rate']:.0f} Hz (black bars: medians)"
    )
    fig.savefig(path, dpi=110)
    return path


def _rounded(value: Any) -> Any:
    """Floats to 5 significant digits, for a compact JSON record."""
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    if isinstance(value, float):
        return float(f"{value:.5g}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    parser.add_argument("--output", type=Path, default=RESULTS)
    parser.add_argument(
        "--replot", action="store_true", help="rewrite the tables and the figure from execution_study.json"
    )
    args = parser.parse_args(argv)
    if args.replot:
        data = json.loads((args.output / "execution_study.json").read_text(encoding="utf-8"))
    else:
        data = run_study(args.seeds, args.jobs, tuple(args.scenarios), tuple(args.cases))
    args.output.mkdir(parents=True, exist_ok=True)
    report = tables(data)
    print(report)
    (args.output / "execution_study.md").write_text(report, encoding="utf-8")
    with open(args.output / "execution_study.json", "w", encoding="utf-8") as fh:
        json.dump(_rounded(data), fh, separators=(",", ":"))
    print(f"wrote {figure(data, args.output / 'execution_study.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
