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

Configurations (controller, plan, time scale): the default of ``flatpush execute``, the
receding-horizon controller ``mpc`` on the plan made for execution (the default margins of
:mod:`flatpush.execution.setup`: 45 % of ``|c| <= a/2`` and 20 % of every limit kept
free) as planned; the flat-output spline MPC ``flat_mpc`` and every other controller on
that margined plan; and the four older controllers on the time-optimal plan without
margins, as planned (time scale 1) and 20 % slower (time scale 0.8, the same path with
every input scaled by 0.8). Every run is judged as
``flatpush execute`` judges it (:func:`flatpush.execution.judge`: reached within 5 % of
the slider's smaller side and 0.05 rad where the goal gives a heading).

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
from flatpush.execution import Reference, execute, judge, make_controller
from flatpush.execution.setup import execution_scenario
from flatpush.model import SliderPusher
from flatpush.planning import default_scenario, load_scenario, parse_scenario, plan
from flatpush.pressure import beta_from_pressure
from flatpush.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
SCENARIOS = ("two-blocks", "slalom", "accel-limits", "default", "u-turn")
CASES = ("noise", "beta2", "rim", "feet")
CONTROLLERS = ("mpc", "open_loop", "tvlqr", "flatness", "hybrid")
#: (controller, plan, time scale): plan "margined" is made for execution, "plain" is not
CONFIGS: tuple[tuple[str, str, float], ...] = (
    ("mpc", "margined", 1.0),
    ("flat_mpc", "margined", 1.0),
    *((c, "margined", 1.0) for c in CONTROLLERS[1:]),
    *((c, "plain", s) for c in CONTROLLERS[1:] for s in (1.0, 0.8)),
)
METRICS = ("final_position_error", "final_heading_error", "max_deviation")
SIGMA = 0.05
RATE = 50.0
FAIL_DISTANCE = 0.1  # a run "fails" when it ends this far [m] from the goal

_REFERENCES: dict[tuple[str, str, str], tuple[Reference, SliderPusher, Scenario]] = {}


def label(config: tuple[str, str, float]) -> str:
    """``controller@plan@scale``, the key of a configuration in the record."""
    return "@".join(map(str, config))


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
    """Plan every scenario as given and with beta_1, each without and with the execution
    margins; fill the module's reference table."""
    info: dict[str, dict[str, Any]] = {}
    for name in scenarios:
        base = _scenario(name)
        bases = {"own": base}
        if any(c != "noise" for c in cases):
            bases["beta1"] = _with_beta(base, "uniform")
        info[name] = {}
        for key, sc in bases.items():
            for kind, planned in (("plain", sc), ("margined", execution_scenario(sc))):
                p = plan(planned).raise_if_failed()
                info[name][f"{key}|{kind}"] = {
                    "T": p.T,
                    "beta": p.scenario.model().beta,
                    "length": p.path_length,
                }
                for case in cases:
                    if (case == "noise") == (key == "own"):
                        ref = Reference.from_plan(p)
                        _REFERENCES[(name, case, kind)] = (ref, true_model(case, ref.model), base)
                        info[name].setdefault("beta_true", {})[case] = _REFERENCES[(name, case, kind)][1].beta
        print(
            f"planned {name}: T = {info[name]['own|plain']['T']:.3f} s, margined "
            f"{info[name]['own|margined']['T']:.3f} s",
            flush=True,
        )
    return info


def _task(
    job: tuple[str, str, tuple[str, str, float], int],
) -> tuple[tuple[str, str, str], list[dict[str, Any]]]:
    name, case, config, n_seeds = job
    controller, kind, scale = config
    ref, model, scenario = _REFERENCES[(name, case, kind)]
    ctrl = make_controller(controller)  # one instance for every seed: TV-LQR keeps its design
    rows = []
    for seed in range(n_seeds):
        run = execute(ref, ctrl, true_model=model, rate=RATE, input_noise=SIGMA, seed=seed, time_scale=scale)
        verdict = judge(run, scenario.goal, scenario.slider.width, scenario.slider.length)
        row: dict[str, Any] = {**run.metrics.to_dict(), "status": verdict.status}
        solve = run.report.get("solve_time")
        if solve is not None:
            row["solve_median"], row["solve_p95"], row["solve_max"] = (
                solve["median"],
                solve["p95"],
                solve["max"],
            )
        rows.append(row)
    return (name, case, label(config)), rows


def run_study(n_seeds: int, jobs: int, scenarios: tuple[str, ...], cases: tuple[str, ...]) -> dict[str, Any]:
    """Every scenario x case x configuration, ``n_seeds`` seeds each."""
    info = prepare(scenarios, cases)
    tasks = [(s, c, k, n_seeds) for s in scenarios for c in cases for k in CONFIGS]
    start = time.perf_counter()
    results: dict[str, list[dict[str, Any]]] = {}
    if jobs > 1:
        with mp.get_context("fork").Pool(jobs) as pool:
            for done, (key, rows) in enumerate(pool.imap_unordered(_task, tasks), 1):
                results["|".join(key)] = rows
                print(f"[{done}/{len(tasks)}] {' '.join(key)}", flush=True)
    else:
        for done, task in enumerate(tasks, 1):
            key, rows = _task(task)
            results["|".join(key)] = rows
            print(f"[{done}/{len(tasks)}] {' '.join(key)}", flush=True)
    print(f"{len(tasks) * n_seeds} executions in {time.perf_counter() - start:.0f} s", flush=True)
    return {"seeds": n_seeds, "sigma": SIGMA, "rate": RATE, "plans": info, "runs": results}


def _stats(rows: list[dict[str, float]], metric: str) -> tuple[float, float]:
    v = np.array([r[metric] for r in rows], dtype=np.float64)
    return float(np.median(v)), float(np.percentile(v, 90))


def _fails(rows: list[dict[str, Any]]) -> int:
    return sum(1 for r in rows if r["final_position_error"] > FAIL_DISTANCE or r["progress"] < 0.99)


def _reached(rows: list[dict[str, Any]]) -> int:
    return sum(1 for r in rows if r["status"] == "reached")


def _touching(rows: list[dict[str, Any]]) -> int:
    """Runs in which the slider or the pusher touched an obstacle (checked on the true poses)."""
    return sum(1 for r in rows if r.get("obstacle_contacts", 0) > 0)


def _duration(rows: list[dict[str, Any]], scale: float) -> float:
    return float(np.median([r["duration"] / (r["planned_duration"] * scale) for r in rows]))


def _configs(runs: dict[str, Any]) -> list[tuple[str, str, float]]:
    present = {k.split("|")[2] for k in runs}
    return [c for c in CONFIGS if label(c) in present]


def tables(data: dict[str, Any]) -> str:
    """The markdown report: the summary over all scenarios, then one table per scenario."""
    runs = data["runs"]
    scenarios = list(dict.fromkeys(k.split("|")[0] for k in runs))
    cases = list(dict.fromkeys(k.split("|")[1] for k in runs))
    configs = _configs(runs)
    out = [
        "# Execution study: open loop vs feedback under noise and model mismatch",
        "",
        f"Quasi-static model, {data['rate']:.0f} Hz measurement and control, input noise sigma "
        f"{data['sigma']} on (v_p, omega_p) per period, {data['seeds']} seeds per cell (the same "
        "noise for every controller). Plan: margined (made for execution, the default margins) "
        "or plain (time-optimal, no margins); scale: the time scale it runs at. reached: runs "
        "judged reached (5 % of the smaller side, 0.05 rad where the goal gives a heading); "
        "cells: median / 90th percentile; pos: final position error [m]; head: final heading "
        "error [rad]; dev: max distance to the planned path [m]; fail: runs ending > "
        f"{FAIL_DISTANCE} m from the goal or short of the path's end; loss: median contact "
        "losses; obst: runs in which the slider or the pusher touched an obstacle (their true "
        "poses against the obstacle polygons, at every control instant); T/T_plan: median "
        "duration over the duration of the plan it runs (at its time scale).",
        "",
        measured_by(f"python -m bench.execution_study --seeds {data['seeds']}"),
        "",
        "## Summary over all scenarios and cases",
        "",
        "| controller | plan | scale | reached | median pos | 90th pos | median dev | 90th dev | fail | obst "
        "| median T/T_plan |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for config in configs:
        rows = [r for k, v in runs.items() if k.endswith(f"|{label(config)}") for r in v]
        pos, dev = _stats(rows, "final_position_error"), _stats(rows, "max_deviation")
        ctrl, kind, scale = config
        out.append(
            f"| {ctrl} | {kind} | {scale} | {_reached(rows)}/{len(rows)} | {pos[0]:.3g} | {pos[1]:.3g} "
            f"| {dev[0]:.3g} | {dev[1]:.3g} | {_fails(rows)}/{len(rows)} | {_touching(rows)}/{len(rows)} "
            f"| {_duration(rows, scale):.2f} |"
        )
    for name in ("mpc", "flat_mpc"):
        solved = [r for k, v in runs.items() if f"|{name}@" in k for r in v]
        if not solved:
            continue
        med = np.median([r["solve_median"] for r in solved])
        p95 = np.percentile([r["solve_p95"] for r in solved], 50)
        top = max(r["solve_max"] for r in solved)
        out += [
            "",
            f"{name} solve times [ms] (one QP per control period, its set-up included): median of the "
            f"runs' medians {1e3 * med:.2f}, median of their 95th percentiles {1e3 * p95:.2f}, largest "
            f"{1e3 * top:.1f} (several runs shared the machine's two cores).",
        ]
    out.append("")
    for name in scenarios:
        p = data["plans"][name]
        own, marg = p["own|plain"], p["own|margined"]
        line = (
            f"## {name}: plan T = {own['T']:.3f} s (margined {marg['T']:.3f} s), path {own['length']:.2f} m, "
            f"beta = {own['beta']:.4f}"
        )
        if "beta1|plain" in p:
            bt = ", ".join(f"{c} {b:.4f}" for c, b in p["beta_true"].items() if c != "noise")
            line += (
                f"; mismatch plans with beta_1 = {p['beta1|plain']['beta']:.4f} (T = {p['beta1|plain']['T']:.3f} s, "
                f"margined {p['beta1|margined']['T']:.3f} s), true beta: {bt}"
            )
        out += [line, ""]
        out.append(
            "| case | controller | plan | scale | reached | pos | head | dev | fail | loss | obst | T/T_plan |"
        )
        out.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for case in cases:
            for config in configs:
                rows = runs.get(f"{name}|{case}|{label(config)}")
                if rows is None:
                    continue
                ctrl, kind, scale = config
                cells = [" / ".join(f"{v:.3g}" for v in _stats(rows, m)) for m in METRICS]
                loss = float(np.median([r["contact_losses"] for r in rows]))
                out.append(
                    f"| {case} | {ctrl} | {kind} | {scale} | {_reached(rows)}/{len(rows)} | {' | '.join(cells)} "
                    f"| {_fails(rows)}/{len(rows)} | {loss:.0f} | {_touching(rows)} | {_duration(rows, scale):.2f} |"
                )
        out.append("")
    return "\n".join(out)


def figure(data: dict[str, Any], path: Path) -> Path:
    """Scatter of every run: one row per scenario, one column per metric, log scale."""
    from matplotlib.figure import Figure

    runs = data["runs"]
    scenarios = list(dict.fromkeys(k.split("|")[0] for k in runs))
    cases = list(dict.fromkeys(k.split("|")[1] for k in runs))
    configs = _configs(runs)
    fig = Figure(figsize=(16, 3.0 * len(scenarios) + 1.2), layout="constrained")
    axes = fig.subplots(len(scenarios), len(METRICS), squeeze=False)
    colors = {
        "mpc": "tab:purple",
        "flat_mpc": "tab:brown",
        "open_loop": "tab:red",
        "tvlqr": "tab:orange",
        "flatness": "tab:blue",
        "hybrid": "tab:green",
    }
    markers = {("margined", 1.0): "o", ("plain", 1.0): "s", ("plain", 0.8): "^"}
    width = 0.8 / len(configs)
    rng = np.random.default_rng(0)
    for i, name in enumerate(scenarios):
        for j, metric in enumerate(METRICS):
            ax = axes[i, j]
            for k, config in enumerate(configs):
                ctrl, kind, scale = config
                for x, case in enumerate(cases):
                    rows = runs.get(f"{name}|{case}|{label(config)}")
                    if rows is None:
                        continue
                    v = np.maximum([r[metric] for r in rows], 1e-5)
                    pos = x - 0.4 + width * (k + 0.5)
                    ax.scatter(
                        pos + rng.uniform(-0.3, 0.3, v.size) * width,
                        v,
                        s=6,
                        color=colors[ctrl],
                        alpha=0.5,
                        marker=markers.get((kind, scale), "o"),
                        label=f"{ctrl}, {kind} plan, scale {scale}"
                        if (x == 0 and i == 0 and j == 0)
                        else None,
                    )
                    ax.plot([pos - 0.45 * width, pos + 0.45 * width], [np.median(v)] * 2, color="k", lw=1.2)
            ax.set_yscale("log")
            ax.set_xticks(range(len(cases)), cases)
            ax.grid(True, axis="y", lw=0.4, alpha=0.5)
            if i == 0:
                ax.set_title(metric.replace("_", " ") + (" [rad]" if "heading" in metric else " [m]"))
            if j == 0:
                ax.set_ylabel(name)
    fig.legend(loc="outside lower center", ncol=5, fontsize=8)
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
