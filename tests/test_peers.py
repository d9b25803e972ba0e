"""The peers of bench/compare.py solve the problem they claim to (correctness only, no timing).

One small scenario: a 1 m slider pushed 8 m along x past a block that the straight line
would clip, on coarse grids. Each peer's solution is checked here directly (shapely, the
limits, ``|c| <= a/2``, an open-loop ``solve_ivp`` rollout), not only by the peers' own checks.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from bench.peers.check import check_plan
from bench.peers.common import candidates
from bench.peers.direct import DirectOptions, DirectResult, check_direct, solve_direct
from bench.peers.slsqp_peer import solve_slsqp
from bench.peers.toppra_peer import solve_toppra
from scipy.integrate import solve_ivp

from flatpush.flatness import states_inputs_along_path
from flatpush.geometry import slider_outline
from flatpush.planning.obstacles import Obstacles
from flatpush.planning.path.problem import GeometricOptions, GeometricProblem
from flatpush.planning.planner import Plan, PlannerOptions, plan
from flatpush.planning.timing.optimal import optimal_timing
from flatpush.scenario import Scenario, parse_scenario

BLOCK = [[3.5, 0.3], [4.5, 0.3], [4.5, 2.0], [3.5, 2.0]]
COARSE = PlannerOptions(n_grid=30, n_timing=200)
TOL = 1e-6


def _scenario(accel: bool = False, block: list[list[float]] = BLOCK) -> Scenario:
    pusher = {"radius": 0.2, "max_speed": 20.0, "max_turn_rate": 5.0}
    if accel:
        pusher.update(max_speed=2.0, max_turn_rate=1.5, max_accel=1.0, max_angular_accel=2.0)
    return parse_scenario(
        {
            "slider": {"width": 1.0, "length": 1.0, "beta": "uniform"},
            "pusher": pusher,
            "start": {"x": 0.0, "y": 0.0},
            "goal": {"x": 8.0, "y": 0.0},
            "clearance": 0.01,
            "obstacles": [block],
        }
    )


def _clearances(sc: Scenario, x: np.ndarray, y: np.ndarray, th: np.ndarray, pusher: np.ndarray) -> tuple:
    model = sc.model()
    block = shapely.Polygon(sc.obstacles[0])
    sliders = shapely.polygons(slider_outline(x, y, th, model.width, model.length))
    disks = shapely.buffer(shapely.points(pusher), model.pusher_radius, quad_segs=64)
    return float(np.min(shapely.distance(sliders, block))), float(np.min(shapely.distance(disks, block)))


@pytest.fixture(scope="module", params=[False, True], ids=["velocity", "accel"])
def direct(request: pytest.FixtureRequest) -> tuple[Scenario, DirectResult]:
    sc = _scenario(accel=request.param)
    # two RK4 steps per interval: with one, the controls replayed open loop drift 1.5 mm here
    return sc, solve_direct(sc, DirectOptions(n_intervals=30, substeps=2), COARSE)


def test_direct_transcription_satisfies_the_constraints(direct: tuple[Scenario, DirectResult]) -> None:
    sc, r = direct
    assert r.success, r.message
    model, lim = sc.model(), sc.pusher.limits
    s = r.samples
    x, y, th, c = s["states"][:, :4].T
    d_slider, d_pusher = _clearances(sc, x, y, th, model.pusher_position(s["states"][:, :4]))
    # disks are polygons here (64 segments a quarter): within 1e-5 of the true distance
    assert d_slider >= sc.clearance - TOL
    assert d_pusher >= sc.clearance - 1e-5
    assert np.all(model.on_face(c, reach=TOL))
    _, v_n, v_p, w_p = s["inputs"].T
    assert np.max(v_p) <= lim.max_speed * (1 + TOL)
    assert np.max(np.abs(w_p)) <= lim.max_turn_rate * (1 + TOL)
    assert np.min(v_n) >= -TOL
    if r.accel:
        assert lim.max_accel is not None and lim.max_angular_accel is not None
        assert np.max(np.abs(r.controls[:, 0])) <= lim.max_accel * (1 + TOL)
        assert np.max(np.abs(r.controls[:, 1])) <= lim.max_angular_accel * (1 + TOL)
        assert np.allclose(r.states[[0, -1], 5:], 0.0)  # at rest at both ends
    assert np.allclose(r.states[0, :2], [sc.start.x, sc.start.y])
    assert np.allclose(r.states[-1, :2], [sc.goal.x, sc.goal.y])


def test_direct_transcription_controls_reach_the_goal_open_loop(
    direct: tuple[Scenario, DirectResult],
) -> None:
    """Integrating the piecewise-constant controls with solve_ivp from the start state."""
    sc, r = direct
    model = sc.model()
    n = r.controls.shape[0]
    h = r.T / n
    state = r.states[0].copy()
    for k in range(n):
        u = r.controls[k]

        def rhs(_t: float, v: np.ndarray, u: np.ndarray = u) -> np.ndarray:
            if r.accel:
                return np.concatenate([model.pusher_driven_dynamics(v[:5], v[5:7]), u])
            return model.pusher_driven_dynamics(v, u)

        state = solve_ivp(rhs, (0.0, h), state, rtol=1e-11, atol=1e-12).y[:, -1]
    assert np.hypot(state[0] - sc.goal.x, state[1] - sc.goal.y) < 1e-3


def test_direct_check_flags_a_collision(direct: tuple[Scenario, DirectResult]) -> None:
    sc, r = direct
    lower = [[vx, vy - 0.2] for vx, vy in BLOCK]  # the same solution against a block moved into it
    report = check_direct(_scenario(r.accel, lower), r)
    assert not report.ok
    assert any("obstacle 0" in c.name for c in report.failures)
    assert check_direct(sc, r).ok


@pytest.fixture(scope="module")
def flat_plan() -> Plan:
    return plan(_scenario(), COARSE)


def test_flatpush_passes_the_independent_check(flat_plan: Plan) -> None:
    assert flat_plan.success
    assert check_plan(flat_plan).ok


def test_toppra_peer_times_the_plan_within_the_limits(flat_plan: Plan) -> None:
    sc = _scenario()
    path = flat_plan.path
    assert path is not None and flat_plan.geometric is not None
    r = solve_toppra(sc, path, COARSE.n_timing, 10 * flat_plan.geometric.n_grid + 1)
    assert r.success and r.report is not None and r.report.ok
    ours = optimal_timing(sc.model(), path, sc.pusher.limits, n_grid=COARSE.n_timing)
    assert r.T == pytest.approx(ours.T, rel=1e-3)
    assert r.time_law is not None
    t = np.linspace(0.0, r.time_law.T, 4001)
    _, inputs = states_inputs_along_path(
        sc.model(), path.derivatives(r.time_law.tau(t)), r.time_law.tau_dot(t)
    )
    assert np.max(inputs[:, 2]) <= sc.pusher.limits.max_speed * (1 + TOL)
    assert np.max(np.abs(inputs[:, 3])) <= sc.pusher.limits.max_turn_rate * (1 + TOL)
    assert np.min(inputs[:, 1]) >= 0.0


def test_slsqp_peer_solves_flatpush_step1_nlp() -> None:
    sc = _scenario()
    model = sc.model()
    cand = candidates(sc, COARSE)[0]
    problem = GeometricProblem(
        model,
        (sc.start.x, sc.start.y, None),
        (sc.goal.x, sc.goal.y, None),
        Obstacles.from_vertices(list(sc.obstacles)),
        sc.clearance,
        None,
        cand.control_points.shape[0],
        GeometricOptions(n_grid=16, activation_distance=1.0),
    )
    pairs = problem.near_pairs(cand.control_points, 1.0, 2)
    assert pairs.shape[0] > 0
    s = solve_slsqp(problem, cand.control_points, pairs)
    ipopt, _ = problem.solve(cand.control_points, pairs)
    assert s.success and s.max_violation < TOL
    assert s.length == pytest.approx(ipopt.length, abs=1e-4)
    # the constraints at the grid points: clearance, |c| <= a/2, end points
    states, _ = states_inputs_along_path(model, s.path.derivatives(problem.tau), 1.0)
    d_slider, d_pusher = _clearances(sc, states[:, 0], states[:, 1], states[:, 2], states[:, 4:6])
    assert d_slider >= sc.clearance - TOL
    assert d_pusher >= sc.clearance - 1e-5
    assert np.all(model.on_face(states[:, 3]))
    assert np.allclose(s.path(np.array([0.0, 1.0])), [[0.0, 0.0], [8.0, 0.0]])
