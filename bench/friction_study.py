"""The cost of ignoring friction: frictionless plans executed against a contact with friction.

Run from the repository's root: ``.venv/bin/python -m bench.friction_study [--mujoco]``.

Every example scenario that plans is planned as ``flatpush execute SCENARIO`` plans it
(:func:`flatpush.execution.setup.plan_for_execution`: the default execution margins, a
smaller contact margin where none admits a plan; with ``--mujoco``, the pusher's speed
capped at MuJoCo's quasi-static speed), for the frictionless contact the planner assumes.
Each plan then runs open loop and under the default receding-horizon controller in the
model simulator (:class:`flatpush.execution.ModelSimulator`) whose contact has friction mu
in :data:`FRICTIONS` (:func:`flatpush.friction.friction_rates`; mu = 0 is the plan's own
model), and with ``--mujoco`` in MuJoCo with that friction on the pusher-slider pair (the
default controller only). Each
run is judged as the CLI judges it: reached within 5% of the slider's smaller side and
0.05 rad where the goal gives a heading.

The peer of every friction is the same plan and controller at mu = 0, in the same run.

Writes ``bench/results/friction_study.md`` (revision, machine and date in its first line)
and prints the same table.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from bench.provenance import ROOT, measured_by

EXAMPLES = ROOT / "examples" / "scenarios"
OUT = ROOT / "bench" / "results" / "friction_study.md"
FRICTIONS = (0.0, 0.2, 0.5)
CONTROLLERS = ("open_loop", "mpc")
#: The planner's wall-clock budget [s]: far beyond what any plan here takes, so that no plan
#: depends on the machine's load.
PLAN_BUDGET = 600.0


def _runs(job: tuple[str, bool]) -> list[dict[str, Any]]:
    """Plan one example for execution, then run it at every friction and controller."""
    from flatpush import PlannerOptions, load_scenario
    from flatpush.errors import InvalidInputError
    from flatpush.execution import ModelSimulator, execute, judge
    from flatpush.execution.setup import plan_for_execution, quasi_static_speed, quasi_static_time_scale

    source, mujoco = job
    name = Path(source).stem
    try:
        scenario = load_scenario(source)
    except InvalidInputError:
        return []
    cap = quasi_static_speed(min(scenario.slider.width, scenario.slider.length)) if mujoco else None
    plan = plan_for_execution(scenario, max_speed=cap, options=PlannerOptions(time_limit=PLAN_BUDGET))
    if not plan.success:
        return [{"scenario": name, "status": f"no plan ({plan.status})"}]
    rows = []
    for mu in FRICTIONS:
        for controller in CONTROLLERS if not mujoco else CONTROLLERS[-1:]:
            if mujoco:
                from flatpush.execution.mujoco_sim import MujocoSimulator

                sim: Any = MujocoSimulator(scenario, contact_friction=mu)
                scale = quasi_static_time_scale(plan)
            else:
                sim, scale = ModelSimulator(scenario.body_model(), friction=mu), 1.0
            run = execute(plan, controller, sim, time_scale=scale)
            verdict = judge(run, scenario.goal, scenario.slider.width, scenario.slider.length)
            rows.append(
                {
                    "scenario": name,
                    "status": "ok",
                    "mu": mu,
                    "controller": controller,
                    "verdict": verdict.status,
                    "position_error": verdict.position_error,
                    "heading_error": verdict.heading_error,
                    "contact_losses": run.metrics.contact_losses,
                }
            )
    return rows


def _table(rows: list[dict[str, Any]], simulator: str) -> list[str]:
    controllers = [c for c in CONTROLLERS if any(r.get("controller") == c for r in rows)]
    head = "| example | controller | " + " | ".join(f"mu = {mu:g}" for mu in FRICTIONS) + " |"
    out = [head, "|---|---|" + "---|" * len(FRICTIONS)]
    names = sorted({r["scenario"] for r in rows})
    for name in names:
        mine = [r for r in rows if r["scenario"] == name]
        if mine[0]["status"] != "ok":
            out.append(f"| {name} | {mine[0]['status']} |" + " |" * len(FRICTIONS))
            continue
        for controller in controllers:
            cells = []
            for mu in FRICTIONS:
                (r,) = [x for x in mine if x["mu"] == mu and x["controller"] == controller]
                heading = "" if r["heading_error"] is None else f", {r['heading_error']:.3f} rad"
                cells.append(f"{r['verdict']} ({r['position_error']:.3g} m{heading})")
            out.append(f"| {name} | {controller} | " + " | ".join(cells) + " |")
    reached = {
        (mu, c): sum(
            r.get("mu") == mu and r.get("controller") == c and r["verdict"] == "reached" for r in rows
        )
        for mu in FRICTIONS
        for c in controllers
    }
    planned = len({r["scenario"] for r in rows if r["status"] == "ok"})
    out += ["", f"Reached in {simulator}, of {planned} planned examples:", ""]
    out += ["| controller | " + " | ".join(f"mu = {mu:g}" for mu in FRICTIONS) + " |"]
    out += ["|---|" + "---|" * len(FRICTIONS)]
    for c in controllers:
        out.append(f"| {c} | " + " | ".join(str(reached[(mu, c)]) for mu in FRICTIONS) + " |")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--mujoco", action="store_true", help="run in MuJoCo instead of the model simulator")
    parser.add_argument("--workers", type=int, default=2, help="processes (default: 2)")
    args = parser.parse_args(argv)
    jobs = [(str(p), args.mujoco) for p in sorted(EXAMPLES.glob("*.yaml"))]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = [row for part in pool.map(_runs, jobs) for row in part]
    simulator = "MuJoCo" if args.mujoco else "the model simulator"
    command = "python -m bench.friction_study" + (" --mujoco" if args.mujoco else "")
    text = "\n".join(
        [
            measured_by(command),
            "",
            f"# Frictionless plans against friction at the contact, in {simulator}",
            "",
            "Each cell: the verdict and the final position (and heading) error of the run.",
            "",
            *_table(rows, simulator),
            "",
        ]
    )
    out = OUT if not args.mujoco else OUT.with_name("friction_study_mujoco.md")
    out.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
