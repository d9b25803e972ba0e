"""The joint stage, the two step-1 methods, replanning, the time limit and large fields.

Every plan here is checked apart from the planner's own report where it matters: the
geometry with shapely against every obstacle, and the motion against eq. (dk) through the
planner test suite's helpers (tests/test_planner.py checks every default plan, joint stage
included, the same way).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely

import flatpush as fp
from flatpush.flatness import states_inputs_along_path
from flatpush.planning import planner as planner_module
from flatpush.planning.replan import moved_start
from flatpush.planning.result import PlanStatus
from flatpush.planning.verify.checks import least_clearances, obstacle_clearances
from flatpush.scenario import Pose, default_scenario
from flatpush.scenario.fields import clutter_field, random_field

SCENARIOS = Path(__file__).resolve().parent.parent / "examples" / "scenarios"


def _scenario(name: str) -> fp.Scenario:
    if name == "default":
        return default_scenario()
    if name.startswith("random-"):
        n = int(name.split("-")[1])
        return random_field(n, seed=n)
    return fp.load_scenario(SCENARIOS / f"{name}.yaml")


def _min_clearance(plan: fp.Plan, n: int = 4001) -> float:
    """The least distance of the slider's rectangle and the pusher's disk to any obstacle
    along the plan's path, from shapely (independent of the planner)."""
    assert plan.path is not None
    model = plan.scenario.model()
    tau = np.linspace(0.0, 1.0, n)
    states, _ = states_inputs_along_path(model, plan.path.derivatives(tau), np.zeros(n))
    x, y, th = states[:, 0], states[:, 1], states[:, 2]
    a, b = 0.5 * model.width, 0.5 * model.length
    body = np.array([[-a, -b], [a, -b], [a, b], [-a, b]])
    c, s = np.cos(th)[:, None], np.sin(th)[:, None]
    corners = np.stack(
        [x[:, None] + c * body[:, 0] - s * body[:, 1], y[:, None] + s * body[:, 0] + c * body[:, 1]], -1
    )
    sliders, centres = shapely.polygons(corners), shapely.points(states[:, 4:6])
    least = np.inf
    for vertices in plan.scenario.obstacles:
        obstacle = shapely.Polygon(vertices)
        assert not np.any(shapely.intersects(sliders, obstacle))
        least = min(least, float(np.min(shapely.distance(sliders, obstacle))))
        least = min(least, float(np.min(shapely.distance(centres, obstacle))) - model.pusher_radius)
    return least


@pytest.fixture(scope="module")
def two_blocks() -> dict[str, fp.Plan]:
    scenario = _scenario("two-blocks")
    return {
        "two-step": fp.plan(scenario, fp.PlannerOptions(joint=False)),
        "joint": fp.plan(scenario),
    }


def test_the_joint_stage_is_faster_and_stays_clear(two_blocks: dict[str, fp.Plan]) -> None:
    two_step, joint = two_blocks["two-step"], two_blocks["joint"]
    assert two_step.success and joint.success
    assert joint.T < two_step.T
    info = joint.stats["joint"]
    assert info["T_start"] >= joint.T  # the start's rough timing
    assert info["T"] == pytest.approx(joint.T, rel=1e-12)
    assert all(level["n_control"] > 8 for level in info["levels"])  # on finer splines
    scenario = joint.scenario
    assert _min_clearance(joint) >= scenario.clearance - 1e-6 * 1.0
    # the pusher's limits on the trajectory, from the flat maps
    traj = joint.trajectory
    assert traj is not None
    assert np.max(np.abs(traj.v_p)) <= scenario.pusher.limits.max_speed * (1 + 1e-6)
    assert np.max(np.abs(traj.omega_p)) <= scenario.pusher.limits.max_turn_rate * (1 + 1e-6)


