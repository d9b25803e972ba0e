"""Physics validation of the quasi-static model in MuJoCo.

What it measures
----------------
1. **The support grid.** The slider stands on ``n x n`` sprung Coulomb point supports of
   equal load (:class:`flatpush.execution.mujoco_sim.MujocoSimulator`). For each n: the
   grid's least-work and limit-surface factors (``beta_from_points``) against the
   uniform-pressure values, the exact quasi-static factor of Coulomb point supports
   ``beta(c)`` (:func:`~flatpush.pressure.coulomb_beta`), and the cost of a
   MuJoCo step.
2. **Quasi-static check.** Two pushes, each driven at constant pusher speeds from 0.03 to
   2 m/s (ramped up and down at ``mu g / 4``, with ``omega_p = kappa_p v_p`` so the pusher's
   path is the same at every speed): a straight push (c0 = a/10, 2 m) and a curved push
   (pusher on a circle, starting in the steady state of eq. (dk) with the grid's
   limit-surface beta, 135 degrees of turn). MuJoCo's slider is compared with eq. (dk) with the
   grid's beta of both kinds and with the exact Coulomb counterpart; the error is the
   largest distance between the slider centroids over the run divided by the pusher's
   path length. The 2% speed is where that error first exceeds 2% (log-log interpolation).
3. **Convergence.** The curved push at 0.1 and 0.5 m/s under other time steps (contact time
   constant held), contact time constants, grids and solver options.
4. **Scenarios.** Every example scenario and every test scenario that plans, face
   switching included, and the first :data:`RANDOM_POLYGONS` random polygons of
   ``bench.faces_bench``, are run in MuJoCo as ``flatpush execute SCENARIO --sim mujoco``
   runs them: planned with the default execution margins (a smaller contact margin where
   none admits a plan, :func:`flatpush.execution.setup.plan_for_execution`) and the
   pusher's speed capped at the quasi-static speed for the slider's size
   (:func:`flatpush.execution.setup.quasi_static_speed`), within :data:`PLAN_BUDGET`
   seconds, executed segment by segment (:func:`flatpush.execution.execute`) by the
   receding-horizon controller (the default) and, on the examples, by the four others, and
   judged as the CLI judges it. Obstacle contacts are MuJoCo's own count.

Writes ``bench/results/mujoco_study.md``, ``mujoco_study.json``, ``mujoco_quasistatic.png``,
``mujoco_scenarios.png`` and ``mujoco_run.gif`` (the default controller on u-turn).

Run: ``.venv/bin/python -m bench.mujoco_study [--quick]`` (about an hour on two shared
cores; --quick about 3); ``--only-scenarios`` runs the scenarios again (about 40 minutes);
``--replot`` rewrites the table and plots from the JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from bench.provenance import measured_by
from flatpush.execution.mujoco_sim import MujocoSimulator
from flatpush.execution.mujoco_world import MujocoSettings
from flatpush.geometry import beta_limit_surface, beta_uniform
from flatpush.model import SliderPusher, dk_rates
from flatpush.pressure import beta_from_points, coulomb_beta, grid_points

RESULTS = Path(__file__).resolve().parent / "results"
SLIDER = SliderPusher(1.0, 1.0, 0.2)  # the paper's example geometry (a = b = 1, r = 0.2)
DT_CTRL = 0.01  # command period of the quasi-static study [s]
THRESHOLD = 0.02  # "holds within 2% of path length"
CONTROLLERS = ["mpc", "open_loop", "flatness", "tvlqr", "hybrid"]
GIF_SCENARIO = "u-turn"  # the closed-loop run rendered to bench/results/mujoco_run.gif
BASE = MujocoSettings()


# --------------------------------------------------------------------------------------
# references: eq. (dk) with a constant beta or with the exact Coulomb beta(c)
# --------------------------------------------------------------------------------------


def grid_betas(settings: MujocoSettings, model: SliderPusher = SLIDER) -> dict[str, Any]:
    pts = grid_points(model.width, model.length, settings.grid)
    w = np.ones(len(pts))
    cs = np.linspace(0.0, 0.5 * model.width, 201)
    return {
        "least_work": beta_from_points(pts, w, "least_work"),
        "limit_surface": beta_from_points(pts, w, "limit_surface"),
        "coulomb_c": cs,
        "coulomb_beta": coulomb_beta(pts, w, cs),
    }


def rollout_along_arc(
    beta: Any, alpha: float, x0: NDArray[np.float64], phi0: float, kappa_p: float, length: float
) -> Any:
    """Eq. (dk) driven by a unit-speed pusher (``omega_p = kappa_p``) over arc length s.

    ``beta`` is a number or a callable beta(c). Returns the dense solution of
    ``(x_s, y_s, theta_s, c, theta_p)`` as a function of the pusher's arc length.
    """
    beta_of = beta if callable(beta) else (lambda c: beta)

    def rhs(_: float, y: NDArray[np.float64]) -> list[float]:
        phi = y[4] - y[2]
        rates = dk_rates(
            y[2], y[3], -math.sin(phi), math.cos(phi), float(beta_of(y[3])), alpha, math.sin, math.cos
        )
        return [*rates, kappa_p]

    y0 = [*x0[:3], x0[3], x0[2] + phi0]
    sol = solve_ivp(rhs, (0.0, length), y0, method="DOP853", rtol=1e-10, atol=1e-12, dense_output=True)
    return sol.sol


@dataclass(frozen=True)
class Push:
    """A pusher motion at constant curvature from a given contact, driven at some speed."""

    name: str
    c0: float
    phi0: float  # pusher heading relative to the slider at the start [rad]
    kappa_p: float  # curvature of the pusher's path [1/m]
    length: float  # pusher path length [m]


def straight_push(model: SliderPusher = SLIDER) -> Push:
    return Push("straight", 0.1 * model.width, 0.0, 0.0, 2.0)


def curved_push(beta: float, model: SliderPusher = SLIDER, c0: float = 0.15) -> Push:
    """Steady turning of eq. (dk) with ``beta``: the slider on a circle of radius beta^2 / c0.

    The pusher turns by 135 degrees: the real (Coulomb) slider turns tighter and its contact
    drifts towards the corner, reaching |c| = 0.34 m of 0.5 m by then (half a turn would
    push it off the face).
    """
    alpha = model.alpha
    r_slider = beta * beta / c0
    r_pusher = math.hypot(r_slider + c0, alpha)
    # cdot = 0: v_t = alpha c v_n / (beta^2 + c^2), phi = atan2(-v_t, v_n)
    phi0 = math.atan2(-alpha * c0 / (beta * beta + c0 * c0), 1.0)
    return Push("curved", c0, phi0, 1.0 / r_pusher, 0.75 * math.pi * r_pusher)


def speed_profile(v: float, length: float, accel: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Piecewise-constant speeds (one per command period) of a trapezoid covering ``length``."""
    t_ramp = v / accel
    d_ramp = 0.5 * v * t_ramp
    if 2.0 * d_ramp > 0.5 * length:  # keep at least half the push at full speed
        accel = 4.0 * v * v / length
        t_ramp, d_ramp = v / accel, 0.25 * length
    t_total = 2.0 * t_ramp + (length - 2.0 * d_ramp) / v
    n = math.ceil(t_total / DT_CTRL)
    tm = (np.arange(n) + 0.5) * DT_CTRL
    speeds = np.minimum(v, accel * np.minimum(tm, t_total - tm)).clip(0.0)
    # rescale so that the pusher covers the length exactly
    speeds *= length / (speeds.sum() * DT_CTRL)
    return np.asarray(tm, dtype=np.float64), np.asarray(speeds, dtype=np.float64)


