"""The receding-horizon controller, the beta estimate and the recovery transit."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from flatpush import SliderPusher
from flatpush.errors import InvalidInputError
from flatpush.execution import (
    BetaEstimator,
    Measurement,
    ModelSimulator,
    MPCController,
    MPCSettings,
    Reference,
    body_coordinates,
    execute,
    judge,
)
from flatpush.execution.recovery import TransitFollower, plan_transit, slider_polygon
from flatpush.execution.setup import DEFAULT_MARGINS, execution_scenario, quasi_static_speed
from flatpush.limits import Limits
from flatpush.planning import default_scenario, load_scenario, plan
from flatpush.scenario import Margins

SQUARE = SliderPusher(1.0, 1.0, 0.2)


def _start_measurement(ref: Reference) -> Measurement:
    x = ref.states[0]
    return Measurement(0.0, x[:3].copy(), x[[4, 5, 6]].copy(), True)


def test_on_the_plan_the_first_solve_keeps_the_plan(margined_ref: Reference) -> None:
    """A warm start on a feasible plan stays feasible: from the plan's own start the QP
    needs no slack and keeps (nearly) the plan's inputs."""
    ctrl = MPCController(adapt=False)
    dt = 0.02
    ctrl.start(margined_ref, dt)
    u = ctrl.command(_start_measurement(margined_ref))
    assert ctrl.failures == 0 and np.all(ctrl.slack <= 1e-9)
    planned = margined_ref.mean_inputs(0.0, ctrl.h)
    lim = margined_ref.limits
    assert abs(u[0] - planned[0]) <= 0.05 * lim.max_speed
    assert abs(u[1] - planned[1]) <= 0.05 * lim.max_turn_rate
    # and it stays so along an exact execution
    run = execute(margined_ref, ctrl, seed=0)
    assert ctrl.failures == 0
    assert run.metrics.max_deviation < 0.01 and run.metrics.final_position_error < 0.01


@pytest.mark.parametrize("seed", [0, 1])
def test_commands_respect_the_limits_under_noise_and_mismatch(margined_ref: Reference, seed: int) -> None:
    true = SliderPusher(1.0, 1.0, 0.2, 1.3 * margined_ref.model.beta)
    ctrl = MPCController()
    run = execute(margined_ref, ctrl, true_model=true, input_noise=0.1, seed=seed)
    lim, u = margined_ref.limits, run.commands[:-1]
    pushing = ~np.isnan(run.contact[:-1])
    assert np.all(np.abs(u[:, 0]) <= lim.max_speed + 1e-9)
    assert np.all(np.abs(u[:, 1]) <= lim.max_turn_rate + 1e-9)
    assert np.all(u[pushing, 0] >= -1e-9)
    assert run.metrics.limit_violations == 0
    verdict = judge(run, default_scenario().goal, 1.0, 1.0)
    assert verdict.status == "reached", verdict.reason
    stats = ctrl.solve_time_stats()
    assert stats["solves"] >= len(run.t) - 1  # one solve per control period


def test_rate_limits_are_kept() -> None:
    sc = execution_scenario(load_scenario("examples/scenarios/accel-limits.yaml"))
    ref = Reference.from_plan(plan(sc).raise_if_failed())
    run = execute(ref, "mpc", input_noise=0.05, seed=2)
    lim, u, dt = ref.limits, run.commands[:-1], 1.0 / 50.0
    assert lim.max_accel is not None and lim.max_angular_accel is not None
    assert np.all(np.abs(np.diff(u[:, 0])) <= lim.max_accel * dt + 1e-9)
    assert np.all(np.abs(np.diff(u[:, 1])) <= lim.max_angular_accel * dt + 1e-9)
    assert judge(run, sc.goal, sc.slider.width, sc.slider.length).status == "reached"


def test_beta_estimate_finds_the_true_slider(margined_ref: Reference) -> None:
    true = SliderPusher(1.0, 1.0, 0.2, 1.25 * margined_ref.model.beta)
    ctrl = MPCController()
    execute(margined_ref, ctrl, true_model=true, seed=0)
    # the plan turns little: the fit weighs the prior too, but has moved about half the way
    assert abs(ctrl.estimator.beta - true.beta) < 0.6 * abs(margined_ref.model.beta - true.beta)


def test_beta_estimator_validation_and_prior() -> None:
    est = BetaEstimator(0.4, 0.5, 1.0)
    assert est.update(0.0, [0.0, 0.0, 0.0], 0.1, True) == 0.4  # one pose: nothing to fit yet
    assert est.update(0.1, [0.0, 0.1, 0.1], 0.1, False) == 0.4  # detached: skipped
    assert est.update(0.2, [0.0, 0.2, 0.0], 0.0, True) == 0.4  # after a detachment: a new start
    assert est.update(0.3, [0.0, 0.3, 0.0], 0.0, True) == pytest.approx(0.4)  # c = 0 says nothing
    est.update(0.4, [0.0, 0.4, 0.1], 0.2, True)
    assert est.beta < 0.4  # turning faster than beta = 0.4 would


