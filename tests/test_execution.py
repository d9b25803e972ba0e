"""Execution of plans: the model simulator, the controllers, the loop, the metrics and the CLI."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flatpush import SliderPusher
from flatpush.cli import main
from flatpush.errors import InvalidInputError
from flatpush.execution import (
    CONTROLLER_NAMES,
    FlatnessController,
    FlatnessGains,
    HybridController,
    LQRWeights,
    Measurement,
    ModelSimulator,
    PushSimulator,
    Reference,
    TVLQRController,
    body_coordinates,
    execute,
    make_controller,
)
from flatpush.execution.controllers import _jacobians
from flatpush.execution.metrics import count_contact_losses, execution_metrics
from flatpush.execution.reference import ScaledTimeLaw, load_plan_dir
from flatpush.limits import Limits
from flatpush.paths import example_path
from flatpush.planning import Plan, default_scenario, plan
from flatpush.timing import trapezoidal_speed
from flatpush.trajectory import trajectory_from_path

SQUARE = SliderPusher(1.0, 1.0, 0.2)


@pytest.fixture(scope="module")
def default_plan() -> Plan:
    """The built-in scenario's plan, made once for the module (about a second)."""
    return plan(default_scenario()).raise_if_failed()


@pytest.fixture(scope="module")
def default_ref(default_plan: Plan) -> Reference:
    return Reference.from_plan(default_plan)


@pytest.fixture(scope="module")
def ellipse_ref() -> Reference:
    """The paper's ellipse zeta_1 with a trapezoidal speed, and limits with accelerations."""
    path = example_path(1)
    limits = Limits(1.6, 2.2, max_accel=1.2, max_angular_accel=3.2)  # 15 % above the plan
    return Reference(SQUARE, path, trapezoidal_speed(path, 24.0), limits, n_table=1201)


# -- the simulator ------------------------------------------------------------------------


def test_model_simulator_follows_the_pusher_driven_model() -> None:
    sim = ModelSimulator(SQUARE)
    assert isinstance(sim, PushSimulator)
    state = np.array([0.3, -0.2, 0.4, 0.1])
    pusher = np.append(SQUARE.pusher_position(state), 0.55)
    sim.reset(state, pusher)
    sim.step(0.4, 0.2, 0.5)
    ref = ModelSimulator(SQUARE, rtol=1e-12, atol=1e-14)
    ref.reset(state, pusher)
    for _ in range(50):
        ref.step(0.4, 0.2, 0.01)
    assert_allclose(sim.slider_pose(), ref.slider_pose(), atol=1e-7)
    assert sim.contact() == pytest.approx(ref.contact(), abs=1e-7)
    # the pusher stays on the face, at body (c, -alpha)
    q = body_coordinates(sim.slider_pose(), sim.pusher_pose()[:2])
    assert_allclose(q, [float(sim.contact() or 0.0), -SQUARE.alpha], atol=1e-12)
    # and the rate agrees with SliderPusher.pusher_driven_dynamics (one formula, two paths)
    x = np.array([*sim.slider_pose(), sim.contact(), sim.pusher_pose()[2]])
    rate = SQUARE.pusher_driven_dynamics(x, [0.4, 0.2])
    sim2 = ModelSimulator(SQUARE, rtol=1e-12, atol=1e-14)
    sim2.reset(x[:4], np.append(SQUARE.pusher_position(x[:4]), x[4]))
    sim2.step(0.4, 0.2, 1e-6)
    assert_allclose((sim2.slider_pose() - x[:3]) / 1e-6, rate[:3], rtol=1e-5, atol=1e-9)