def run_push(push: Push, v: float, settings: MujocoSettings, model: SliderPusher = SLIDER) -> dict[str, Any]:
    """Drive the push in MuJoCo at speed ``v``; return the sampled slider states."""
    sim = MujocoSimulator(model, settings=settings)
    x0 = np.array([0.0, 0.0, 0.0, push.c0])
    p0 = np.array([*model.pusher_position(x0), push.phi0])
    sim.reset(x0, p0)
    _, speeds = speed_profile(v, push.length, 0.25 * settings.floor_friction * 9.81)
    s = np.concatenate([[0.0], np.cumsum(speeds) * DT_CTRL])
    states = [sim.state()]
    detached = 0
    start = time.perf_counter()
    for vk in speeds:
        sim.step(float(vk), float(push.kappa_p * vk), DT_CTRL)
        states.append(sim.state())
        detached += sim.contact() is None
    wall = time.perf_counter() - start
    sim_time = sim.time
    return {
        "s": s,
        "states": np.array(states),
        "wall": wall,
        "sim_time": sim_time,
        "steps": round(sim_time / settings.timestep),
        "detached": detached,
        "samples": len(speeds),
    }


def push_errors(push: Push, run: dict[str, Any], refs: dict[str, Any]) -> dict[str, dict[str, float]]:
    out = {"mujoco": {"max_c": float(np.abs(run["states"][:, 3]).max())}}
    for name, sol in refs.items():
        ref = sol(run["s"]).T
        pos = np.hypot(run["states"][:, 0] - ref[:, 0], run["states"][:, 1] - ref[:, 1])
        head = np.abs(run["states"][:, 2] - ref[:, 2])
        out[name] = {
            "pos": float(pos.max() / push.length),
            "final_pos": float(pos[-1] / push.length),
            "heading": float(head.max()),
            "max_c": float(np.abs(ref[:, 3]).max()),
        }
    return out


def references(push: Push, betas: dict[str, Any], model: SliderPusher = SLIDER) -> dict[str, Any]:
    x0 = np.array([0.0, 0.0, 0.0, push.c0])
    cs, bc = betas["coulomb_c"], betas["coulomb_beta"]

    def beta_c(c: float) -> float:
        return float(np.interp(abs(c), cs, bc))

    return {
        name: rollout_along_arc(beta, model.alpha, x0, push.phi0, push.kappa_p, push.length)
        for name, beta in (
            ("beta_least_work", betas["least_work"]),
            ("beta_limit_surface", betas["limit_surface"]),
            ("coulomb", beta_c),
        )
    }


