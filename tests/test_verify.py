"""The verification's geometry between its samples, and the margins a repair solves with."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shapely

from flatpush.flatness import states_inputs_along_path
from flatpush.limits import Limits
from flatpush.paths import BSplinePath
from flatpush.planning.obstacles import Obstacles
from flatpush.planning.options import PlannerOptions
from flatpush.planning.path.problem import GeometricOptions
from flatpush.planning.planner import plan
from flatpush.planning.routes.guesses import step1_problem
from flatpush.planning.verify.checks import Check, geometry_checks, obstacle_clearances
from flatpush.planning.verify.timed import TimedOutcome, repair_margins, time_and_verify
from flatpush.scenario import Pose, PusherSpec, Scenario, SliderSpec, default_scenario


def _straight_push(obstacle: np.ndarray) -> tuple[Scenario, BSplinePath]:
    """A 0.4 m square pushed 4 m along y = 0, past ``obstacle``, 0.05 m of clearance."""
    scenario = Scenario(
        SliderSpec(0.4, 0.4),
        PusherSpec(0.05, Limits(1.0, 1.0)),
        Pose(0.0, 0.0),
        Pose(4.0, 0.0),
        obstacles=(obstacle,),
        clearance=0.05,
    )
    path = BSplinePath.from_waypoints(np.column_stack([np.linspace(0.0, 4.0, 9), np.zeros(9)]))
    return scenario, path


def test_a_clearance_dip_between_the_samples_is_found() -> None:
    """A spike reaches up to 0.23 m below the path, 0.03 m from the slider's side, half way
    between two of five path samples. At the samples themselves the slider is far from its
    tip; the check finds the dip, to within a millimetre of a dense sampling's least
    clearance, and fails."""
    spike = np.array([[1.4, -1.0], [1.6, -1.0], [1.5, -0.23]])
    scenario, path = _straight_push(spike)
    model = scenario.model()
    tau = np.linspace(0.0, 1.0, 5)  # the slider's centre at x = 0, 1, 2, 3, 4
    dense = np.linspace(0.0, 1.0, 20001)
    states, _ = states_inputs_along_path(model, path.derivatives(dense), np.zeros_like(dense))
    d_slider, _ = obstacle_clearances(model, [spike], states[:, :3], states[:, 4:6])
    truth = float(np.min(d_slider))
    assert truth < scenario.clearance
    at_samples, _ = obstacle_clearances(model, [spike], states[::5000, :3], states[::5000, 4:6])
    assert np.min(at_samples) > scenario.clearance  # the samples alone would pass it
    check = next(
        c for c in geometry_checks(model, scenario, path, tau) if c.name == "obstacle 0: slider clearance"
    )
    assert not check.ok
    assert abs(check.worst - truth) <= 1e-3
    # where the tip lies under the slider's side
    assert abs(float(path(np.array([check.at]))[0, 0]) - 1.5) <= 0.2 + 1e-9


def test_a_path_clear_between_its_samples_passes() -> None:
    """The same push past a low block, 0.1 m below the slider's side: every check passes,
    and the least clearance is the block's true distance (shapely)."""
    block = np.array([[1.0, -1.0], [2.0, -1.0], [2.0, -0.3], [1.0, -0.3]])
    scenario, path = _straight_push(block)
    checks = {c.name: c for c in geometry_checks(scenario.model(), scenario, path, np.linspace(0.0, 1.0, 5))}
    assert checks["obstacle 0: slider clearance"].ok
    side = shapely.box(0.0, -0.2, 4.0, 0.2)
    np.testing.assert_allclose(
        checks["obstacle 0: slider clearance"].worst, side.distance(shapely.Polygon(block)), atol=1e-9
    )


def _miss(name: str, worst: float, limit: float, kind: str) -> Check:
    return Check(name, worst, limit, kind, False, 0.0)