def test_model_simulator_detaches_and_reattaches() -> None:
    sim = ModelSimulator(SQUARE)
    sim.reset([0.0, 0.0, 0.0, 0.0], [0.0, -0.7, 0.0])
    sim.step(0.5, 0.0, 1.0)
    assert sim.contact() == 0.0
    sim.step(-0.1, 0.0, 1.0)  # backs away: v_n < 0, the slider stops
    assert sim.contact() is None and sim.contact_losses == 1
    assert_allclose(sim.slider_pose(), [0.0, 0.5, 0.0], atol=1e-12)
    assert_allclose(sim.pusher_pose()[:2], [0.0, -0.3], atol=1e-9)
    sim.step(0.2, 0.0, 1.0)  # comes back after 0.5 s and pushes for the rest
    assert sim.contact() == pytest.approx(0.0)
    assert_allclose(sim.slider_pose(), [0.0, 0.6, 0.0], atol=1e-9)
    # without re-contact it stays detached
    lone = ModelSimulator(SQUARE, reattach=False)
    lone.reset([0.0, 0.0, 0.0, 0.0], [0.0, -0.7, 0.0])
    lone.step(-0.1, 0.0, 0.5)
    lone.step(0.5, 0.0, 1.0)
    assert lone.contact() is None
    assert_allclose(lone.slider_pose(), [0.0, 0.0, 0.0], atol=1e-12)


def test_model_simulator_loses_contact_at_the_corner() -> None:
    sim = ModelSimulator(SQUARE)
    sim.reset([0.0, 0.0, 0.0, 0.0], [0.0, -0.7, 0.0])
    for _ in range(40):  # the pusher heads to the slider's right: c grows to a/2
        sim.step(0.5, 0.0, 0.1) if sim.contact() is None else sim.step(0.5, -0.6, 0.1)
    assert sim.contact() is None and sim.contact_losses >= 1


def test_simulator_validation() -> None:
    sim = ModelSimulator(SQUARE)
    with pytest.raises(InvalidInputError, match=r"slider_state: expected shape \(4,\)"):
        sim.reset([0.0, 0.0, 0.0], [0.0, -0.7, 0.0])
    with pytest.raises(InvalidInputError, match=r"pusher_pose: expected shape \(3,\)"):
        sim.reset([0.0, 0.0, 0.0, 0.0], [0.0, -0.7])
    with pytest.raises(InvalidInputError, match="dt: expected a finite number > 0"):
        sim.step(0.1, 0.0, 0.0)
    with pytest.raises(InvalidInputError, match="model: expected a SliderPusher"):
        ModelSimulator("square")  # type: ignore[arg-type]


# -- the reference -------------------------------------------------------------------------


def test_reference_matches_the_trajectory(ellipse_ref: Reference) -> None:
    traj = trajectory_from_path(SQUARE, ellipse_ref.path, ellipse_ref.time_law, n=201)
    assert_allclose(ellipse_ref.states_at_time(traj.t), traj.states, atol=1e-4)
    assert_allclose(ellipse_ref.inputs_at_time(traj.t), traj.inputs, atol=1e-3)
    tau, dist = ellipse_ref.project(traj.states[50, :2] + [0.0, 0.03])
    assert dist < 0.03 and abs(tau - traj.tau[50]) < 0.1  # type: ignore[index]
    assert_allclose(ellipse_ref.deviation(traj.states[:, :2]), 0.0, atol=1e-4)


def test_retimed_reference_scales_the_inputs(ellipse_ref: Reference) -> None:
    slow = ellipse_ref.retimed(0.8)
    assert slow is ellipse_ref.retimed(0.8)  # kept for the controllers' caches
    assert slow.T == pytest.approx(ellipse_ref.T / 0.8)
    t = np.linspace(0.0, ellipse_ref.T, 7)
    assert_allclose(slow.inputs_at_time(t / 0.8), 0.8 * ellipse_ref.inputs_at_time(t), atol=1e-9)
    assert_allclose(slow.states_at_time(t / 0.8), ellipse_ref.states_at_time(t), atol=1e-12)
    with pytest.raises(InvalidInputError, match=r"time_scale: expected a number in \(0, 1\]"):
        ellipse_ref.retimed(1.5)
    with pytest.raises(InvalidInputError, match="time_scale: expected a finite number > 0"):
        ScaledTimeLaw(ellipse_ref.time_law, 0.0)


