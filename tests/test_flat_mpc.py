"""The receding-horizon controller on the flat output's B-spline."""

from __future__ import annotations

import numpy as np
import pytest

from flatpush.errors import InvalidInputError
from flatpush.execution import Measurement, Reference, execute, judge
from flatpush.execution.flat_mpc import FlatMPCController
from flatpush.execution.registry import make_controller
from flatpush.execution.setup import execution_scenario
from flatpush.planning import load_scenario, plan


def _on_plan(ref: Reference, t: float) -> Measurement:
    x = ref.states_at_time(t)
    return Measurement(t, x[:3].copy(), x[[4, 5, 6]].copy(), True)


def test_on_the_plan_the_spline_keeps_the_plan(margined_ref: Reference) -> None:
    """Measured on the plan, after the plan's inputs, the spline's correction vanishes: no
    slack, the plan's inputs (from the second control period on: in the first the plan
    leaves rest, and its inputs jump within the period)."""
    ctrl = FlatMPCController(adapt=False)
    ctrl.start(margined_ref, 0.02)
    lim = margined_ref.limits
    for k in range(int((margined_ref.T - 0.1) / 0.02)):  # up to the last period
        t = 0.02 * k
        ctrl.previous = margined_ref.mean_inputs(t - 0.02, t) if k else margined_ref.mean_inputs(t, t + 0.02)
        u = ctrl.command(_on_plan(margined_ref, t))
        if k == 0:
            continue
        planned = margined_ref.mean_inputs(t, t + 0.02)
        assert ctrl.failures == 0 and np.all(ctrl.slack <= 1e-9)
        assert abs(u[0] - planned[0]) <= 0.05 * lim.max_speed
        assert abs(u[1] - planned[1]) <= 0.05 * lim.max_turn_rate


def test_it_brings_the_slider_to_the_goal_within_the_limits() -> None:
    """Under input noise on the U-turn: reached, against the scenario's goal and its
    obstacles, with every command within the limits and their rates."""
    sc = execution_scenario(load_scenario("examples/scenarios/u-turn.yaml"))
    ref = Reference.from_plan(plan(sc).raise_if_failed())
    ctrl = make_controller("flat_mpc")
    run = execute(ref, ctrl, input_noise=0.05, seed=0)
    verdict = judge(run, sc.goal, sc.slider.width, sc.slider.length)
    assert verdict.status == "reached", verdict.reason
    assert run.metrics.obstacle_contacts == 0
    u, lim = run.commands[:-1], ref.limits
    assert np.all(u[:, 0] >= -1e-9) and np.all(u[:, 0] <= lim.max_speed + 1e-9)
    assert np.all(np.abs(u[:, 1]) <= lim.max_turn_rate + 1e-9)
    assert ctrl.report()["qp_failures"] == 0


def test_control_points_are_checked() -> None:
    with pytest.raises(InvalidInputError, match="control_points"):
        FlatMPCController(control_points=3)
