"""One execution loop for every plan: the model simulator on any face, transits, replans.

Every run is checked from its own record (the true poses at each control instant) against
the scenario's goal, apart from the run's verdict.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

import flatpush as fp
from flatpush.execution import ModelSimulator, MPCController, execute, judge
from flatpush.execution.controllers import Measurement
from flatpush.polygon import ConvexPolygon

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
PENTAGON = [[-0.2939, -0.4045], [0.2939, -0.4045], [0.4755, 0.1545], [0.0, 0.5], [-0.4755, 0.1545]]


@pytest.fixture(scope="module")
def half_turn() -> fp.Plan:
    """The pentagon turned by 180 degrees in place: push, transit, push."""
    plan = fp.plan(fp.load_scenario(EXAMPLES / "pentagon-half-turn.yaml"))
    assert plan.success and [s.kind for s in plan.segments] == ["push", "transit", "push"]
    return plan


def _reached(run: Any, scenario: fp.Scenario, share: float = 0.05, heading: float = 0.05) -> bool:
    """From the record alone: the last true pose within the goal's tolerances."""
    end = run.slider[-1]
    near = math.hypot(end[0] - scenario.goal.x, end[1] - scenario.goal.y) <= share * min(
        scenario.slider.width, scenario.slider.length
    )
    return near and abs(math.remainder(end[2] - scenario.goal.heading, 2 * math.pi)) <= heading


# -- the model simulator on every face ---------------------------------------------------


@pytest.mark.parametrize("k", range(5))
def test_a_push_on_any_face_is_the_face_frame_model(k: int) -> None:
    """Pushing face k of the pentagon moves it as the model of face k in its own frame
    (its face 0), started at the turned pose, moves: positions equal, headings ``psi_k`` apart."""
    shape = ConvexPolygon(np.array(PENTAGON))
    r, beta = 0.2, shape.beta_uniform()
    body = fp.SliderPusher.from_outline(shape.vertices, (-0.2939, 0.2939), r, beta)
    face, face_model = shape.face(k), shape.pushed_on(k, r, beta)
    pose, c = np.array([0.3, -0.2, 0.4]), 0.3 * face.c_min + 0.5 * face.c_max
    centre = pose[:2] + np.array(
        [[math.cos(pose[2]), -math.sin(pose[2])], [math.sin(pose[2]), math.cos(pose[2])]]
    ) @ face.pusher_centre(c, r)
    heading = pose[2] + face.psi + 0.3  # pushing obliquely
    sim, ref = ModelSimulator(body), ModelSimulator(face_model)
    sim.reset([*pose, 0.0], [*centre, heading])
    ref.reset([pose[0], pose[1], pose[2] + face.psi, 0.0], [*centre, heading])
    assert sim.contact_face() == k and ref.contact_face() == 0
    for _ in range(10):
        sim.step(0.3, -0.4, 0.05)
        ref.step(0.3, -0.4, 0.05)
    assert sim.contact_face() == k and sim.contact() == pytest.approx(ref.contact(), abs=1e-9)
    assert_allclose(sim.slider_pose()[:2], ref.slider_pose()[:2], atol=1e-9)
    assert sim.slider_pose()[2] + face.psi == pytest.approx(ref.slider_pose()[2], abs=1e-9)
    assert_allclose(sim.pusher_pose(), ref.pusher_pose(), atol=1e-9)


def test_a_free_pusher_touches_the_face_it_reaches_and_passes_beside_the_others() -> None:
    box = fp.SliderPusher(1.0, 1.0, 0.2)
    sim = ModelSimulator(box)
    sim.reset([0.0, 0.0, 0.0, 0.0], [0.8, 0.0, math.pi / 2])  # 0.1 m off face 1, heading -x
    assert sim.contact() is None
    sim.step(0.5, 0.0, 1.0)  # free for 0.2 s, then pushes face 1 for 0.8 s
    assert sim.contact_face() == 1
    assert_allclose(sim.slider_pose(), [-0.4, 0.0, 0.0], atol=1e-9)
    sim.reset([0.0, 0.0, 0.0, 0.0], [0.8, -2.0, 0.0])  # beside the slider, heading +y
    sim.step(1.0, 0.0, 4.0)  # crosses face 0's line beside the face, and face 2's
    assert sim.contact() is None
    assert_allclose(sim.slider_pose(), [0.0, 0.0, 0.0], atol=1e-12)
    assert_allclose(sim.pusher_pose(), [0.8, 2.0, 0.0], atol=1e-9)