def fit_constant_beta(push: Push, run: dict[str, Any], model: SliderPusher = SLIDER) -> tuple[float, float]:
    """The constant beta whose eq. (dk) best matches a MuJoCo run (largest centroid error)."""
    from scipy.optimize import minimize_scalar

    x0 = np.array([0.0, 0.0, 0.0, push.c0])

    def err(beta: float) -> float:
        sol = rollout_along_arc(beta, model.alpha, x0, push.phi0, push.kappa_p, push.length)
        ref = sol(run["s"]).T
        return float(np.hypot(*(run["states"][:, :2] - ref[:, :2]).T).max() / push.length)

    res = minimize_scalar(err, bounds=(0.15, 0.6), method="bounded", options={"xatol": 1e-4})
    return float(res.x), float(res.fun)


def crossing_speed(speeds: list[float], errors: list[float], level: float = THRESHOLD) -> float | None:
    """The speed at which the error first exceeds ``level`` (log-log interpolation).

    None when it never does; 0 when the slowest speed already exceeds it.
    """
    for k, e in enumerate(errors):
        if e > level:
            if k == 0:
                return 0.0
            v0, v1, e0, e1 = speeds[k - 1], speeds[k], errors[k - 1], errors[k]
            f = (math.log(level) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(v0) + f * (math.log(v1) - math.log(v0)))
    return None


# --------------------------------------------------------------------------------------
# the study
# --------------------------------------------------------------------------------------


def grid_study(grids: list[int]) -> list[dict[str, Any]]:
    a, b = SLIDER.width, SLIDER.length
    b1, b2 = beta_uniform(a, b), beta_limit_surface(a, b)
    rows = []
    for n in grids:
        st = replace(BASE, grid=n)
        g = grid_betas(st)
        bc = coulomb_beta(grid_points(a, b, n), np.ones(n * n), [0.0, 0.25 * a, 0.5 * a])
        sim = MujocoSimulator(SLIDER, settings=st)
        sim.reset([0, 0, 0, 0.05], [0.05, -SLIDER.alpha, 0])
        t0 = time.perf_counter()
        sim.step(0.1, 0.0, 1.0)
        ms = (time.perf_counter() - t0) / round(1.0 / st.timestep) * 1e3
        rows.append(
            {
                "grid": n,
                "beta_least_work": g["least_work"],
                "ratio_least_work": g["least_work"] / b1,
                "beta_limit_surface": g["limit_surface"],
                "ratio_limit_surface": g["limit_surface"] / b2,
                "coulomb_0": float(bc[0]),
                "coulomb_quarter": float(bc[1]),
                "coulomb_half": float(bc[2]),
                "ms_per_step": ms,
            }
        )
        print(
            f"grid {n}x{n}: beta_lw {g['least_work']:.4f} beta_ls {g['limit_surface']:.4f} {ms:.3f} ms/step"
        )
    return rows


def speed_study(speeds: list[float]) -> dict[str, Any]:
    betas = grid_betas(BASE)
    out: dict[str, Any] = {"speeds": speeds, "pushes": {}}
    for push in (straight_push(), curved_push(betas["limit_surface"])):
        refs = references(push, betas)
        rows = []
        for v in speeds:
            run = run_push(push, v, BASE)
            err = push_errors(push, run, refs)
            rows.append(
                {
                    "speed": v,
                    "errors": err,
                    "wall": run["wall"],
                    "sim_time": run["sim_time"],
                    "detached": run["detached"],
                }
            )
            print(
                f"{push.name} v={v:5.2f}: pos err/L  lw {err['beta_least_work']['pos']:.4f}  "
                f"ls {err['beta_limit_surface']['pos']:.4f}  coulomb {err['coulomb']['pos']:.4f}  "
                f"({run['wall']:.1f} s for {run['sim_time']:.1f} s)"
            )
            if v == speeds[0]:
                slow_run = run
        thresholds = {name: crossing_speed(speeds, [r["errors"][name]["pos"] for r in rows]) for name in refs}
        best_beta, best_err = fit_constant_beta(push, slow_run)
        print(f"{push.name}: best constant beta at {speeds[0]} m/s: {best_beta:.4f} ({100 * best_err:.2f}%)")
        s_dense = np.linspace(0.0, push.length, 400)
        out["pushes"][push.name] = {
            "push": push.__dict__,
            "rows": rows,
            "thresholds": thresholds,
            "best_beta": best_beta,
            "best_beta_error": best_err,
            "slow_path": slow_run["states"][:, :2].tolist(),
            "ref_paths": {k: sol(s_dense).T[:, :2].tolist() for k, sol in refs.items()},
        }
    out["betas"] = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in betas.items()}
    return out