def test_plan_round_trip_through_plan_json(default_plan: Plan, default_ref: Reference, tmp_path) -> None:
    default_plan.save(tmp_path)
    ref, scenario = load_plan_dir(tmp_path)
    assert scenario == default_plan.scenario
    assert ref.T == pytest.approx(default_ref.T, rel=1e-12)
    assert_allclose(ref.states, default_ref.states, atol=1e-9)
    with pytest.raises(InvalidInputError, match="not found"):
        Reference.from_plan_dir(tmp_path / "nowhere")


# -- controllers ---------------------------------------------------------------------------


def test_jacobians_agree_with_finite_differences() -> None:
    x = np.array([0.2, -0.1, 0.3, 0.12, 0.5])
    u = np.array([0.7, -0.4])
    a, b = (np.asarray(m) for m in _jacobians(SQUARE.beta, SQUARE.alpha)(x, u))
    h = 1e-6
    num_a = np.column_stack(
        [
            (SQUARE.pusher_driven_dynamics(x + h * e, u) - SQUARE.pusher_driven_dynamics(x - h * e, u))
            / (2 * h)
            for e in np.eye(5)
        ]
    )
    num_b = np.column_stack(
        [
            (SQUARE.pusher_driven_dynamics(x, u + h * e) - SQUARE.pusher_driven_dynamics(x, u - h * e))
            / (2 * h)
            for e in np.eye(2)
        ]
    )
    assert_allclose(a, num_a, atol=1e-8)
    assert_allclose(b, num_b, atol=1e-8)


def test_input_limits_saturate_and_count() -> None:
    lim = Limits(2.0, 1.0, max_accel=1.0, max_angular_accel=2.0)
    assert lim.saturate([-1.0, 0.5]).tolist() == [0.0, 0.5]  # never pulls
    assert lim.saturate([-1.0, 0.5], allow_reverse=True).tolist() == [-1.0, 0.5]
    assert_allclose(lim.saturate([2.0, 1.0], previous=[1.0, 0.0], dt=0.1), [1.1, 0.2])
    cmds = np.array([[0.0, 0.0], [0.05, 0.1], [0.5, 0.1], [2.5, 0.0]])
    assert lim.violations(cmds, 0.1) == 2  # a jump of v_p, then the speed bound
    assert lim.violations([[-0.1, 0.0]], 0.1, pushing=[True]) == 1
    with pytest.raises(InvalidInputError, match="max_speed: expected a finite number > 0"):
        Limits(0.0, 1.0)


def test_make_controller_lists_the_names() -> None:
    assert set(CONTROLLER_NAMES) == {"mpc", "open_loop", "flatness", "tvlqr", "hybrid", "flat_mpc"}
    assert make_controller("tvlqr").name == "tvlqr"
    with pytest.raises(
        InvalidInputError,
        match="controller: expected one of mpc, open_loop, flatness, tvlqr, hybrid, flat_mpc, got 'pid'",
    ):
        make_controller("pid")
    with pytest.raises(InvalidInputError, match=r"step_fraction: expected a number in \(0, 1\]"):
        FlatnessGains(step_fraction=2.0)
    with pytest.raises(InvalidInputError, match="position: expected a finite number > 0"):
        LQRWeights(position=-1.0)


@pytest.mark.parametrize("controller", ["flatness", "tvlqr", "hybrid", "mpc"])
def test_closed_loop_beats_open_loop_under_noise(default_ref: Reference, controller: str) -> None:
    """The paper's Example 1 noise (sigma 0.05 on the inputs): feedback by a wide margin."""
    for seed in range(2):
        kw: dict[str, Any] = {"input_noise": 0.05, "seed": seed, "time_scale": 0.8}
        open_loop = execute(default_ref, "open_loop", **kw).metrics
        closed = execute(default_ref, controller, **kw).metrics
        assert open_loop.final_position_error > 1.0  # open loop drifts: pushing is unstable
        assert closed.final_position_error < 0.02 * open_loop.final_position_error
        assert closed.final_position_error < 0.05
        assert closed.max_deviation < 0.2 * open_loop.max_deviation
        assert closed.progress > 0.999 and closed.limit_violations == 0


