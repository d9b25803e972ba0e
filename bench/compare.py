"""flatpush side by side with the peers a user would pick instead, in one run, on the same scenarios.

Peers (``bench/peers/``):

* **direct transcription** of the full minimum-time problem (CasADi + IPOPT multiple shooting,
  states, inputs and T at once) from the planner's own initial guess, against the whole plan;
* **toppra** for step 2 on the planner's step-1 path, against flatpush's step 2;
* **SLSQP** (scipy, the stand-in for the paper's fmincon) for step 1 on flatpush's own NLP,
  against flatpush's IPOPT step 1, both on the candidate route the planner chose.

Every result is checked the same way: flatpush, toppra and SLSQP (after flatpush's step 2)
with :func:`flatpush.planning.verify.checks.verify`, the direct transcription with the independent
dense check of :mod:`bench.peers.check` (which flatpush's trajectories also pass). Wall times
are medians over ``--repeats`` runs, the methods interleaved in each repeat (the machine is
shared: ratios measured in the same run are what count); SLSQP runs once (it is slow).

Writes ``bench/results/compare.md`` (the tables), ``bench/results/scaling_obstacles.png`` and
``bench/results/scaling_grid.png``; prints the same tables.

Run: ``.venv/bin/python -m bench.compare [--repeats 3] [--quick] [--no-slsqp]``
"""

from __future__ import annotations

import argparse
import json
import pickle
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.peers.check import check_plan, plan_open_loop_error
from bench.peers.common import Candidate, candidates
from bench.peers.direct import DirectOptions, DirectResult, flat_path_from, open_loop_error, solve_direct
from bench.peers.slsqp_peer import solve_slsqp_rounds
from bench.peers.toppra_peer import solve_toppra
from bench.provenance import measured_by
from bench.refine_stats import refine_attempts
from flatpush.planning.path.problem import solve_geometric
from flatpush.planning.planner import Plan, PlannerOptions, plan
from flatpush.planning.timing.between_nodes import PLANNER_GAP
from flatpush.planning.timing.fastest import fastest_timing
from flatpush.planning.timing.optimal import optimal_timing
from flatpush.planning.verify.checks import verify
from flatpush.scenario import Scenario, default_scenario, load_scenario
from flatpush.scenario.fields import random_field

ROOT = Path(__file__).resolve().parent.parent

EXAMPLES = ROOT / "examples" / "scenarios"
RESULTS = ROOT / "bench" / "results"
FIELD_SIZES = (2, 4, 8, 16, 32)
GRID_SIZES = (40, 80, 160, 320)
REFINE = True  # plan(..., refine=True) is measured too (--no-refine skips it)
EXTRA_LEVELS = 0  # and once with PlannerOptions(refine_levels=...) (--extra-levels; -1: none)


def scenarios(quick: bool = False) -> list[tuple[str, Scenario]]:
    """The example scenarios, the default one, and random fields (seed = obstacle count)."""
    out = [("default", default_scenario())]
    for name in ("two-blocks",) if quick else ("two-blocks", "slalom", "accel-limits"):
        out.append((name, load_scenario(EXAMPLES / f"{name}.yaml")))
    for n in (2, 4) if quick else FIELD_SIZES:
        out.append((f"random-{n}", random_field(n, seed=n)))
    return out


# ---------------------------------------------------------------------------------------------
# measurements