CONVERGENCE: list[tuple[str, dict[str, Any]]] = [
    ("default: dt 1 ms, tc 4 ms, 7x7, elliptic, sprung", {}),
    ("dt 2 ms (tc 8 ms)", {"timestep": 2e-3, "contact_timeconst": 8e-3}),
    ("dt 1 ms (tc 8 ms)", {"timestep": 1e-3, "contact_timeconst": 8e-3}),
    ("dt 0.5 ms (tc 8 ms)", {"timestep": 5e-4, "contact_timeconst": 8e-3}),
    ("dt 0.25 ms (tc 8 ms)", {"timestep": 2.5e-4, "contact_timeconst": 8e-3}),
    ("dt 0.5 ms (tc 2 ms)", {"timestep": 5e-4, "contact_timeconst": 2e-3}),
    ("tc 16 ms", {"contact_timeconst": 1.6e-2}),
    ("grid 5x5", {"grid": 5}),
    ("grid 9x9", {"grid": 9}),
    ("grid 11x11", {"grid": 11}),
    ("noslip 20 iterations", {"noslip_iterations": 20}),
    ("impratio 1", {"impratio": 1.0}),
    ("tolerance 1e-10", {"tolerance": 1e-10}),
    ("mocap pusher", {"pusher": "mocap"}),
    ("box height x2", {"height": 0.04}),
    ("pyramidal cone", {"cone": "pyramidal"}),
    ("rigid supports (no legs)", {"support": "rigid"}),
]


def convergence_study(speeds: list[float], quick: bool) -> list[dict[str, Any]]:
    configs = CONVERGENCE[:4] + CONVERGENCE[-2:] if quick else CONVERGENCE
    rows = []
    for label, kw in configs:
        st = replace(BASE, **kw)
        betas = grid_betas(st)  # each grid compared with its own betas
        push = curved_push(grid_betas(BASE)["limit_surface"])  # the same motion for all
        refs = references(push, betas)
        row: dict[str, Any] = {"label": label, "settings": kw}
        for v in speeds:
            run = run_push(push, v, st)
            err = push_errors(push, run, refs)
            row[f"v{v}"] = {
                "coulomb": err["coulomb"]["pos"],
                "limit_surface": err["beta_limit_surface"]["pos"],
                "least_work": err["beta_least_work"]["pos"],
                "heading_coulomb": err["coulomb"]["heading"],
                "final_x": float(run["states"][-1, 0]),
                "final_y": float(run["states"][-1, 1]),
                "final_theta": float(run["states"][-1, 2]),
                "ms_per_step": run["wall"] / max(run["steps"], 1) * 1e3,
            }
        rows.append(row)
        print(label, {k: round(v["coulomb"], 5) for k, v in row.items() if k.startswith("v")})
    return rows


# --------------------------------------------------------------------------------------
# scenarios: open and closed loop
# --------------------------------------------------------------------------------------


#: Random polygon scenarios of ``bench.faces_bench`` (its seed 0) that the study runs too.
RANDOM_POLYGONS = 8

#: The planner's wall-clock budget of each scenario [s]: far beyond what any plan here
#: takes alone, so that no plan depends on the load of the study's parallel runs.
PLAN_BUDGET = 600.0


def _scenario_sources(names: list[str] | None) -> list[tuple[str, str]]:
    """``(folder, source)`` of the example and test scenarios (files) and of the random
    polygons (``random-polygon-i``), ``names`` only where given."""
    root = Path(__file__).resolve().parent.parent
    files = sorted((root / "examples" / "scenarios").glob("*.yaml")) + sorted(
        (root / "tests" / "scenarios").glob("*.yaml")
    )
    out = [(f.parent.parent.name + "/" + f.parent.name, str(f)) for f in files]
    out += [("bench/faces_bench", f"random-polygon-{i}") for i in range(RANDOM_POLYGONS)]
    return [(folder, src) for folder, src in out if not names or _stem(src) in names]


def _stem(source: str) -> str:
    return Path(source).stem if source.endswith(".yaml") else source


def _load(source: str) -> Any:
    from flatpush import load_scenario

    if source.endswith(".yaml"):
        return load_scenario(source)
    from bench.faces_bench import random_polygon_scenarios

    i = int(source.rsplit("-", 1)[1])
    return random_polygon_scenarios(i + 1)[i]