# -- plans that switch faces, in the model ---------------------------------------------


def test_a_half_turn_runs_in_the_model_and_reaches_the_goal(half_turn: fp.Plan) -> None:
    run = execute(half_turn)
    assert [s["kind"] for s in run.segments] == ["push", "transit", "push"]
    assert set(np.unique(run.face).tolist()) == {-1, 0, 4}
    assert _reached(run, half_turn.scenario)
    # the slider rests while the pusher is in transit
    transit = run.face == -1
    assert np.ptp(run.slider[transit, :2], axis=0).max() < 1e-9
    scenario = half_turn.scenario
    verdict = judge(run, scenario.goal, scenario.slider.width, scenario.slider.length)
    assert verdict.status == "reached" and run.metrics.obstacle_contacts == 0
    assert run.metrics.planned_duration == pytest.approx(half_turn.T)


@dataclass(eq=False)
class _Quitter(MPCController):
    """The receding-horizon controller, but it gives up the first push it runs halfway."""

    pushes: list[float] = field(default_factory=list)

    def start(self, reference: Any, dt: float) -> None:
        super().start(reference, dt)
        self.pushes.append(reference.T)

    def finished(self, measurement: Measurement) -> bool:
        if len(self.pushes) == 1 and measurement.t >= 0.5 * self.pushes[0]:
            return True
        return super().finished(measurement)


def test_a_push_that_falls_behind_gets_the_rest_planned_again() -> None:
    """The sideways push into the slot, given up halfway: the rest is planned again from
    there (a transit back to the face, and the rest of the push), and the slot reached."""
    into_slot = fp.plan(fp.load_scenario(EXAMPLES / "box-into-slot.yaml"))
    run = execute(into_slot, _Quitter())
    kinds = [s["kind"] for s in run.segments]
    assert kinds[:3] == ["transit", "push", "replan"] and run.segments[2]["status"] == "success"
    assert _reached(run, into_slot.scenario)
    # without the replan, the run ends where the push was given up
    stuck = execute(into_slot, _Quitter(), replan=False)
    assert [s["kind"] for s in stuck.segments] == ["transit", "push"]
    assert not _reached(stuck, into_slot.scenario)


def test_no_way_to_the_next_face_ends_the_run_as_transit_blocked(
    half_turn: fp.Plan, monkeypatch: pytest.MonkeyPatch
) -> None:
    loop = importlib.import_module("flatpush.execution.execute")  # the module, not its function
    monkeypatch.setattr(loop, "transit_motion", lambda *args, **kwargs: None)
    run = execute(half_turn)
    assert run.status == "transit_blocked" and [s["kind"] for s in run.segments] == ["push", "transit"]
    scenario = half_turn.scenario
    verdict = judge(run, scenario.goal, scenario.slider.width, scenario.slider.length)
    assert verdict.status == "transit_blocked" and "no collision-free transit" in verdict.reason


def test_the_path_length_of_a_switching_plan_sums_its_pushes(half_turn: fp.Plan) -> None:
    assert half_turn.trajectory is not None
    lengths = [p.path_length for p in half_turn.pushes]
    assert half_turn.path_length == pytest.approx(sum(lengths)) and all(x > 0 for x in lengths)
    # independently: the slider's travel in the table, transits resting
    steps = np.hypot(*np.diff(half_turn.trajectory.states[:, :2], axis=0).T)
    assert half_turn.path_length == pytest.approx(steps.sum(), rel=1e-3)