def test_a_start_heading_away_from_the_shortest_route_is_pushed_through_another_class() -> None:
    """A start heading that points away from the shortest route, at 1.7 rad/s: the push
    through another class turns far less. The default runs the joint stage on the class of
    the fastest rough timing, not on the shortest path's; ``joint_classes=3`` runs it on
    several and is no slower, up to the local optima of one class. Both plans are checked apart from the planner (shapely
    against the obstacles, the flat maps against the limits)."""
    from bench.peers.check import check_plan
    from bench.sweep import varied_scenario

    scenario, _ = varied_scenario(83)
    default = fp.plan(scenario)
    several = fp.plan(scenario, fp.PlannerOptions(joint_classes=3, joint_nodes_per_cell=2))
    shortest_only = fp.plan(scenario, fp.PlannerOptions(max_candidates=1))
    assert default.success and several.success and shortest_only.success
    for plan in (default, several, shortest_only):
        assert check_plan(plan).ok
        assert _min_clearance(plan) >= scenario.clearance - 1e-6
    assert default.stats["joint"]["candidate"] != 0
    assert default.T < 0.95 * shortest_only.T
    assert len(several.stats["joint_classes"]) > 1
    # the default's class among them, on twice the timing nodes and its finer levels from
    # another start: a local optimum of the same class, within 1%
    assert several.T <= default.T * 1.01


def test_where_the_turn_rate_binds_the_joint_stage_reaches_the_direct_optimum() -> None:
    """An open field, the goal's heading given, a turn rate that binds: the fastest push
    curves wide from the start and turns at the full rate nearly all along, far from the
    shortest path's straight approach and last sharp turn. The default plan comes within 1%
    of the direct transcription's T, in the same run, and is checked apart from the
    planner (shapely against the obstacles, the flat maps against the limits)."""
    from bench.peers.check import check_plan
    from bench.peers.direct import solve_direct
    from bench.sweep import varied_scenario

    scenario, data = varied_scenario(25)
    assert "heading" in data["goal"]
    default = fp.plan(scenario)
    two_step = fp.plan(scenario, fp.PlannerOptions(joint=False))
    direct = solve_direct(scenario)
    assert default.success and two_step.success and direct.success
    assert check_plan(default).ok
    assert default.T <= 1.01 * direct.T
    assert default.T < 0.9 * two_step.T
    traj = default.trajectory
    assert traj is not None
    # the turn rate at its limit over much of the push
    at_limit = np.abs(traj.omega_p) >= 0.99 * scenario.pusher.limits.max_turn_rate
    assert np.mean(at_limit) > 0.5


def test_the_shortest_step1_path_is_not_pushed_where_another_class_is_faster() -> None:
    """On tabletop, SCP fails on the shortest route and IPOPT's step 1 then solves it, a
    shorter path than SCP's on the other side of the book, yet slower to push (it arrives
    face on at the corner with a sharper turn). The joint stage runs on the faster class."""
    from bench.peers.check import check_plan

    scenario = fp.load_scenario(SCENARIOS / "tabletop.yaml")
    default = fp.plan(scenario)
    shortest_only = fp.plan(scenario, fp.PlannerOptions(max_candidates=1))
    assert default.success and shortest_only.success
    lengths = {(c["candidate"], c["method"]): c["length"] for c in default.stats["geometric_candidates"]}
    assert lengths[(0, "ipopt")] < lengths[(1, "scp")]  # the shortest path is candidate 0's
    assert default.stats["joint"]["candidate"] == 1
    assert default.T < 0.9 * shortest_only.T
    for plan in (default, shortest_only):
        assert check_plan(plan).ok
        assert _min_clearance(plan) >= scenario.clearance - 1e-6