def _default_run(job: tuple[str, str, str, bool]) -> dict[str, Any]:
    """One scenario and controller, planned and run as ``flatpush execute --sim mujoco`` does."""
    from flatpush import PlannerOptions
    from flatpush.execution import execute, judge
    from flatpush.execution.setup import plan_for_execution, quasi_static_speed, quasi_static_time_scale

    folder, source, ctrl, want_gif = job
    name = _stem(source)
    row: dict[str, Any] = {"scenario": name, "folder": folder, "controller": ctrl}
    try:
        scenario = _load(source)
    except Exception as exc:  # the invalid example
        return {**row, "status": f"not a valid scenario ({str(exc).split(': ', 1)[-1]})"}
    cap = quasi_static_speed(min(scenario.slider.width, scenario.slider.length))
    p = plan_for_execution(scenario, max_speed=cap, options=PlannerOptions(time_limit=PLAN_BUDGET))
    if not p.success:
        return {**row, "status": f"no plan: {p.status}"}
    sim = MujocoSimulator(scenario)
    t0 = time.perf_counter()
    run = execute(p, ctrl, sim, time_scale=quasi_static_time_scale(p))
    wall = time.perf_counter() - t0
    verdict = judge(run, scenario.goal, scenario.slider.width, scenario.slider.length)
    m = run.metrics
    row.update(
        status="ok",
        verdict=verdict.status,
        reason=verdict.reason,
        speed_cap=min(cap, scenario.pusher.limits.max_speed),
        contact_margin=p.scenario.margins.contact,
        T=p.T,
        segments=p.extent if p.segments else "push 0",
        replans=sum(s["kind"] == "replan" for s in run.segments),
        length=p.path_length,
        duration=m.duration,
        final_position_error=verdict.position_error,
        final_heading_error=verdict.heading_error or 0.0,
        goal_tolerance=verdict.position_tolerance,
        max_deviation=m.max_deviation,
        contact_losses=m.contact_losses,
        obstacle_contacts=sim.obstacle_contacts(),
        obstacle_contact_geoms=sorted({g for _, g in sim.obstacle_contact_log()}),
        min_clearance=m.min_clearance,
        min_planned_clearance=m.min_planned_clearance,
        solve_time=run.report.get("solve_time"),
        recoveries=len(run.report.get("recoveries", [])),
        wall=wall,
        path=run.slider[::10, :2].tolist(),
        planned=run.planned.poses[::10, :2].tolist(),
        obstacles=[o.tolist() for o in scenario.obstacles],
    )
    if want_gif:
        from flatpush.execution.mujoco_render import render_gif

        speedup = max(1.0, p.T / 20.0)  # about 20 s of video
        gif = RESULTS / "mujoco_run.gif"
        rendered = render_gif(sim, gif, fps=5.0, speedup=speedup, size=(480, 360))
        row["gif"] = {
            "path": rendered.path.name,
            "backend": rendered.backend,
            "frames": rendered.frames,
            "message": rendered.message,
            "scenario": name,
        }
    print(
        f"{name:24s} {ctrl:9s} {verdict.status:12s} T {p.T:7.1f} s run {m.duration:7.1f} s "
        f"final {verdict.position_error:.4f} m obstacle contacts {row['obstacle_contacts']} wall {wall:.0f} s",
        flush=True,
    )
    return row


def scenario_study(
    controllers: list[str], names: list[str] | None, jobs: int, gif: bool
) -> list[dict[str, Any]]:
    """Every example and test scenario that plans, in MuJoCo, as ``flatpush execute --sim
    mujoco`` runs it: planned with the execution margins and the quasi-static speed cap,
    run at time scale 1 by the default controller, and on the examples by every one of
    ``controllers``."""
    import multiprocessing as mp

    # the default controller on every scenario, the others on the examples
    tasks = [
        (folder, src, c, gif and c == "mpc" and _stem(src) == GIF_SCENARIO)
        for folder, src in _scenario_sources(names)
        for c in (controllers if folder.startswith("examples") else ["mpc"])
    ]
    if jobs > 1:
        with mp.get_context("fork").Pool(jobs) as pool:
            rows = pool.map(_default_run, tasks, chunksize=1)
    else:
        rows = [_default_run(t) for t in tasks]
    # a scenario that does not plan is one row, not one per controller
    seen: set[str] = set()
    out = []
    for r in rows:
        if r["status"] != "ok":
            if r["scenario"] in seen:
                continue
            seen.add(r["scenario"])
        out.append(r)
    return out


# --------------------------------------------------------------------------------------
# output
# --------------------------------------------------------------------------------------


def _fmt_speed(v: float | None, vmax: float) -> str:
    if v is None:
        return f"> {vmax:g} (never above 2%)"
    if v == 0.0:
        return "none (above 2% at every speed)"
    return f"{v:.2f}"