@dataclass
class Runs:
    """Wall times of repeated runs of one method and the last result."""

    times: list[float] = field(default_factory=list)
    result: Any = None

    @property
    def median(self) -> float:
        return statistics.median(self.times) if self.times else float("nan")

    def run(self, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        self.result = fn()
        self.times.append(time.perf_counter() - t0)
        return self.result


def flatpush_step2(scenario: Scenario, path: Any, n_cells: int) -> Any:
    """flatpush's step 2 on the planner's first grid, as the planner calls it: TOPP-RA,
    polished where it is not provably within ``PLANNER_GAP`` of the optimum."""
    model, limits = scenario.model(), scenario.pusher.limits
    return optimal_timing(model, path, limits, n_grid=n_cells, polish=True, gap_tolerance=PLANNER_GAP)


def chosen_candidate(p: Plan, cands: list[Candidate]) -> Candidate | None:
    """The candidate whose initial spline is the plan's initial path."""
    if p.initial_path is None:
        return None
    for c in cands:
        if c.control_points.shape == p.initial_path.control_points.shape and np.allclose(
            c.control_points, p.initial_path.control_points
        ):
            return c
    return None


def timed_and_verified(
    scenario: Scenario, path: Any, n_grid: int, opts: PlannerOptions
) -> tuple[bool, float]:
    """The planner's step 2 (``step2.fastest_timing``) and verification on a step-1 path."""
    _, law, _ = fastest_timing(scenario.model(), path, scenario.pusher.limits, opts.n_timing)
    if law is None:
        return False, float("inf")
    report = verify(scenario, path, law, 10 * n_grid + 1, 10 * opts.n_timing + 1)
    return report.ok, law.T


@dataclass
class Row:
    """Everything measured on one scenario."""

    name: str
    n_obstacles: int
    flat: Runs = field(default_factory=Runs)
    refined: Runs = field(default_factory=Runs)
    refined_fine: Runs = field(default_factory=Runs)
    direct: Runs = field(default_factory=Runs)
    step1_ipopt: Runs = field(default_factory=Runs)
    step1_slsqp: Runs = field(default_factory=Runs)
    step2_flat: Runs = field(default_factory=Runs)
    step2_greedy: Runs = field(default_factory=Runs)
    step2_toppra: Runs = field(default_factory=Runs)
    flat_ok: bool = False
    refined_ok: bool = False
    refined_fine_ok: bool = False
    slsqp_ok: bool = False
    slsqp_T: float = float("nan")
    ipopt_length: float = float("nan")
    flat_drift: float = float("nan")
    cross_T: float = float("nan")
    cross_ok: bool = False
    direct_drift: float = float("nan")


def measure(
    name: str, sc: Scenario, repeats: int, slsqp: bool, slsqp_limit: float, say: Callable[[str], None]
) -> Row:
    row = Row(name, len(sc.obstacles))
    opts = PlannerOptions()
    for _ in range(repeats):
        p = row.flat.run(lambda: plan(sc))
        if REFINE:
            row.refined.run(lambda: plan(sc, refine=True))
        row.direct.run(lambda: solve_direct(sc))
    p = row.flat.result
    row.flat_ok = bool(p.success and check_plan(p).ok)
    if REFINE:
        r = row.refined.result
        row.refined_ok = bool(r.success and r.trajectory is not None and check_plan(r).ok)
        if EXTRA_LEVELS >= 0:
            fine = row.refined_fine.run(
                lambda: plan(sc, PlannerOptions(refine_levels=EXTRA_LEVELS), refine=True)
            )
            row.refined_fine_ok = bool(fine.success and fine.trajectory is not None and check_plan(fine).ok)
    d: DirectResult = row.direct.result
    if p.success:
        row.flat_drift = plan_open_loop_error(p)
    if d.success:
        row.direct_drift = open_loop_error(sc, d)
        # the transcription's path as a flat path, timed and verified by flatpush itself
        row.cross_ok, row.cross_T = timed_and_verified(sc, flat_path_from(sc, d), 200, opts)
    say(
        f"  flatpush {p.status} T={p.T:.4f} ({row.flat.median:.2f} s); direct {d.status}"
        f"{'' if d.success else ' FAILED ' + d.message} T={d.T:.4f} ({row.direct.median:.2f} s)"
    )
    if p.path is None or p.geometric is None:
        return row
    # step 2 on the plan's path: flatpush against toppra
    n_geo = 10 * p.geometric.n_grid + 1
    for _ in range(max(repeats, 5)):
        row.step2_flat.run(lambda: flatpush_step2(sc, p.path, opts.n_timing))
        row.step2_greedy.run(
            lambda: optimal_timing(sc.model(), p.path, sc.pusher.limits, n_grid=opts.n_timing)
        )
        res = solve_toppra(sc, p.path, opts.n_timing, n_geo)
        row.step2_toppra.times.append(res.wall_time)  # toppra's solve, not the verification
        row.step2_toppra.result = res
    # step 1 on the chosen candidate: IPOPT against SLSQP
    cand = chosen_candidate(p, candidates(sc, opts))
    if cand is None:
        return row
    for _ in range(repeats):
        g = row.step1_ipopt.run(lambda: solve_geometric(cand.problem, cand.control_points))
    row.ipopt_length = g.length
    if slsqp:
        s = row.step1_slsqp.run(
            lambda: solve_slsqp_rounds(cand.problem, cand.control_points, time_limit=slsqp_limit)
        )
        if s.success:
            row.slsqp_ok, row.slsqp_T = timed_and_verified(sc, s.path, cand.n_grid, opts)
        say(
            f"  step 1: IPOPT {row.step1_ipopt.median:.2f} s, SLSQP {s.status} {row.step1_slsqp.median:.1f} s"
        )
    return row


def grid_scaling(
    sc: Scenario, sizes: tuple[int, ...], repeats: int, say: Callable[[str], None]
) -> list[dict[str, Any]]:
    """Wall time of flatpush and of the direct transcription against the grid size."""
    out = []
    for n in sizes:
        flat, direct = Runs(), Runs()
        for _ in range(repeats):
            flat.run(lambda: plan(sc, PlannerOptions(n_grid=n)))  # noqa: B023
            direct.run(lambda: solve_direct(sc, DirectOptions(n_intervals=n)))  # noqa: B023
        p, d = flat.result, direct.result
        out.append(
            {
                "n": n,
                "flat_grid": p.geometric.n_grid if p.geometric is not None else n,
                "flat_time": flat.median,
                "flat_T": p.T,
                "flat_ok": p.success,
                "direct_grid": d.n_intervals,
                "direct_time": direct.median,
                "direct_T": d.T,
                "direct_ok": d.success,
            }
        )
        say(
            f"  grid {n}: flatpush {flat.median:.2f} s (T={p.T:.4f}), direct {direct.median:.2f} s (T={d.T:.4f})"
        )
    return out


# ---------------------------------------------------------------------------------------------
# output


def _f(x: float, digits: int = 4) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.{digits}g}"