def test_closed_loop_beats_open_loop_under_mismatch(default_ref: Reference) -> None:
    true = SliderPusher(1.0, 1.0, 0.2, "limit_surface")  # planned with beta_1
    kw: dict[str, Any] = {"input_noise": 0.05, "seed": 3, "time_scale": 0.8, "true_model": true}
    open_loop = execute(default_ref, "open_loop", **kw).metrics
    closed = execute(default_ref, "flatness", **kw).metrics
    assert closed.final_position_error < 0.02 * open_loop.final_position_error


@pytest.mark.parametrize(
    ("controller", "seed"),
    [("open_loop", 0), ("flatness", 0), ("flatness", 1), ("tvlqr", 0), ("mpc", 0), ("mpc", 1)],
)
def test_commands_stay_within_the_limits(ellipse_ref: Reference, controller: str, seed: int) -> None:
    """Heavy noise and a 25 % heavier slider: every command within speed, turn and rate limits."""
    true = SliderPusher(1.0, 1.0, 0.2, 1.25 * SQUARE.beta)
    run = execute(
        ellipse_ref,
        controller,
        true_model=true,
        rate=20.0,
        input_noise=0.15,
        measurement_noise=(0.005, 0.01),
        seed=seed,
        time_scale=1.0,  # no margin: the commands saturate
    )
    lim, dt = ellipse_ref.limits, 1.0 / 20.0
    u = run.commands[:-1]
    pushing = ~np.isnan(run.contact[:-1])
    eps = 1e-9
    assert np.all(np.abs(u[:, 0]) <= lim.max_speed + eps)
    assert np.all(np.abs(u[:, 1]) <= lim.max_turn_rate + eps)
    assert np.all(u[pushing, 0] >= -eps)  # never pulls while in contact
    assert np.all(np.abs(np.diff(u[:, 0])) <= lim.max_accel * dt + eps)  # type: ignore[operator]
    assert np.all(np.abs(np.diff(u[:, 1])) <= lim.max_angular_accel * dt + eps)  # type: ignore[operator]
    assert run.metrics.limit_violations == 0


def test_flatness_controller_retimes_instead_of_saturating(default_ref: Reference) -> None:
    """On the time-optimal plan as planned, the flatness controller slows down and keeps the path."""
    ctrl = FlatnessController()
    run = execute(default_ref, ctrl, input_noise=0.05, seed=0)
    assert min(ctrl.clock_rates) < 0.9  # it re-timed somewhere
    assert run.metrics.max_deviation < 0.3 and run.metrics.progress > 0.999
    assert run.metrics.contact_losses == 0


def test_hybrid_hands_over_when_tvlqr_loses_the_plan(default_ref: Reference) -> None:
    """A slider 40 % heavier to turn than planned: TV-LQR drifts, the path follower takes over
    (at the time scale 0.8 the hybrid is designed for)."""
    true = SliderPusher(1.0, 1.0, 0.2, 1.4 * default_ref.model.beta)
    ctrl = HybridController()
    run = execute(default_ref, ctrl, true_model=true, input_noise=0.05, seed=0, time_scale=0.8)
    assert ctrl.switched_at is not None and 0.0 < ctrl.switched_at < default_ref.T / 0.8
    alone = execute(default_ref, "tvlqr", true_model=true, input_noise=0.05, seed=0, time_scale=0.8)
    assert run.metrics.max_deviation < 0.8 * alone.metrics.max_deviation
    calm = HybridController()
    execute(default_ref, calm, input_noise=0.05, seed=0, time_scale=0.8)
    assert calm.switched_at is None  # no mismatch: TV-LQR all the way