def write_markdown(res: dict[str, Any], path: Path) -> None:
    L: list[str] = []
    b1, b2 = beta_uniform(1.0, 1.0), beta_limit_surface(1.0, 1.0)
    L.append("## MuJoCo physics validation (`python -m bench.mujoco_study`)\n")
    L.append(res.get("measured", measured_by("python -m bench.mujoco_study")) + "\n")
    L.append(
        f"Slider a = b = 1 m, r = 0.2 m, mass {BASE.mass} kg, floor friction mu = {BASE.floor_friction}, "
        f"{BASE.grid}x{BASE.grid} sprung supports, dt = {BASE.timestep * 1e3:g} ms, elliptic cones, "
        f"MuJoCo {res['mujoco_version']}. Study time {res['wall_total']:.0f} s.\n"
    )
    sp = res["speed"]
    vmax = max(sp["speeds"])
    L.append("### Summary\n")
    for name, d in sp["pushes"].items():
        slow = d["rows"][0]
        e = slow["errors"]
        th = d["thresholds"]
        quasi = [r for r in d["rows"] if r["errors"]["coulomb"]["pos"] <= THRESHOLD]
        ls_better = sum(
            r["errors"]["beta_limit_surface"]["pos"] < r["errors"]["beta_least_work"]["pos"] for r in quasi
        )
        L.append(
            f"* **{name} push**: MuJoCo stays within 2% of path length of the exact Coulomb model of its grid "
            f"below {_fmt_speed(th['coulomb'], vmax)} m/s ({100 * e['coulomb']['pos']:.2f}% at {slow['speed']:g} m/s). "
            f"Eq. (dk) with a constant beta misses by {100 * e['beta_limit_surface']['pos']:.1f}% (limit-surface beta) and "
            f"{100 * e['beta_least_work']['pos']:.1f}% (least-work beta) at {slow['speed']:g} m/s: a model-form error "
            f"that no speed removes. The limit-surface beta fits better at {ls_better} of the {len(quasi)} speeds "
            f"in the quasi-static range; the best constant beta is {d['best_beta']:.3f} m."
        )
    L.append("")
    L.append("### Support grid\n")
    L.append(
        f"Continuum (uniform pressure): beta_1 = {b1:.4f}, beta_2 = {b2:.4f}. "
        "`coulomb(c)` is the exact quasi-static beta of the point supports for a push at offset c.\n"
    )
    L.append(
        "| grid | beta least-work | / beta_1 | beta limit-surface | / beta_2 | coulomb(0) | coulomb(a/4) | coulomb(a/2) | ms / step |"
    )
    L.append("|---|---|---|---|---|---|---|---|---|")
    for r in res["grid"]:
        L.append(
            f"| {r['grid']}x{r['grid']} | {r['beta_least_work']:.4f} | {r['ratio_least_work']:.4f} | "
            f"{r['beta_limit_surface']:.4f} | {r['ratio_limit_surface']:.4f} | {r['coulomb_0']:.4f} | "
            f"{r['coulomb_quarter']:.4f} | {r['coulomb_half']:.4f} | {r['ms_per_step']:.3f} |"
        )
    for name, d in sp["pushes"].items():
        push = d["push"]
        L.append(f"\n### Quasi-static check: {name} push\n")
        L.append(
            f"c0 = {push['c0']:.3f} m, pusher curvature {push['kappa_p']:.4f} 1/m, pusher path {push['length']:.3f} m. "
            "Largest centroid distance over the run / path length, and largest heading difference [rad].\n"
        )
        L.append(
            "| v_p [m/s] | vs dk, beta least-work | vs dk, beta limit-surface | vs exact Coulomb | heading: lw / ls / Coulomb | max abs(c): MuJoCo / Coulomb | detached samples | wall [s] |"
        )
        L.append("|---|---|---|---|---|---|---|---|")
        for r in d["rows"]:
            e = r["errors"]
            L.append(
                f"| {r['speed']:g} | {100 * e['beta_least_work']['pos']:.2f}% | {100 * e['beta_limit_surface']['pos']:.2f}% | "
                f"{100 * e['coulomb']['pos']:.2f}% | {e['beta_least_work']['heading']:.3f} / "
                f"{e['beta_limit_surface']['heading']:.3f} / {e['coulomb']['heading']:.3f} | "
                f"{e['mujoco']['max_c']:.3f} / {e['coulomb']['max_c']:.3f} | {r['detached']} | {r['wall']:.1f} |"
            )
        th = d["thresholds"]
        L.append(
            f"\nSpeed below which the error stays within 2% of path length: dk least-work "
            f"{_fmt_speed(th['beta_least_work'], vmax)}, dk limit-surface {_fmt_speed(th['beta_limit_surface'], vmax)}, "
            f"exact Coulomb {_fmt_speed(th['coulomb'], vmax)} m/s. Best constant beta for MuJoCo's "
            f"slowest run: {d['best_beta']:.4f} m ({100 * d['best_beta_error']:.2f}% of path length).\n"
        )
    L.append("\n### Convergence (curved push)\n")
    conv = res["convergence"]
    keys = [k for k in conv[0] if k.startswith("v")]
    head = " | ".join(f"{k[1:]} m/s: vs Coulomb / vs dk ls / final theta" for k in keys)
    L.append(f"| settings | {head} | ms / step |")
    L.append("|---|" + "---|" * len(keys) + "---|")
    for r in conv:
        cells = " | ".join(
            f"{100 * r[k]['coulomb']:.3f}% / {100 * r[k]['limit_surface']:.2f}% / {r[k]['final_theta']:.4f}"
            for k in keys
        )
        L.append(f"| {r['label']} | {cells} | {r[keys[0]]['ms_per_step']:.3f} |")
    if res.get("scenarios"):
        rows = res["scenarios"]
        ok = [r for r in rows if r["status"] == "ok"]
        L.append("\n### Scenarios as `flatpush execute --sim mujoco` runs them\n")
        if "scenarios_measured" in res:
            L.append(res["scenarios_measured"] + "\n")
        L.append(
            "Every example scenario and every test scenario, face switching included, and the first "
            f"{RANDOM_POLYGONS} random polygons of `bench/faces_bench.py`: planned with the default "
            "execution margins (45 % of |c| <= a/2 and 20 % of every pusher limit kept for feedback; "
            "where no plan keeps that contact margin, 20 % or 10 %, as `flatpush execute` plans) "
            "and the pusher's speed capped at the quasi-static speed for the slider's smaller side, "
            f"within a planning budget of {PLAN_BUDGET:g} s (so that no plan depends on the machine's "
            "load), executed by `flatpush.execution.execute`, segment by segment, at the time scale "
            "that keeps every push quasi-static, at 50 Hz, judged as the CLI judges (reached: within 5 % of the "
            "smaller side, and 0.05 rad where the goal gives a heading). T is the margined plan's "
            "duration, 'run' the execution's. Obstacle contacts are MuJoCo's (physics substeps with a "
            "slider or pusher contact on an obstacle geom); the least clearance is the signed distance "
            "of the slider's outline and the pusher's disk to the obstacles at the recorded poses "
            "(shapely), and along the plan. Solve times: the receding-horizon controller's QP per "
            "control period, set-up included, median / 95th percentile / largest, with other runs "
            "sharing the machine's two cores.\n"
        )
        gifs = [r["gif"] for r in rows if "gif" in r]
        if gifs:
            g = gifs[0]
            L.append(
                f"Rendered run: `{g['path']}` ({g['scenario']}, mpc, {g['frames']} frames, backend "
                f"{g['backend']}: {g['message']}).\n"
            )
        for ctrl in CONTROLLERS:
            mine = [r for r in ok if r["controller"] == ctrl]
            if not mine:
                continue
            reached = sum(r["verdict"] == "reached" for r in mine)
            clean = sum(r["obstacle_contacts"] == 0 for r in mine)
            fast = sum(r["duration"] <= 1.5 * r["T"] for r in mine)
            L.append(
                f"* **{ctrl}**: reached {reached}/{len(mine)}, no obstacle contact {clean}/{len(mine)}, "
                f"run <= 1.5 T {fast}/{len(mine)}."
            )
        L.append("")
        L.append(
            "| scenario | controller | status | speed cap [m/s] | contact margin | T [s] | run / T | "
            "final pos err [m] (tol.) | "
            "final heading err [rad] | max dev [m] | contact losses | recoveries | obstacle contacts | "
            "least clearance: run / plan [mm] | solve [ms] | wall [s] |"
        )
        L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            if r["status"] != "ok":
                L.append(f"| {r['scenario']} | - | {r['status']} | | | | | | | | | | | | | |")
                continue
            clear = "-"
            if r.get("min_clearance") is not None and r.get("min_planned_clearance") is not None:
                clear = f"{1e3 * r['min_clearance']:.1f} / {1e3 * r['min_planned_clearance']:.1f}"
            oc = str(r["obstacle_contacts"])
            if r.get("obstacle_contact_geoms"):
                oc += f" ({', '.join(r['obstacle_contact_geoms'])})"
            st = r.get("solve_time")
            solve = (
                "-" if not st else f"{1e3 * st['median']:.1f} / {1e3 * st['p95']:.1f} / {1e3 * st['max']:.0f}"
            )
            margin = r.get("contact_margin")
            L.append(
                f"| {r['scenario']} | {r['controller']} | {r['verdict']} | {r['speed_cap']:.3g} | "
                f"{'-' if margin is None else f'{100 * margin:g} %'} | {r['T']:.1f} | "
                f"{r['duration'] / r['T']:.2f} | {r['final_position_error']:.4f} ({r['goal_tolerance']:.3g}) | "
                f"{r['final_heading_error']:.3f} | {r['max_deviation']:.3f} | {r['contact_losses']} | "
                f"{r['recoveries']} | {oc} | {clear} | {solve} | {r['wall']:.0f} |"
            )
    path.write_text("\n".join(L) + "\n")