def test_beta_estimate_follows_a_response_that_changes_with_the_offset() -> None:
    """A slider whose beta grows with |c| (as Coulomb point supports make it), pushed at
    offsets sweeping the face: the estimate per offset finds it within 3% from a fifth of
    the face out, and within 10% near the foot, where a push turns the slider little and
    the prior weighs more; one constant, fitted to the same pushes, is 25% off there."""

    def true_beta(c: np.ndarray) -> np.ndarray:
        return 0.3 + 0.15 * np.abs(c) / 0.5

    ests = {bands: BetaEstimator(0.38, 0.5, 1.0, bands=bands) for bands in (1, 3)}
    pose = np.zeros(3)
    for k in range(3000):
        c = 0.45 * math.sin(0.01 * k)
        for est in ests.values():
            est.update(0.02 * k, pose, c, True)
        ds = 0.005
        pose = pose + np.array([0.0, ds, c / true_beta(np.array(c)) ** 2 * ds])
    probe = np.array([0.2, 0.3, 0.4])
    np.testing.assert_allclose(ests[3].beta_at(probe), true_beta(probe), rtol=0.03)
    foot = np.array([0.1])
    np.testing.assert_allclose(ests[3].beta_at(foot), true_beta(foot), rtol=0.1)
    assert float(ests[1].beta_at(foot)[0] / true_beta(foot)[0]) > 1.25


def _pusher_clearance(model: SliderPusher, slider_pose, points, obstacles) -> float:
    """Least distance of the pusher's centre to the slider and the obstacles, less its radius."""
    shapes = [slider_polygon(model, slider_pose), *[shapely.Polygon(p) for p in obstacles]]
    return (
        min(float(shapely.distance(shapely.Point(p), s)) for p in points for s in shapes)
        - model.pusher_radius
    )


def test_transit_goes_around_the_slider_and_the_obstacles() -> None:
    pose = np.array([0.0, 0.0, 0.0])
    wall = np.array([[-1.5, -1.2], [1.5, -1.2], [1.5, -1.0], [-1.5, -1.0]])  # under the slider
    start = np.array([0.0, 1.0])  # behind the slider's back face
    tr = plan_transit(SQUARE, pose, start, 0.1, (wall,), gap=0.05)
    assert tr is not None
    assert np.allclose(tr.contact, [0.1, -0.7])
    # the way is free: the disk keeps clear of the slider and the wall all along
    dense = np.vstack(
        [np.linspace(a, b, 50) for a, b in zip(tr.waypoints[:-1], tr.waypoints[1:], strict=True)]
    )
    assert _pusher_clearance(SQUARE, pose, dense[1:], (wall,)) > 0.0
    assert shapely.LineString(tr.waypoints).length == pytest.approx(tr.length)


def test_transit_is_none_where_the_face_is_blocked() -> None:
    wall = np.array([[-1.0, -0.9], [1.0, -0.9], [1.0, -0.6], [-1.0, -0.6]])  # against the face
    assert plan_transit(SQUARE, [0.0, 0.0, 0.0], [0.0, 1.0], 0.0, (wall,)) is None


def test_transit_follower_ends_in_contact_on_the_face() -> None:
    """Driven in the model simulator, the pusher goes round and touches the face at the offset."""
    sim = ModelSimulator(SQUARE)
    pose = np.array([0.0, 0.0, 0.3])
    sim.reset([*pose, 0.0], [1.2, 0.6, 2.0])  # detached, beside and behind the slider
    tr = plan_transit(SQUARE, pose, [1.2, 0.6], -0.2)
    assert tr is not None
    follower = TransitFollower(tr, Limits(1.0, 2.0))
    dt, seen = 0.02, []
    for _ in range(2000):
        if sim.contact() is not None and follower.touching:
            break
        u = follower.command(sim.pusher_pose(), dt)
        sim.step(float(u[0]), float(u[1]), dt)
        seen.append(sim.pusher_pose()[:2])
    assert sim.contact() == pytest.approx(-0.2, abs=0.02)
    # the slider rested until the touch (which pushes it for the rest of one period)
    assert np.allclose(sim.slider_pose(), pose, atol=0.1 * 1.0 * dt)
    assert _pusher_clearance(SQUARE, pose, np.array(seen[:-5]), ()) > -1e-6


def test_mpc_recovers_a_lost_contact() -> None:
    """The pusher starts beside the slider: the controller replans, goes round the slider
    (clear of it and of the wall), and pushes on to the goal."""
    sc = execution_scenario(load_scenario("examples/scenarios/u-turn.yaml"))
    ref = Reference.from_plan(plan(sc).raise_if_failed())

    class Beside(ModelSimulator):
        def reset(self, slider_state, pusher_pose) -> None:
            super().reset(slider_state, [0.6, 0.2, 0.0])  # right of the slider, off its face

    ctrl = MPCController()
    run = execute(ref, ctrl, Beside(ref.model))
    assert ctrl.recoveries and ctrl.recoveries[0]["reason"] == "contact lost"
    assert ctrl.recoveries[0]["replanned"]
    verdict = judge(run, sc.goal, sc.slider.width, sc.slider.length)
    assert verdict.status == "reached", verdict.reason
    assert run.metrics.obstacle_contacts == 0
    # the pusher never overlapped the slider on its way round (in contact it touches the face)
    body = np.array([body_coordinates(s, p[:2]) for s, p in zip(run.slider, run.pusher, strict=True)])
    inside = (np.abs(body[:, 0]) < 0.5 * sc.slider.width + sc.pusher.radius - 1e-6) & (
        np.abs(body[:, 1]) < 0.5 * sc.slider.length + sc.pusher.radius - 1e-6
    )
    corner = np.hypot(
        np.maximum(np.abs(body[:, 0]) - 0.5 * sc.slider.width, 0.0),
        np.maximum(np.abs(body[:, 1]) - 0.5 * sc.slider.length, 0.0),
    )
    assert not np.any(inside & (corner < sc.pusher.radius - 1e-6))