def test_hybrid_hands_over_before_a_narrow_passage() -> None:
    """An error of a third of the clearance ahead hands over near an obstacle, not in the open."""
    path = example_path(1)
    law = trapezoidal_speed(path, 20.0)
    limits = Limits(2, 2)
    open_ref = Reference(SQUARE, path, law, limits, n_table=801)
    # a block a little outside the slider's sweep, beyond the ellipse's rightmost point
    x_far = float(np.max(open_ref.states[:, 0])) + 0.75
    block = np.array([[x_far, -1.0], [x_far + 1.0, -1.0], [x_far + 1.0, 1.0], [x_far, 1.0]])
    tight_ref = Reference(SQUARE, path, law, limits, n_table=801, obstacles=[block])
    assert np.isinf(open_ref.clearance).all()
    least = float(tight_ref.clearance.min())
    assert 0.0 < least < 0.1  # so that a third of it is within the position tolerance
    t = np.linspace(0.0, law.T, 4001)
    t_near = float(t[np.argmin(np.abs(law.tau(t) - tight_ref.tau[np.argmin(tight_ref.clearance)]))])
    for ref, expected in ((open_ref, False), (tight_ref, True)):
        ctrl = HybridController()
        ctrl.start(ref, 0.02)
        x_ref = ref.states_at_time(t_near)
        pose = x_ref[:3] + np.array([least / 3.0, 0.0, 0.0])
        assert ctrl._should_switch(Measurement(t_near, pose, x_ref[[4, 5, 6]], True)) is expected


def test_tvlqr_design_is_reused(default_ref: Reference) -> None:
    ctrl = TVLQRController()
    execute(default_ref, ctrl, seed=0)
    gains = ctrl.gains
    execute(default_ref, ctrl, seed=1)
    assert ctrl.gains is gains


# -- the loop and the metrics --------------------------------------------------------------


def test_open_loop_replays_the_plan(ellipse_ref: Reference) -> None:
    run = execute(ellipse_ref, "open_loop", rate=25.0, time_scale=1.0)
    assert run.t[-1] == pytest.approx(ellipse_ref.T, abs=0.04)
    assert run.as_array().shape == (run.t.size, 16)
    t = run.t[:-1]
    mean = np.array([ellipse_ref.mean_inputs(tk, tk + 0.04) for tk in t[::40]])
    assert_allclose(run.commands[:-1:40], mean, atol=1e-12)
    # without noise the early part follows the plan; pushing is unstable, so not the end
    early = t < 4.0
    dev = ellipse_ref.deviation(run.slider[:-1][early, :2])
    assert dev.max() < 0.01


def test_same_seed_same_noise_for_every_controller(default_ref: Reference) -> None:
    a = execute(default_ref, "open_loop", input_noise=0.05, seed=7)
    b = execute(default_ref, "tvlqr", input_noise=0.05, seed=7)
    n = min(a.t.size, b.t.size) - 1
    assert_allclose((a.applied - a.commands)[:n], (b.applied - b.commands)[:n])


def test_metrics() -> None:
    assert count_contact_losses([0.0, np.nan, np.nan, 0.1, np.nan]) == 2
    assert count_contact_losses([np.nan, 0.0]) == 1
    path = example_path(1)
    ref = Reference(SQUARE, path, trapezoidal_speed(path, 20.0), Limits(2, 2), n_table=401)
    t = np.linspace(0, ref.T, 50)
    poses = ref.states_at_time(t)[:, :3]
    m = execution_metrics(ref, t, poses, contact_losses=0, limit_violations=0)
    assert m.final_position_error < 1e-9 and m.max_deviation < 1e-9 and m.progress == pytest.approx(1.0)
    shifted = poses + np.array([0.1, 0.0, 0.2])
    m = execution_metrics(ref, t, shifted, contact_losses=1, limit_violations=0)
    assert m.final_position_error == pytest.approx(0.1) and m.final_heading_error == pytest.approx(0.2)
    assert 0.0 < m.max_deviation <= 0.1 + 1e-9
    with pytest.raises(
        InvalidInputError, match="slider_poses: expected an array whose last axis has length 3"
    ):
        execution_metrics(ref, t, poses[:, :2], contact_losses=0, limit_violations=0)