def plot(res: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 9))
    sp = res["speed"]
    speeds = sp["speeds"]
    labels = {
        "beta_least_work": "eq. (dk), grid beta least-work",
        "beta_limit_surface": "eq. (dk), grid beta limit-surface",
        "coulomb": "exact Coulomb beta(c) of the grid",
    }
    for ax, (name, d) in zip(axes[0], sp["pushes"].items(), strict=True):
        for key, lab in labels.items():
            ax.loglog(speeds, [100 * r["errors"][key]["pos"] for r in d["rows"]], "o-", label=lab)
        ax.axhline(100 * THRESHOLD, color="k", ls="--", lw=1, label="2% of path length")
        ax.set_xlabel("pusher speed v_p [m/s]")
        ax.set_ylabel("max centroid error / path length [%]")
        ax.set_title(f"{name} push: MuJoCo vs model")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    b = sp["betas"]
    ax = axes[1, 0]
    ax.plot(b["coulomb_c"], b["coulomb_beta"], color="C2", label="exact Coulomb beta(c), 7x7 grid")
    ax.axhline(b["least_work"], color="C0", ls="--", label=f"grid beta least-work {b['least_work']:.4f}")
    ax.axhline(
        b["limit_surface"], color="C1", ls="--", label=f"grid beta limit-surface {b['limit_surface']:.4f}"
    )
    for name, d in sp["pushes"].items():
        ax.axhline(d["best_beta"], color="0.4", ls=":", lw=1)
        ax.annotate(
            f"best constant beta, {name} push: {d['best_beta']:.3f}",
            (0.005, d["best_beta"]),
            fontsize=7,
            va="bottom",
        )
    ax.set_xlabel("contact offset c [m]")
    ax.set_ylabel("beta [m]")
    ax.set_title("Which beta does Coulomb friction of the grid give?")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax = axes[1, 1]
    d = sp["pushes"]["curved"]
    slow = np.array(d["slow_path"])
    for key, lab in labels.items():
        ref = np.array(d["ref_paths"][key])
        ax.plot(ref[:, 0], ref[:, 1], label=lab)
    ax.plot(slow[:, 0], slow[:, 1], "k:", lw=2, label=f"MuJoCo at {speeds[0]:g} m/s")
    ax.set_aspect("equal")
    ax.set_title("curved push: slider centroid paths")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_scenarios(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    ok = [r for r in rows if r["status"] == "ok"]
    names = list(dict.fromkeys(r["scenario"] for r in ok))
    if not names:
        return
    cols = min(4, len(names))
    n_rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(n_rows, cols, figsize=(5 * cols, 5 * n_rows), squeeze=False)
    for ax in axes.ravel()[len(names) :]:
        ax.set_visible(False)
    for ax, name in zip(axes.ravel(), names, strict=False):
        runs = [r for r in ok if r["scenario"] == name]
        for poly in runs[0]["obstacles"]:
            ax.add_patch(Polygon(poly, closed=True, color="0.6"))
        planned = np.array(runs[0]["planned"])
        ax.plot(planned[:, 0], planned[:, 1], "k--", lw=1, label="plan")
        for r in runs:
            p = np.array(r["path"])
            ax.plot(p[:, 0], p[:, 1], label=f"MuJoCo, {r['controller']}")
        ax.set_aspect("equal")
        ax.set_title(f"{name} (MuJoCo, speed cap {runs[0]['speed_cap']:.3g} m/s)")
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _compact(value: Any) -> Any:
    """Round floats to 8 significant digits and thin long point lists to about 250 rows."""
    if isinstance(value, dict):
        return {k: _compact(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        if len(value) > 400 and all(isinstance(v, list) and len(v) == 2 for v in value[:3]):
            step = math.ceil(len(value) / 250)
            value = [*value[::step], value[-1]]
        return [_compact(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(f"{float(value):.8g}")
    return value


def write_outputs(res: dict[str, Any], out: Path) -> None:
    res = _compact(res)
    (out / "mujoco_study.json").write_text(json.dumps(res, separators=(",", ":")))
    write_markdown(res, out / "mujoco_study.md")
    plot(res, out / "mujoco_quasistatic.png")
    if res.get("scenarios"):
        plot_scenarios(res["scenarios"], out / "mujoco_scenarios.png")


def main() -> None:
    from importlib.metadata import version

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer speeds, grids and settings")
    ap.add_argument("--skip-scenarios", action="store_true")
    ap.add_argument("--scenarios", nargs="*", help="only these example scenarios (file stems)")
    ap.add_argument(
        "--replot", action="store_true", help="rewrite the table and plots from mujoco_study.json"
    )
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--jobs", type=int, default=2, help="processes of the scenario runs")
    ap.add_argument(
        "--only-scenarios",
        action="store_true",
        help="run the scenarios again, keeping the physics sections (and their provenance) of mujoco_study.json",
    )
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    if args.replot:
        write_outputs(json.loads((args.out / "mujoco_study.json").read_text()), args.out)
        return
    start = time.perf_counter()
    res: dict[str, Any]
    if args.only_scenarios:
        res = json.loads((args.out / "mujoco_study.json").read_text())
        if "measured" not in res:  # a record older than the key: its report's line says
            old = (args.out / "mujoco_study.md").read_text().splitlines()
            res["measured"] = next(line for line in old if line.startswith("Measured by"))
        res["scenarios"] = scenario_study(CONTROLLERS, args.scenarios, args.jobs, gif=args.out == RESULTS)
        res["scenarios_measured"] = measured_by("python -m bench.mujoco_study --only-scenarios")
        write_outputs(res, args.out)
        print(f"wrote {args.out / 'mujoco_study.md'} in {time.perf_counter() - start:.0f} s")
        return
    speeds = [0.1, 0.5, 1.5] if args.quick else [0.03, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0]
    grids = [3, 5, 7] if args.quick else [3, 5, 7, 9, 11, 15]
    res = {
        "mujoco_version": version("mujoco"),
        "settings": BASE.__dict__,
        "measured": measured_by("python -m bench.mujoco_study"),
    }
    res["grid"] = grid_study(grids)
    res["speed"] = speed_study(speeds)
    res["convergence"] = convergence_study([0.1, 0.5], args.quick)
    # the quasi-static range for the scenarios: half the smallest speed at which MuJoCo
    # departs from the exact Coulomb model by 2% (the model-form error of eq. (dk) is
    # a separate, speed-independent part that feedback must absorb)
    dyn = [d["thresholds"]["coulomb"] for d in res["speed"]["pushes"].values()]
    dyn_ok = [v for v in dyn if v]
    res["v_scenario"] = 0.5 * min(dyn_ok) if dyn_ok else 0.25
    if not args.skip_scenarios:
        res["scenarios"] = scenario_study(CONTROLLERS, args.scenarios, args.jobs, gif=args.out == RESULTS)
    res["wall_total"] = time.perf_counter() - start
    write_outputs(res, args.out)
    print(f"wrote {args.out / 'mujoco_study.md'} in {res['wall_total']:.0f} s")


if __name__ == "__main__":
    main()