@pytest.mark.parametrize("name", ["joint_classes", "joint_nodes_per_cell"])
def test_joint_options_below_one_are_refused_by_name(name: str) -> None:
    options: dict[str, Any] = {name: 0}
    with pytest.raises(fp.InvalidInputError, match=f"PlannerOptions.{name}"):
        fp.PlannerOptions(**options)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "tol"),
    [
        ("two-blocks", 1e-3),
        ("default", 1e-3),
        ("random-8", 1e-3),
        ("slalom", 2.5e-3),
        ("accel-limits", 2.5e-3),
    ],
)
def test_both_step1_methods_give_verified_plans_of_close_durations(name: str, tol: float) -> None:
    """IPOPT's step 1 and the sequential convex programs' reach the same joint optimum to
    0.1% where their step-1 paths lie in one basin; on slalom and accel-limits their
    step-1 optima differ (discretised clearances have many local optima) and so do the
    joint optima, by up to 0.25%."""
    scenario = _scenario(name)
    scp = fp.plan(scenario)
    ipopt = fp.plan(scenario, fp.PlannerOptions(method="ipopt"))
    assert scp.success and ipopt.success
    assert scp.T == pytest.approx(ipopt.T, rel=tol)


@pytest.mark.parametrize("name", ["two-blocks", "random-4", "random-8"])
def test_the_joint_stage_s_qp_optimum_is_ipopt_s(name: str, rows_replayed: Any) -> None:
    """The joint stage's sequential sparse QPs and IPOPT, started from its plan on the
    same spline (``refine_levels=0``), reach the same duration within 1e-4; both plans
    stay clear of the obstacles (shapely) and replay their motion under eq. (dk)."""
    scenario = _scenario(name)
    joint = fp.plan(scenario, fp.PlannerOptions(time_limit=1e6))
    ipopt = fp.plan(scenario, fp.PlannerOptions(refine_levels=0, time_limit=1e6), refine=True)
    assert joint.success and ipopt.success
    assert ipopt.stats["refine"]["T_start"] == joint.T  # IPOPT starts from the joint plan
    assert ipopt.T == pytest.approx(joint.T, rel=1e-4)
    for plan in (joint, ipopt):
        assert _min_clearance(plan) >= scenario.clearance - 1e-6
        assert plan.trajectory is not None
        model, traj = scenario.model(), plan.trajectory
        xy, theta = rows_replayed(model, traj, np.arange(0, traj.t.size - 1, 7))
        assert xy <= 1e-4 * max(model.width, model.length) and theta <= 1e-3


def test_a_replan_from_a_moved_start_is_verified_and_no_slower_than_a_cold_plan() -> None:
    scenario = default_scenario()
    first = fp.plan(scenario)
    rng = np.random.default_rng(3)
    for _ in range(3):
        angle, dist = rng.uniform(0.0, 2.0 * np.pi), rng.uniform(0.01, 0.05) * first.path_length
        start = (scenario.start.x + dist * np.cos(angle), scenario.start.y + dist * np.sin(angle))
        again = fp.replan(first, start)
        assert again.success and again.stats["replan"]["mode"] == "warm"
        assert again.path is not None
        np.testing.assert_allclose(again.path(0.0), start, atol=1e-9)
        assert again.verification is not None and again.verification.ok
        assert _min_clearance(again) >= scenario.clearance - 1e-6
        cold = fp.plan(moved_start(scenario, Pose(*start)))
        assert again.T <= cold.T * (1 + 1e-3)


def test_replan_rejects_what_it_cannot_start_from() -> None:
    scenario = default_scenario()
    failed = fp.Plan(False, PlanStatus.NO_ROUTE, "none", float("inf"), scenario)
    with pytest.raises(fp.InvalidInputError, match=r"^previous: expected a successful Plan"):
        fp.replan(failed, (0.0, 0.0))
    first = fp.plan(scenario, fp.PlannerOptions(joint=False))
    with pytest.raises(fp.InvalidInputError, match=r"^start: expected a Pose or \(x, y\[, heading\]\)"):
        fp.replan(first, (1.0,))
    with pytest.raises(fp.InvalidInputError, match=r"^start\[1\]: expected a finite number"):
        fp.replan(first, (1.0, float("nan")))


def test_a_time_limit_that_runs_out_reports_it() -> None:
    plan = fp.plan(_scenario("two-blocks"), fp.PlannerOptions(time_limit=1e-6))
    assert not plan.success and plan.status == "time_limit"
    assert "time limit of 1e-06 s ran out" in plan.message