def test_metrics_check_the_obstacles_geometrically() -> None:
    """Slider and pusher at their true poses against the obstacles, checked with shapely here."""
    import shapely

    from flatpush.geometry import slider_outline

    path = example_path(1)
    law = trapezoidal_speed(path, 20.0)
    inner = np.array([[-0.3, -0.3], [0.3, -0.3], [0.3, 0.3], [-0.3, 0.3]])  # inside the ellipse
    ref = Reference(SQUARE, path, law, Limits(2, 2), n_table=401, obstacles=[inner])
    t = np.linspace(0, ref.T, 60)
    states = ref.states_at_time(t)
    m = execution_metrics(
        ref, t, states[:, :3], contact_losses=0, limit_violations=0, pusher_positions=states[:, 4:6]
    )
    assert m.obstacle_contacts == 0 and m.min_clearance > 0.0
    assert m.min_clearance >= m.min_planned_clearance - 1e-9
    # slide every pose half way to the centre: some rectangles now overlap the block
    moved = states[:, :3] * np.array([0.5, 0.5, 1.0])
    m = execution_metrics(
        ref, t, moved, contact_losses=0, limit_violations=0, pusher_positions=states[:, 4:6]
    )
    block = shapely.Polygon(inner)
    rects = shapely.polygons(slider_outline(moved[:, 0], moved[:, 1], moved[:, 2], 1.0, 1.0))
    disks = shapely.buffer(shapely.points(states[:, 4:6]), 0.2, quad_segs=64)
    hits = shapely.intersects(rects, block) | shapely.intersects(disks, block)
    assert m.obstacle_contacts == int(np.count_nonzero(hits)) > 0
    assert m.min_clearance < 0.0


def test_execute_validation(ellipse_ref: Reference) -> None:
    with pytest.raises(InvalidInputError, match=r"input_noise: expected a finite number >= 0, got -0\.1"):
        execute(ellipse_ref, "open_loop", input_noise=-0.1)
    with pytest.raises(InvalidInputError, match="rate: expected a finite number > 0"):
        execute(ellipse_ref, "open_loop", rate=0.0)
    with pytest.raises(InvalidInputError, match="measurement_noise: expected"):
        execute(ellipse_ref, "open_loop", measurement_noise=(0.1,))
    with pytest.raises(InvalidInputError, match="seed: expected an integer >= 0"):
        execute(ellipse_ref, "open_loop", seed=-1)
    with pytest.raises(
        InvalidInputError,
        match="controller: expected one of mpc, open_loop, flatness, tvlqr, hybrid, flat_mpc",
    ):
        execute(ellipse_ref, "pid")
    with pytest.raises(InvalidInputError, match="plan: expected a Plan or a Reference"):
        execute("plan", "open_loop")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="simulator: expected a PushSimulator"):
        execute(ellipse_ref, "open_loop", object())  # type: ignore[arg-type]


# -- the command line ----------------------------------------------------------------------