def test_settings_and_setup() -> None:
    with pytest.raises(InvalidInputError, match="steps"):
        MPCSettings(steps=1)
    with pytest.raises(InvalidInputError, match="smoothness: expected a finite number >= 0"):
        MPCSettings(smoothness=-1.0)
    assert quasi_static_speed(1.0) == pytest.approx(0.26)
    sc = default_scenario()
    assert execution_scenario(sc).margins == DEFAULT_MARGINS
    own = sc.with_margins(Margins(0.1, 0.1))
    assert execution_scenario(own).margins == Margins(0.1, 0.1)
    capped = execution_scenario(sc, max_speed=0.2)
    assert capped.pusher.limits.max_speed == 0.2 and capped.raw["pusher"]["max_speed"] == 0.2
    assert math.isclose(
        execution_scenario(sc, max_speed=1e3).pusher.limits.max_speed, sc.pusher.limits.max_speed
    )


def test_plan_for_execution_lowers_a_contact_margin_that_admits_no_plan(monkeypatch) -> None:
    """Where no plan keeps the default contact margin, smaller ones are tried in turn and
    said, and the plan found uses the room that margin frees and no more; margins a user
    gives are kept as given."""
    import flatpush.planning.planner as planner
    from flatpush.execution.setup import FALLBACK_CONTACT_MARGINS, plan_for_execution
    from flatpush.planning.result import Plan

    real, tried = planner.plan, []

    def plan_within(scenario, options=None, progress=None, refine=False):
        tried.append(scenario.margins.contact)
        if scenario.margins.contact > FALLBACK_CONTACT_MARGINS[0]:  # as a pocket too tight to turn in
            return Plan(False, "geometric_failed", "no route keeps the margin", math.inf, scenario)
        with monkeypatch.context() as inner:  # the planner's own calls go to the planner
            inner.setattr(planner, "plan", real)
            return real(scenario, options, progress, refine)

    monkeypatch.setattr(planner, "plan", plan_within)
    said: list[str] = []
    scenario = load_scenario("examples/scenarios/accel-limits.yaml")  # its turns ride |c|
    found = plan_for_execution(scenario, say=said.append)
    assert found.success and tried == [DEFAULT_MARGINS.contact, FALLBACK_CONTACT_MARGINS[0]]
    assert found.scenario.margins == Margins(FALLBACK_CONTACT_MARGINS[0], DEFAULT_MARGINS.limits)
    assert any("planning again with 20%" in line for line in said)
    traj, half = found.raise_if_failed().trajectory, 0.5 * scenario.slider.width
    assert traj is not None
    widest = float(np.max(np.abs(traj.c)))
    assert (
        (1.0 - DEFAULT_MARGINS.contact) * half < widest <= (1.0 - FALLBACK_CONTACT_MARGINS[0]) * half + 1e-6
    )
    tried.clear()
    given = plan_for_execution(default_scenario(), margins=Margins(0.5, 0.2))
    assert not given.success and tried == [0.5]


def test_cli_plan_keeps_the_margins(tmp_path) -> None:
    """`plan --contact-margin --limit-margin`: the saved plan records them and keeps to them."""
    import json

    from flatpush.cli import main
    from flatpush.trajectory import Trajectory

    out = tmp_path / "plan"
    argv = ["plan", "examples/scenarios/slalom.yaml", "-o", str(out), "--no-plots"]
    assert main([*argv, "--contact-margin", "0.3", "--limit-margin", "0.2"]) == 0
    doc = json.loads((out / "plan.json").read_text())
    assert doc["scenario"]["margins"] == {"contact": 0.3, "limits": 0.2}
    sc = load_scenario("examples/scenarios/slalom.yaml")
    traj = Trajectory.from_csv(out / "trajectory.csv")
    assert np.max(np.abs(traj.v_p)) <= 0.8 * sc.pusher.limits.max_speed * (1 + 1e-6)
    assert np.max(np.abs(traj.omega_p)) <= 0.8 * sc.pusher.limits.max_turn_rate * (1 + 1e-6)
    assert np.max(np.abs(traj.c)) <= 0.7 * 0.5 * sc.slider.width * 1.01  # kept on step 1's grid
    assert np.max(np.abs(traj.c)) > 0.6 * 0.5 * sc.slider.width  # the slalom turns as hard as it may