def _yes(ok: bool) -> str:
    return "yes" if ok else "**no**"


def slope(x: Sequence[float], y: Sequence[float]) -> float:
    """Exponent k of a least-squares fit y ~ x^k on a log-log scale (nan with < 2 points)."""
    xs, ys = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    keep = np.isfinite(xs) & np.isfinite(ys) & (xs > 0) & (ys > 0)
    if keep.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(xs[keep]), np.log(ys[keep]), 1)[0])


def _comparable(a: float, b: float) -> bool:
    return bool(np.isfinite(a) and np.isfinite(b) and b != 0)


def _ratio(a: float, b: float, digits: int = 3) -> str:
    return f"{a / b:.{digits}g}" if _comparable(a, b) else "-"


def _excess(a: float, b: float) -> str:
    """``a / b - 1`` with its sign, to show by how much a target ``a <= b`` is met or missed."""
    return f"{a / b - 1:+.2e}" if _comparable(a, b) else "-"


def _refine_iterations(result: Plan) -> int:
    """Iterations (QP solves) of a refined plan's attempts, all levels together."""
    return sum(int(a["iterations"]) for a in refine_attempts(result))


def tables(rows: list[Row], grid: list[dict[str, Any]], grid_name: str, repeats: int) -> str:
    lines = [
        f"{measured_by(f'python -m bench.compare --repeats {repeats}')} Wall times are medians of {repeats} "
        "interleaved runs "
        "(SLSQP: one run); ratios are flatpush / peer, so a wall-time ratio below 1 means "
        "flatpush is faster and a T ratio above 1 means flatpush's push is slower.",
        "",
        "### Whole plan: flatpush (its default pipeline, joint stage included) against direct transcription",
        "",
    ]
    head = "| scenario | obstacles | flatpush ok | direct ok | flatpush wall [s] | direct wall [s] | wall ratio | flatpush T [s] | direct T [s] | T ratio | flatpush L [m] | direct L [m] | direct N x RK4 steps |"
    if REFINE:
        head += " refined ok | refined wall [s] | refined iterations | refined T [s] | T plan / refined | T refined / direct - 1 |"
    lines += [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        p, d = r.flat.result, r.direct.result
        cells = [
            r.name,
            str(r.n_obstacles),
            _yes(r.flat_ok),
            _yes(d.success),
            _f(r.flat.median, 3),
            _f(r.direct.median, 3),
            _ratio(r.flat.median, r.direct.median),
            _f(p.T, 5),
            _f(d.T, 5),
            _ratio(p.T, d.T, 4),
            _f(p.path_length, 5),
            _f(d.path_length, 5),
            f"{d.n_intervals} x {d.substeps}",
        ]
        if REFINE:
            q = r.refined.result
            cells += [
                _yes(r.refined_ok),
                _f(r.refined.median, 3),
                str(_refine_iterations(q)),
                _f(q.T, 5),
                _ratio(p.T, q.T, 4),
                _excess(q.T, d.T),
            ]
        lines.append("| " + " | ".join(cells) + " |")
    n_ok = sum(r.flat_ok for r in rows), sum(r.direct.result.success for r in rows)
    lines += ["", f"Success: flatpush {n_ok[0]}/{len(rows)}, direct transcription {n_ok[1]}/{len(rows)}.", ""]
    if REFINE and EXTRA_LEVELS >= 0:
        defaults = PlannerOptions()
        lines += [
            "The refinement above uses the planner's defaults: from the plan's spline, then with a knot",
            "inserted in every span, the refinement runs again from the best plan, up to",
            f"{defaults.refine_levels} times while it improves and the budget lasts",
            f"({defaults.refine_max_iter} IPOPT iterations). Here it is run once with",
            f"`PlannerOptions(refine_levels={EXTRA_LEVELS})`. 'Levels run' counts the finer splines tried;",
            "'control points' is the finest spline's count.",
            "",
            "| scenario | ok | levels run | control points | wall [s] | T [s] | T refined (default) [s] | T / direct - 1 |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            q = r.refined_fine.result
            attempts = refine_attempts(q)
            if q is None or not attempts:
                continue
            lines.append(
                f"| {r.name} | {_yes(r.refined_fine_ok)} | {max(a['level'] for a in attempts)} | "
                f"{max(a['n_control'] for a in attempts)} | {_f(r.refined_fine.median, 3)} | {_f(q.T, 5)} | "
                f"{_f(r.refined.result.T, 5)} | {_excess(q.T, r.direct.result.T)} |"
            )
        lines.append("")
    lines += [
        "Open-loop replay (not part of success): distance from the goal of each method's pusher",
        "inputs integrated from the start state alone (flatpush: solve_ivp at rtol 1e-10 on the",
        "exact inputs; direct: RK4 with 16 steps per interval on its piecewise-constant inputs).",
        "Pushing amplifies every error along the way, so these measure accuracy times instability.",
        "",
        "| scenario | flatpush [m] | direct [m] |",
        "|---|---|---|",
    ]
    lines += [f"| {r.name} | {r.flat_drift:.1e} | {r.direct_drift:.1e} |" for r in rows]
    lines += [
        "",
        "Cross-check of the transcription's T: its slider path fitted by a degree-5 B-spline",
        "(60 control points, least squares, ends and headings exact), then timed by flatpush's",
        "step 2 and verified by flatpush's `verify`. The fit loses some of the path's shape.",
        "",
        "| scenario | direct T [s] | flatpush step 2 on the direct path T [s] | verified | flatpush two-step T [s] |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {r.name} | {_f(r.direct.result.T, 5)} | {_f(r.cross_T, 5)} | {_yes(r.cross_ok)} | {_f(r.flat.result.T, 5)} |"
        for r in rows
    ]
    lines.append("")

    lines += [
        "### Step 2 on the planner's path: flatpush against toppra (1000 cells)",
        "",
        "flatpush as the planner calls it on its first grid (TOPP-RA, polished by the barrier method",
        "where the greedy pass is not provably within 1e-3 of the optimum), and its greedy pass alone",
        "(what toppra computes); T is the node-wise optimum. 'Verified' is after the post-processing",
        "for between-node peaks, the same for both: cells split and solved again, then lowered where a",
        "limit is still exceeded (cell by cell with velocity limits only, uniformly with acceleration limits).",
        "",
        "| scenario | flatpush ok | toppra ok | flatpush [ms] | flatpush greedy [ms] | toppra [ms] | toppra + joint path [ms] | time ratio | greedy time ratio | flatpush T [s] | toppra T [s] | T ratio - 1 | greedy T ratio - 1 | T verified flatpush / toppra |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r.step2_flat.result is None:
            continue
        a, b, gr = r.step2_flat.result, r.step2_toppra.result, r.step2_greedy.result
        lines.append(
            "| "
            + " | ".join(
                [
                    r.name,
                    _yes(bool(a.success)),
                    _yes(bool(b.success)),
                    _f(1e3 * r.step2_flat.median, 3),
                    _f(1e3 * r.step2_greedy.median, 3),
                    _f(1e3 * r.step2_toppra.median, 3),
                    _f(1e3 * b.wall_time_with_path, 3),
                    _ratio(r.step2_flat.median, r.step2_toppra.median),
                    _ratio(r.step2_greedy.median, r.step2_toppra.median),
                    _f(a.T, 7),
                    _f(b.T, 7),
                    f"{a.T / b.T - 1:+.1e}" if np.isfinite(b.T) else "-",
                    f"{gr.T / b.T - 1:+.1e}" if np.isfinite(b.T) else "-",
                    _ratio(r.flat.result.T, b.T_verified),
                ]
            )
            + " |"
        )
    lines.append("")

    if any(r.step1_slsqp.times for r in rows):
        lines += [
            "### Step 1 on the chosen candidate: IPOPT (flatpush) against SLSQP (scipy, for fmincon)",
            "",
            "| scenario | SLSQP ok (verified) | IPOPT [s] | SLSQP [s] | time ratio | IPOPT L [m] | SLSQP L [m] | SLSQP iterations | T after step 2, SLSQP path [s] |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            if not r.step1_slsqp.times:
                continue
            s = r.step1_slsqp.result
            lines.append(
                "| "
                + " | ".join(
                    [
                        r.name,
                        _yes(r.slsqp_ok) + ("" if s.success else f" ({s.status[:40]})"),
                        _f(r.step1_ipopt.median, 3),
                        _f(r.step1_slsqp.median, 3),
                        _ratio(r.step1_ipopt.median, r.step1_slsqp.median),
                        _f(r.ipopt_length, 6),
                        _f(s.length, 6),
                        str(s.iterations),
                        _f(r.slsqp_T, 5),
                    ]
                )
                + " |"
            )
        lines.append("")

    fields = [r for r in rows if r.name.startswith("random-")]
    lines += [
        "### Wall time against the number of obstacles (random fields)",
        "",
        "| obstacles | flatpush [s] | direct [s] | IPOPT step 1 [s] | SLSQP step 1 [s] |",
        "|---|---|---|---|---|",
    ]
    for r in fields:
        lines.append(
            f"| {r.n_obstacles} | {_f(r.flat.median, 3)} | {_f(r.direct.median, 3)} | "
            f"{_f(r.step1_ipopt.median, 3)} | {_f(r.step1_slsqp.median, 3)} |"
        )
    n = [r.n_obstacles for r in fields]
    fits = [
        slope(n, [getattr(r, k).median for r in fields])
        for k in ("flat", "direct", "step1_ipopt", "step1_slsqp")
    ]
    lines.append(
        "| fitted exponent k (wall ~ n^k; SLSQP: finished runs only) | "
        + " | ".join(_f(k, 2) for k in fits)
        + " |"
    )
    lines += [
        "",
        f"### Wall time against the grid size ({grid_name})",
        "",
        "| requested grid | flatpush step-1 grid | flatpush [s] | flatpush T [s] | direct intervals | direct [s] | direct T [s] | wall ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for g in grid:
        lines.append(
            f"| {g['n']} | {g['flat_grid']} | {_f(g['flat_time'], 3)} | {_f(g['flat_T'], 5)}"
            f"{'' if g['flat_ok'] else ' (failed)'} | {g['direct_grid']} | {_f(g['direct_time'], 3)} | "
            f"{_f(g['direct_T'], 5)}{'' if g['direct_ok'] else ' (failed)'} | "
            f"{_ratio(g['flat_time'], g['direct_time'])} |"
        )
    k_flat = slope([g["flat_grid"] for g in grid], [g["flat_time"] for g in grid])
    k_direct = slope([g["direct_grid"] for g in grid], [g["direct_time"] for g in grid])
    lines += [
        "",
        f"Fitted exponents (wall ~ grid^k): flatpush k = {_f(k_flat, 2)}, direct k = {_f(k_direct, 2)}.",
        "",
    ]
    return "\n".join(lines)


def summary(rows: list[Row], grid: list[dict[str, Any]]) -> dict[str, Any]:
    """The raw numbers of the tables, for later use."""

    def num(x: Any) -> Any:
        return float(x) if isinstance(x, (int, float, np.floating)) and np.isfinite(x) else None

    out = []
    for r in rows:
        p, d = r.flat.result, r.direct.result
        item: dict[str, Any] = {
            "scenario": r.name,
            "obstacles": r.n_obstacles,
            "flatpush": {"ok": r.flat_ok, "wall": r.flat.times, "T": num(p.T), "L": num(p.path_length)},
            "direct": {
                "ok": bool(d.success),
                "wall": r.direct.times,
                "T": num(d.T),
                "L": num(d.path_length),
                "n_intervals": d.n_intervals,
                "substeps": d.substeps,
                "iterations": d.iterations,
            },
            "cross_check": {"ok": r.cross_ok, "T": num(r.cross_T)},
            "open_loop_error": {"flatpush": num(r.flat_drift), "direct": num(r.direct_drift)},
        }
        if REFINE and r.refined.result is not None:
            item["refined"] = {
                "ok": r.refined_ok,
                "wall": r.refined.times,
                "T": num(r.refined.result.T),
                "iterations": _refine_iterations(r.refined.result),
            }
        if REFINE and r.refined_fine.result is not None:
            item["refined_levels"] = {
                "levels": EXTRA_LEVELS,
                "ok": r.refined_fine_ok,
                "wall": r.refined_fine.times,
                "T": num(r.refined_fine.result.T),
                "attempts": refine_attempts(r.refined_fine.result),
            }
        if r.step2_toppra.result is not None:
            item["step2"] = {
                "flatpush_wall": r.step2_flat.times,
                "flatpush_greedy_wall": r.step2_greedy.times,
                "toppra_wall": r.step2_toppra.times,
                "flatpush_T": num(r.step2_flat.result.T),
                "flatpush_greedy_T": num(r.step2_greedy.result.T),
                "toppra_T": num(r.step2_toppra.result.T),
                "toppra_ok": bool(r.step2_toppra.result.success),
            }
        if r.step1_ipopt.times:
            item["step1"] = {"ipopt_wall": r.step1_ipopt.times, "ipopt_L": num(r.ipopt_length)}
        if r.step1_slsqp.result is not None:
            s = r.step1_slsqp.result
            item["step1"].update(
                slsqp_wall=r.step1_slsqp.times,
                slsqp_L=num(s.length),
                slsqp_success=bool(s.success),
                slsqp_iterations=s.iterations,
                slsqp_verified=r.slsqp_ok,
                slsqp_T=num(r.slsqp_T),
            )
        out.append(item)
    return {"refine": REFINE, "scenarios": out, "grid": grid}


def plots(rows: list[Row], grid: list[dict[str, Any]], grid_name: str, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fields = [r for r in rows if r.name.startswith("random-")]
    n = [r.n_obstacles for r in fields]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    series = [
        ("flatpush plan (two steps)", [r.flat.median for r in fields], "o-"),
        ("direct transcription (IPOPT)", [r.direct.median for r in fields], "s-"),
        ("flatpush step 1 (IPOPT)", [r.step1_ipopt.median for r in fields], "o--"),
        ("step 1 with SLSQP", [r.step1_slsqp.median for r in fields], "^:"),
    ]
    for label, values, style in series:
        if np.any(np.isfinite(values)):
            ax.plot(n, values, style, label=label)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("obstacles in the random field")
    ax.set_ylabel("wall time [s] (median)")
    ax.set_title("Wall time against the number of obstacles")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "scaling_obstacles.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.plot([g["flat_grid"] for g in grid], [g["flat_time"] for g in grid], "o-", label="flatpush plan")
    ax.plot(
        [g["direct_grid"] for g in grid], [g["direct_time"] for g in grid], "s-", label="direct transcription"
    )
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("grid intervals (flatpush step 1; direct: shooting intervals)")
    ax.set_ylabel("wall time [s] (median)")
    ax.set_title(f"Wall time against the grid size ({grid_name})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "scaling_grid.png", dpi=120)
    plt.close(fig)


def main() -> None:
    global REFINE, EXTRA_LEVELS
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="few scenarios and grids (a smoke run)")
    parser.add_argument("--no-slsqp", action="store_true", help="skip the (slow) SLSQP peer")
    parser.add_argument("--slsqp-time-limit", type=float, default=600.0, help="seconds per SLSQP step 1")
    parser.add_argument("--output", type=Path, default=RESULTS, help="directory of the results")
    parser.add_argument("--no-refine", action="store_true", help="skip plan(..., refine=True)")
    parser.add_argument(
        "--extra-levels",
        type=int,
        default=EXTRA_LEVELS,
        help="finer-spline levels of an extra refined run (-1: none; default: %(default)s)",
    )
    parser.add_argument(
        "--cache", type=Path, default=None, help="pickle of measured scenarios: resume from it, extend it"
    )
    args = parser.parse_args()
    REFINE, EXTRA_LEVELS = not args.no_refine, args.extra_levels
    out: Path = args.output
    out.mkdir(parents=True, exist_ok=True)

    def say(msg: str) -> None:
        print(msg, flush=True)

    done: dict[str, Row] = {}
    if args.cache is not None and args.cache.exists():
        done = pickle.loads(args.cache.read_bytes())
        say(f"resuming: {', '.join(done)} measured already")
    rows = []
    for name, sc in scenarios(args.quick):
        if name not in done:
            say(f"{name}:")
            done[name] = measure(name, sc, args.repeats, not args.no_slsqp, args.slsqp_time_limit, say)
            if args.cache is not None:
                args.cache.write_bytes(pickle.dumps(done))
        rows.append(done[name])
    grid_name = "default scenario"
    say(f"grid sizes, {grid_name}:")
    grid = grid_scaling(default_scenario(), GRID_SIZES[:2] if args.quick else GRID_SIZES, args.repeats, say)
    text = tables(rows, grid, grid_name, args.repeats)
    (out / "compare.md").write_text(text + "\n")
    (out / "compare.json").write_text(json.dumps(summary(rows, grid), indent=1) + "\n")
    plots(rows, grid, grid_name, out)
    print()
    print(text)


if __name__ == "__main__":
    main()