def test_a_time_limit_that_cuts_the_joint_stage_keeps_the_verified_two_step_plan(
    monkeypatch: pytest.MonkeyPatch, planner_clock: Any
) -> None:
    """The planner's clock stands still until the joint stage starts, then jumps past the
    time limit: the joint stage stops at once, and the verified two-step plan comes back,
    on any machine."""
    scenario = _scenario("two-blocks")
    two_step = fp.plan(scenario, fp.PlannerOptions(joint=False))
    real = planner_module.solve_joint

    def past_the_limit(*args: Any, **kwargs: Any) -> Any:
        planner_clock.t += 1e6
        return real(*args, **kwargs)

    monkeypatch.setattr(planner_module, "solve_joint", past_the_limit)
    cut = fp.plan(scenario, fp.PlannerOptions(time_limit=60.0))
    assert planner_clock.t >= 1e6  # the joint stage started
    assert cut.success and cut.verification is not None and cut.verification.ok
    assert cut.T == pytest.approx(two_step.T, rel=1e-9)
    assert cut.stats["joint"]["levels"][0]["status"] == "time_limit"


def test_least_clearances_are_the_minima_of_every_pose_overlaps_included() -> None:
    model = fp.SliderPusher(1.0, 0.6, 0.2)
    obstacles = [
        np.array([[2.0, -1.0], [3.0, -1.0], [3.0, 1.0], [2.0, 1.0]]),
        np.array([[-4, 3], [-3, 3], [-3.5, 4.0]]),
    ]
    x = np.linspace(0.0, 2.6, 60)  # the last poses run into the first obstacle
    poses = np.column_stack([x, np.zeros_like(x), np.full_like(x, -np.pi / 2)])
    pusher = model.pusher_position(np.column_stack([poses, np.zeros_like(x)]))
    d_slider, d_pusher = obstacle_clearances(model, obstacles, poses, pusher)
    slider, slider_at, pushed, pushed_at = least_clearances(model, obstacles, poses, pusher)
    np.testing.assert_allclose(slider, d_slider.min(axis=1), rtol=1e-12)
    np.testing.assert_allclose(pushed, d_pusher.min(axis=1), rtol=1e-12)
    assert slider[0] < 0.0  # an overlap, measured by its depth
    np.testing.assert_array_equal(d_slider[np.arange(2), slider_at], slider)
    np.testing.assert_array_equal(d_pusher[np.arange(2), pushed_at], pushed)


@pytest.mark.slow
def test_a_field_of_300_small_obstacles_plans_clear_of_every_one() -> None:
    scenario = clutter_field(300, seed=1)
    plan = fp.plan(scenario)
    assert plan.success, plan.message
    assert _min_clearance(plan) >= scenario.clearance - 1e-6 * 0.3
    assert plan.stats["joint"]["T"] <= plan.stats["joint"]["T_start"]


def test_a_plan_is_bit_identical_in_a_fresh_process_and_after_other_plans() -> None:
    """Nothing the planner keeps between calls (imported modules, cached geometry) changes
    a plan: two-blocks planned after other plans here equals, bit for bit, the plan of a
    fresh interpreter."""
    script = (
        "import sys, flatpush as fp\n"
        "p = fp.plan(fp.load_scenario(sys.argv[1]))\n"
        "print(p.T.hex(), *(v.hex() for v in p.path.control_points.ravel()))\n"
    )
    name = str(SCENARIOS / "two-blocks.yaml")
    fresh = subprocess.run([sys.executable, "-c", script, name], capture_output=True, text=True, check=True)
    fp.plan(default_scenario())
    fp.replan(fp.plan(_scenario("random-4")), (0.05, 0.02))
    here = fp.plan(fp.load_scenario(name))
    assert here.path is not None
    assert fresh.stdout.split() == [here.T.hex(), *(v.hex() for v in here.path.control_points.ravel())]
