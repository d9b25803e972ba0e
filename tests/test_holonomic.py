"""A holonomic disk pusher: its flat maps, its scenarios and its plans.

The flat maps are checked against a numeric simulation of the slider pushed by the disk's
velocity; plans are checked against the model (their rows replayed through eq. (dk)), the
obstacles (shapely) and the limits (finite differences of the pusher's positions), not
against the planner's own report.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

import flatpush as fp
from flatpush.cli import main
from flatpush.flatness import INPUT_NAMES, STATE_NAMES, pusher_velocity, states_inputs_from_flat
from flatpush.limits import Limits
from flatpush.model import SliderPusher, dk_rates
from flatpush.replay import replay_error
from flatpush.scenario import parse_scenario

HOLONOMIC = {
    "slider": {"width": 0.3, "length": 0.2},
    "pusher": {"drive": "holonomic", "radius": 0.03, "max_speed": 0.5, "max_accel": 1.0},
    "start": {"x": 0.0, "y": 0.0, "heading": 0.0},
    "goal": {"x": 1.5, "y": 1.2, "heading": 1.0},
    "obstacles": [[[0.5, 0.3], [0.9, 0.3], [0.9, 0.7], [0.5, 0.7]]],
}


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _flat_curve(t: np.ndarray) -> np.ndarray:
    """zeta(t) = (0.4 t + 0.1 sin 1.3 t, 0.3 t + 0.15 cos 0.7 t) and four derivatives, (5, n, 2)."""
    out = np.zeros((5, t.size, 2))
    for k in range(5):
        out[k, :, 0] = 0.1 * 1.3**k * np.sin(1.3 * t + k * math.pi / 2)
        out[k, :, 1] = 0.15 * 0.7**k * np.cos(0.7 * t + k * math.pi / 2)
    out[0, :, 0] += 0.4 * t
    out[0, :, 1] += 0.3 * t
    out[1, :, 0] += 0.4
    out[1, :, 1] += 0.3
    return out


def test_holonomic_flat_maps_against_simulation() -> None:
    model = SliderPusher(0.3, 0.2, 0.03)
    t = np.linspace(0.0, 4.0, 4001)
    states, inputs = states_inputs_from_flat(model, _flat_curve(t))
    v_p, omega_p = inputs[:, INPUT_NAMES.index("v_p")], inputs[:, INPUT_NAMES.index("omega_p")]
    velocity = pusher_velocity(v_p, states[:, STATE_NAMES.index("theta_p")])
    # the disk's velocity is the rate of its flat position
    pusher = states[:, 4:6]
    rate = np.gradient(pusher, t, axis=0, edge_order=2)
    np.testing.assert_allclose(velocity, rate, atol=1e-5)
    # the slider pushed by that velocity (in its own frame: the contact inputs of eq. (dk))
    # follows the flat states, and so does the disk driven by it
    spline = CubicSpline(t, velocity, axis=0)

    def rhs(tt: float, y: np.ndarray) -> list[float]:
        vx, vy = spline(tt)
        th = y[2]
        v_t, v_n = math.cos(th) * vx + math.sin(th) * vy, -math.sin(th) * vx + math.cos(th) * vy
        return [*dk_rates(th, y[3], v_t, v_n, model.beta, model.alpha), vx, vy]

    y0 = np.concatenate([states[0, :4], pusher[0]])
    sim = solve_ivp(rhs, (t[0], t[-1]), y0, t_eval=t, rtol=1e-10, atol=1e-12)
    err = np.abs(sim.y.T - np.column_stack([states[:, :4], pusher]))
    assert np.max(err) < 1e-6, np.max(err, axis=0)
    # the acceleration vector's length: sqrt(vdot_p^2 + (v_p omega_p)^2)
    accel = np.linalg.norm(np.gradient(velocity, t, axis=0, edge_order=2), axis=1)
    formula = np.hypot(np.gradient(v_p, t, edge_order=2), v_p * omega_p)
    np.testing.assert_allclose(accel[2:-2], formula[2:-2], rtol=1e-4, atol=1e-6)


def test_holonomic_scenario_round_trip_and_limits() -> None:
    s = parse_scenario(HOLONOMIC)
    lim = s.pusher.limits
    assert lim.is_holonomic and lim.max_turn_rate == math.inf and lim.max_accel == 1.0
    d = s.to_dict()
    assert d["pusher"] == {"radius": 0.03, "max_speed": 0.5, "drive": "holonomic", "max_accel": 1.0}
    assert parse_scenario(d) == s
    assert Limits.holonomic(0.5, 1.0).scaled(0.5) == Limits.holonomic(0.25, 0.5)
    with pytest.raises(fp.InvalidInputError, match=r"^max_turn_rate: expected none for a holonomic pusher"):
        Limits(0.5, 3.0, drive="holonomic")
    with pytest.raises(
        fp.InvalidInputError, match=r"^max_angular_accel: expected none for a holonomic pusher"
    ):
        Limits(0.5, math.inf, None, 2.0, drive="holonomic")
    # a holonomic pusher's start needs no heading
    started = parse_scenario({**HOLONOMIC, "pusher_start": {"x": 0.0, "y": -0.5}})
    assert started.pusher_start is not None and (started.pusher_start.x, started.pusher_start.y) == (
        0.0,
        -0.5,
    )


@pytest.mark.parametrize(
    ("pusher", "message"),
    [
        ({"max_turn_rate": 3.0}, "pusher.max_turn_rate: expected none for a holonomic pusher"),
        ({"max_angular_accel": 3.0}, "pusher.max_angular_accel: expected none for a holonomic pusher"),
        ({"drive": "tracked"}, "pusher.drive: expected 'unicycle' or 'holonomic', got 'tracked'"),
    ],
)
def test_bad_holonomic_pushers_exit_2(tmp_path: Path, pusher: dict[str, Any], message: str) -> None:
    data = {**HOLONOMIC, "pusher": {**HOLONOMIC["pusher"], **pusher}}  # type: ignore[dict-item]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    code, _, err = _run(["plan", str(path), "-o", str(tmp_path / "out")])
    assert code == 2 and message in err and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def holonomic_plan() -> fp.Plan:
    plan = fp.plan(parse_scenario(HOLONOMIC))
    assert plan.success, plan.message
    return plan


def test_holonomic_plan_against_model_obstacles_and_limits(holonomic_plan: fp.Plan, tmp_path: Path) -> None:
    s, traj = holonomic_plan.scenario, holonomic_plan.trajectory
    assert traj is not None
    model = s.model()
    # the model: every row reaches the next under eq. (dk)
    assert replay_error(model, traj.t, traj.states, traj.inputs).ok
    end = traj.states[-1]
    assert math.hypot(end[0] - 1.5, end[1] - 1.2) < 1e-6 and abs(end[2] - 1.0) < 1e-6
    # the obstacles: slider and disk keep the clearance
    polys = shapely.polygons(model.outline_at(traj.states[:, 0], traj.states[:, 1], traj.states[:, 2]))
    disks = shapely.buffer(shapely.points(traj.states[:, 4:6]), model.pusher_radius, quad_segs=32)
    block = shapely.Polygon(HOLONOMIC["obstacles"][0])  # type: ignore[index]
    assert np.min(shapely.distance(polys, block)) >= s.clearance * (1 - 1e-6)
    assert np.min(shapely.distance(disks, block)) >= s.clearance * (1 - 1e-3)
    # the limits, from the pusher's positions alone: divided differences are averages of
    # the velocity and the acceleration vectors, so they keep the bounds where these do
    t, p = traj.t, traj.states[:, 4:6]
    keep = np.diff(t) > 0.0
    step = np.diff(t)[keep]
    velocity = np.diff(p, axis=0)[keep] / step[:, None]
    assert np.max(np.linalg.norm(velocity, axis=1)) <= 0.5 * (1 + 1e-6)
    mid = 0.5 * (t[1:] + t[:-1])[keep]
    accel = np.diff(velocity, axis=0) / np.diff(mid)[:, None]
    assert np.max(np.linalg.norm(accel, axis=1)) <= 1.0 * (1 + 1e-3)
    # the pusher turns faster than a unicycle of any usual turn rate could
    assert np.max(np.abs(traj.omega_p)) > 5.0
    # the outputs: no heading and no turn rate
    holonomic_plan.save(tmp_path)
    with open(tmp_path / "trajectory.csv", encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    table = np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1)
    for name in ("theta_p", "omega_p"):
        assert np.all(np.isnan(table[:, header.index(name)]))
    assert np.all(np.isfinite(table[:, header.index("v_p")]))


def test_holonomic_plans_are_not_executed(holonomic_plan: fp.Plan) -> None:
    from flatpush.execution import execute

    with pytest.raises(fp.InvalidInputError, match=r"pusher\.drive: expected 'unicycle' for execution"):
        execute(holonomic_plan)