def test_cli_execute_from_a_saved_plan(default_plan: Plan, tmp_path, capsys) -> None:
    plan_dir = tmp_path / "plan"
    plan_dir.mkdir()
    default_plan.save(plan_dir)
    out = tmp_path / "run"
    code = main(["execute", "--plan", str(plan_dir), "-o", str(out), "--noise", "0.05", "--seed", "2"])
    assert code == 0
    doc = json.loads((out / "execution.json").read_text())
    assert doc["controller"] == "mpc" and doc["settings"]["seed"] == 2
    assert doc["settings"]["time_scale"] == 1.0
    for key in (
        "final_position_error",
        "rms_deviation",
        "max_deviation",
        "contact_losses",
        "limit_violations",
        "obstacle_contacts",
        "min_clearance",
    ):
        assert key in doc and key in doc["open_loop"]
    assert doc["obstacle_contacts"] == 0 and doc["min_clearance"] > 0.0
    assert doc["final_position_error"] < doc["open_loop"]["final_position_error"]
    header = (out / "execution.csv").read_text().splitlines()[0].split(",")
    assert header[:7] == ["t", "x_s_meas", "y_s_meas", "theta_s_meas", "v_p_cmd", "omega_p_cmd", "c"]
    assert (out / "execution.png").stat().st_size > 10_000
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--controller", "pid"], r"argument --controller: invalid choice: 'pid' \(choose from 'mpc', "),
        (["--noise", "-1"], "argument --noise: expected a finite number >= 0, got '-1'"),
        (["--noise", "nan"], "argument --noise: expected a finite number >= 0, got 'nan'"),
        (["--rate", "0"], "argument --rate: expected a finite number of Hz > 0, got '0'"),
        (["--time-scale", "2"], r"argument --time-scale: expected a number in \(0, 1\], got '2'"),
        (["--seed", "-1"], "argument --seed: expected an integer >= 0, got '-1'"),
        (["--goal-tolerance", "0"], "argument --goal-tolerance: expected a finite number > 0, got '0'"),
        (
            ["--contact-margin", "0.95"],
            r"argument --contact-margin: expected a share in \[0, 0.9\], got '0.95'",
        ),
        (["--limit-margin", "-0.1"], r"argument --limit-margin: expected a share in \[0, 0.9\], got '-0.1'"),
        (
            ["--true-beta", "heavy"],
            "argument --true-beta: expected 'uniform', 'limit_surface' or a finite number > 0, got 'heavy'",
        ),
        (["--true-beta", "-2"], "argument --true-beta: expected 'uniform', 'limit_surface'"),
    ],
)
def test_cli_execute_invalid_input(argv: list[str], message: str, tmp_path, capsys) -> None:
    """argparse refuses a bad flag before anything is read: exit 2, the flag and the
    expected value named after the usage line, nothing written."""
    code = main(["execute", "examples/scenarios/two-blocks.yaml", "-o", str(tmp_path / "x"), *argv])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: flatpush execute") and "\nerror: " in err
    assert __import__("re").search(message, err) and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_cli_execute_needs_a_scenario_or_a_plan(tmp_path, capsys) -> None:
    assert main(["execute", "-o", str(tmp_path)]) == 2
    assert "SCENARIO: expected a scenario file or --plan DIR" in capsys.readouterr().err


def test_cli_execute_checks_the_plan_against_the_scenario(default_plan: Plan, tmp_path, capsys) -> None:
    default_plan.save(tmp_path)
    argv = [
        "execute",
        "examples/scenarios/two-blocks.yaml",
        "--plan",
        str(tmp_path),
        "-o",
        str(tmp_path / "o"),
    ]
    assert main(argv) == 2
    assert "was made for another scenario" in capsys.readouterr().err


def test_cli_execute_without_mujoco(default_plan: Plan, tmp_path, capsys, monkeypatch) -> None:
    import builtins

    real_import = builtins.__import__

    def no_mujoco(name: str, *args: object, **kwargs: object) -> object:
        if name.endswith("mujoco_sim"):
            raise ImportError("mujoco_sim is not installed")
        return real_import(name, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(builtins, "__import__", no_mujoco)
    default_plan.save(tmp_path)
    code = main(["execute", "--plan", str(tmp_path), "-o", str(tmp_path / "out"), "--sim", "mujoco"])
    assert code == 1
    err = capsys.readouterr().err
    assert "MuJoCo backend is not available" in err and "pip install 'flatpush[mujoco]'" in err


def test_wrap_of_headings_in_measurements() -> None:
    assert math.isclose(float(body_coordinates([0.0, 0.0, math.pi], [0.0, 1.0])[1]), -1.0, abs_tol=1e-12)