def test_repairs_grow_the_contact_margin_first_then_the_clearance_margin() -> None:
    scenario, _ = _straight_push(np.array([[1.0, -1.0], [2.0, -1.0], [2.0, -0.3]]))
    model = scenario.model()
    options = GeometricOptions()
    contact = _miss("contact |c|", 0.21, 0.2, "max")
    clearance = _miss("obstacle 0: slider clearance", 0.04, 0.05, "min")
    # c out of its range: the pusher's position follows from c, so the contact first
    both = repair_margins(options, [clearance, contact], model)
    assert both is not None
    assert both.contact_margin == pytest.approx(options.contact_margin + 0.05 + 0.01, rel=1e-12)
    assert both.clearance_margin == options.clearance_margin
    only = repair_margins(options, [clearance], model)
    assert only is not None
    assert only.contact_margin == options.contact_margin
    assert only.clearance_margin == pytest.approx(
        options.clearance_margin + 2.0 * 0.01 + 1e-3 * 0.4, rel=1e-12
    )
    # a miss that no margin mends: none
    assert repair_margins(options, [_miss("pusher speed |v_p|", 1.1, 1.0, "max")], model) is None


def test_a_contact_peak_between_the_samples_is_found() -> None:
    """A bend between two path samples: c peaks there beyond the half face, while at the
    samples it stays within it (beyond 0.8 of it). The check finds the peak, within 1e-3
    of a dense sampling's, and fails."""
    beta = 0.3
    path = BSplinePath.from_waypoints(np.array([[0, 0], [1, 0], [2, 0], [2.5, 0.2], [3, 0], [4, 0], [5, 0]]))
    dense = np.linspace(0.0, 1.0, 20001)
    c = beta**2 * path.curvature(dense)
    peak = int(np.argmax(np.abs(c)))
    # two samples about the peak, where |c| is 0.9 of the peak's
    below = np.flatnonzero(np.abs(c[:peak]) < 0.9 * abs(c[peak]))[-1]
    above = peak + np.flatnonzero(np.abs(c[peak:]) < 0.9 * abs(c[peak]))[0]
    tau = np.array([0.0, dense[below], dense[above], 1.0])
    half = 0.95 * abs(c[peak])  # beyond 0.9 of the peak at the samples, below it between
    scenario = Scenario(
        SliderSpec(2.0 * half, 0.5, beta=beta), PusherSpec(0.05, Limits(1.0, 1.0)), Pose(0, 0), Pose(5, 0)
    )
    check = next(c for c in geometry_checks(scenario.model(), scenario, path, tau) if c.name == "contact |c|")
    assert not check.ok
    assert abs(check.worst - abs(c[peak])) <= 1e-3 * abs(c[peak])


def test_time_and_verify_says_why_a_path_is_not_timed_or_not_verified() -> None:
    """The default plan's path is timed and verified; with a clearance the path does not
    keep, it is timed but not verified; a path that turns back is not timed."""
    scenario = default_scenario()
    planned = plan(scenario).raise_if_failed()
    model, path = scenario.model(), planned.path
    assert path is not None

    def timed(s: Scenario, p: BSplinePath) -> TimedOutcome:
        obstacles = Obstacles.from_vertices(list(s.obstacles))
        problem = step1_problem(
            s, model, obstacles, p.control_points.shape[0], PlannerOptions(), knots=p.knots
        )
        return time_and_verify(s, model, p, problem, 60)

    good = timed(scenario, path)
    assert good.ok and good.failure is None and good.verified is good.timed and good.timed is not None
    assert good.timed.report.ok and np.isclose(good.timed.T, planned.T, rtol=0.05)

    # the least clearance of the plan's slider and pusher, from shapely, plus a bit
    traj = planned.trajectory
    assert traj is not None
    least = min(
        float(
            np.min(shapely.distance(shapely.polygons(model.outline_at(traj.x_s, traj.y_s, traj.theta_s)), o))
        )
        for o in map(shapely.Polygon, scenario.obstacles)
    )
    crowded = timed(replace(scenario, clearance=least + 0.05), path)
    assert not crowded.ok and crowded.verified is None and crowded.timed is not None
    assert crowded.failure is not None and crowded.failure.startswith("verification failed: ")
    assert crowded.failure == crowded.timed.report.failure and "clearance" in crowded.failure

    ends = path.control_points[[0, -1]]
    points = np.linspace(ends[0], ends[1], path.control_points.shape[0])
    points[points.shape[0] // 2] = ends[0] - 0.5 * (ends[1] - ends[0])  # the path runs back to there
    back = timed(scenario, BSplinePath(path.knots, points, path.degree))
    assert back.timed is None and not back.ok and back.verified is None
    assert back.failure == f"step 2 (timing) failed: {back.timing.message}" and not back.timing.success
