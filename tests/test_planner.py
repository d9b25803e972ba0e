"""The two-step planner (planning/planner.py), checked independently of the planner.

Every plan that should succeed is planned once (module cache) and then checked without
reading the planner's own verification report:

(a) its contact inputs are integrated through eq. (dk) with :func:`flatpush.simulate`
    from the first state, and the rollout must reproduce the trajectory's states;
(b) the slider's rectangle (corners computed here) and the pusher's disk are measured with
    shapely against every obstacle and the workspace, on the trajectory's rows and on a
    denser resampling of the path;
(c) every limit is checked on the trajectory's columns (and, densely, between them);
(d) start and goal positions and the given headings are reached.

Then the failures: infeasible poses, no route, determinism and ``raise_if_failed``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
import pytest
import shapely
from numpy.typing import NDArray

import flatpush as fp
from flatpush.flatness import states_inputs_along_path
from flatpush.planning import planner as planner_module
from flatpush.planning.obstacles import Obstacles
from flatpush.planning.routes import guesses as guesses_module
from flatpush.planning.routes.visibility import visibility_routes
from flatpush.planning.timing.fastest import END_HALVINGS
from flatpush.scenario import default_scenario, parse_scenario
from flatpush.scenario.fields import random_field
from flatpush.simulate import InputSignal

SCENARIOS = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
CASES = Path(__file__).resolve().parent / "scenarios"

#: The scenarios that must be planned successfully, by a short name.
FEASIBLE: dict[str, Callable[[], fp.Scenario]] = {
    "two-blocks": lambda: fp.load_scenario(SCENARIOS / "two-blocks.yaml"),
    "slalom": lambda: fp.load_scenario(SCENARIOS / "slalom.yaml"),
    "accel-limits": lambda: fp.load_scenario(SCENARIOS / "accel-limits.yaml"),
    "default": default_scenario,
    "random-field-8": lambda: random_field(8, seed=8),
    # found by planning varied random scenarios: a cusp between grid points (step 2 failed
    # on the first, a repair failed on the second), a guess too tight for its spline, a
    # turn-rate peak between step 2's samples, a repair failing on the shortest class, a
    # sharp turn inside one cell, a field without obstacles
    "turn-before-goal": lambda: fp.load_scenario(CASES / "turn-before-goal.yaml"),
    "near-cusp-field": lambda: fp.load_scenario(CASES / "near-cusp-field.yaml"),
    "wide-slider-headings": lambda: fp.load_scenario(CASES / "wide-slider-headings.yaml"),
    "narrow-turn-rate-peak": lambda: fp.load_scenario(CASES / "narrow-turn-rate-peak.yaml"),
    "turn-within-one-cell": lambda: fp.load_scenario(CASES / "turn-within-one-cell.yaml"),
    "repair-fails-next-class": lambda: fp.load_scenario(CASES / "repair-fails-next-class.yaml"),
    "no-obstacles": lambda: fp.load_scenario(CASES / "no-obstacles.yaml"),
}
#: The sweep's scenarios again, from the guess with the tightest leads and arcs (the
#: planner itself takes a roomier guess where that one turns sharply), and the fallback
#: that each then needs to plan (a line of its progress output)
TIGHT = {
    "turn-before-goal": "re-solving step 1 on a finer grid",
    "near-cusp-field": "re-solving step 1 on a finer grid",
    "wide-slider-headings": "(leads and arcs x2)",
    "turn-within-one-cell": "re-solving step 1 on a finer grid",
    "repair-fails-next-class": "candidate 2: Solve_Succeeded",
}
FEASIBLE.update({f"{name}, tight guess": FEASIBLE[name] for name in TIGHT})
NAMES = list(FEASIBLE)
#: The replays through eq. (dk), the suite's slowest checks, run on the plans from the
#: planner's own guesses: the tight-guess plans test its fallbacks, and every check of
#: their geometry, limits and ends still runs on them.
REPLAYED = [name for name in NAMES if not name.endswith(", tight guess")]
#: Open-loop replays of the CSV amplify its linear-hold error (relative to the path's
#: length). The sweep's scenarios were kept for their sharp turns, which a time-optimal
#: push takes with the turn rate switching between its bounds: 1001 rows resolve that less
#: well than the examples' motions. The exact inputs reproduce them far better (below).
EXAMPLES = ("two-blocks", "slalom", "accel-limits", "default", "random-field-8")
CSV_REPLAY_TOL = {name: 2e-2 for name in REPLAYED if name not in EXAMPLES}
#: The push amplifies the integrator's error too: at rtol 1e-7 the exact inputs reproduce
#: the examples' states to 1.7e-6 and the sweep's to 2.2e-7-7.9e-6 (repair-fails-next-class),
#: and all of those to 6.1e-7 at rtol 1e-9 (at four times the cost).
EXACT_TOL = {name: 1e-4 for name in REPLAYED if name not in EXAMPLES}

RTOL = 1e-6  # relative tolerance on every limit and clearance
CSV_HEADER = "t,x_s,y_s,theta_s,c,x_p,y_p,theta_p,v_t,v_n,v_p,omega_p,face"

# the paper's slider, for the infeasible cases
_PAPER = {
    "slider": {"width": 1.0, "length": 1.0, "beta": "uniform"},
    "pusher": {"radius": 0.2, "max_speed": 20.0, "max_turn_rate": 5.0},
}


PROGRESS: dict[str, list[str]] = {}  # the progress output of the tight-guess plans


@pytest.fixture(scope="module")
def planned() -> Callable[[str], fp.Plan]:
    """``planned(name)``: the plan of a feasible scenario, computed once per module."""
    cache: dict[str, fp.Plan] = {}

    def get(name: str) -> fp.Plan:
        if name not in cache:
            if name.endswith(", tight guess"):
                lines: list[str] = []
                with mock.patch.object(guesses_module, "kinked", return_value=False):
                    cache[name] = fp.plan(FEASIBLE[name](), progress=lines.append)
                PROGRESS[name] = lines
            else:
                cache[name] = fp.plan(FEASIBLE[name]())
        return cache[name]

    return get


# --- helpers computed here, not taken from the planner ------------------------------------


def _rectangles(states: NDArray[np.float64], width: float, length: float) -> NDArray[np.float64]:
    """Slider corners, shape (n, 4, 2): width a along the body x-axis, length b along y."""
    x, y, th = states[:, 0], states[:, 1], states[:, 2]
    body = 0.5 * np.array([[-width, -length], [width, -length], [width, length], [-width, length]])
    c, s = np.cos(th)[:, None], np.sin(th)[:, None]
    return np.stack(
        [x[:, None] + c * body[:, 0] - s * body[:, 1], y[:, None] + s * body[:, 0] + c * body[:, 1]], axis=-1
    )


def _wrap(angle: NDArray[np.float64] | float) -> NDArray[np.float64]:
    return np.angle(np.exp(1j * np.asarray(angle)))


def _dense_states(plan: fp.Plan, n: int = 20001) -> NDArray[np.float64]:
    """States on ``n`` path samples (geometry depends on the path only, Theorem 2)."""
    assert plan.path is not None
    lo, hi = plan.path.domain
    tau = np.linspace(lo, hi, n)
    states, _ = states_inputs_along_path(plan.scenario.model(), plan.path.derivatives(tau), np.zeros(n))
    return states


def _inputs_at(plan: fp.Plan, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Exact inputs ``(v_t, v_n, v_p, omega_p)`` at times ``t`` from the path and the time law."""
    assert plan.path is not None and plan.time_law is not None
    law = plan.time_law
    _, inputs = states_inputs_along_path(
        plan.scenario.model(), plan.path.derivatives(law.tau(t)), law.tau_dot(t)
    )
    return inputs


def _exact_contact_inputs(plan: fp.Plan) -> Callable[[float], NDArray[np.float64]]:
    def u(t: float) -> NDArray[np.float64]:
        return _inputs_at(plan, np.array([t]))[0, :2]

    return u


def _state_errors(sim: NDArray[np.float64], ref: NDArray[np.float64], plan: fp.Plan) -> dict[str, float]:
    """Largest errors of (x_s, y_s, theta_s, c) relative to the path length; a heading error
    counts as the displacement of the slider's corners (times its half-diagonal)."""
    err = np.abs(sim - ref).max(axis=0)
    s = plan.scenario.slider
    length = plan.path_length
    return {
        "x_s": err[0] / length,
        "y_s": err[1] / length,
        "theta_s": err[2] * 0.5 * float(np.hypot(s.width, s.length)) / length,
        "c": err[3] / length,
    }


def _check_geometry(scenario: fp.Scenario, states: NDArray[np.float64], tol: float) -> None:
    """Slider rectangle and pusher disk clear every obstacle and stay inside the workspace."""
    model = scenario.model()
    sliders = shapely.polygons(_rectangles(states, model.width, model.length))
    centres = shapely.points(states[:, 4:6])
    r, clr = model.pusher_radius, scenario.clearance
    for i, vertices in enumerate(scenario.obstacles):
        obstacle = shapely.Polygon(vertices)
        d_slider = np.asarray(shapely.distance(sliders, obstacle))
        d_pusher = np.asarray(shapely.distance(centres, obstacle)) - r  # exact for a disk
        assert d_slider.min() >= clr - tol, (i, "slider", d_slider.min(), int(d_slider.argmin()))
        assert d_pusher.min() >= clr - tol, (i, "pusher", d_pusher.min(), int(d_pusher.argmin()))
        assert not np.any(shapely.intersects(sliders, obstacle)), i
    if scenario.workspace is not None:
        w = scenario.workspace
        region = shapely.box(w.xmin, w.ymin, w.xmax, w.ymax)
        border = region.exterior
        assert np.all(shapely.covers(region, sliders))
        assert np.all(shapely.covers(region, centres))
        d_slider = np.asarray(shapely.distance(sliders, border))
        d_pusher = np.asarray(shapely.distance(centres, border)) - r
        assert d_slider.min() >= clr - tol, ("workspace", "slider", d_slider.min())
        assert d_pusher.min() >= clr - tol, ("workspace", "pusher", d_pusher.min())


def _without_wall_times(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_wall_times(v) for k, v in value.items() if not str(k).startswith("wall_time")}
    if isinstance(value, list):
        return [_without_wall_times(v) for v in value]
    return value


# --- the feasible scenarios ------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_plan_succeeds_with_a_full_trajectory(planned: Callable[[str], fp.Plan], name: str) -> None:
    plan = planned(name)
    assert plan.success, (plan.status, plan.message)
    assert plan.status == "success"
    assert plan.raise_if_failed() is plan
    assert "T = " in plan.message
    assert np.isfinite(plan.T) and plan.T > 0.0
    traj = plan.trajectory
    assert traj is not None and plan.path is not None and plan.time_law is not None
    assert traj.states.shape[0] >= 500 and traj.inputs.shape == (traj.states.shape[0], 4)
    assert traj.t[0] == 0.0
    assert traj.t[-1] == pytest.approx(plan.T, rel=1e-12)
    assert plan.time_law.T == pytest.approx(plan.T, rel=1e-12)
    assert np.all(np.diff(traj.t) > 0.0)
    assert np.all(np.isfinite(traj.as_array()))
    assert plan.path_length == pytest.approx(plan.path.length)
    # the sampled path length cannot exceed the path's arc length
    polyline = float(np.sum(np.hypot(np.diff(traj.x_s), np.diff(traj.y_s))))
    assert polyline <= plan.path_length * (1.0 + 1e-9)
    assert polyline == pytest.approx(plan.path_length, rel=1e-3)


@pytest.mark.parametrize("name", list(TIGHT))
def test_tight_guesses_take_a_fallback(name: str) -> None:
    """From the tightest guess, each sweep scenario still plans with IPOPT's step 1, through
    the fallback it then needs (the default step 1 plans from those guesses directly: the
    tight-guess plans above, checked like every other)."""
    lines: list[str] = []
    # one class, so that its own fallback is the one taken (but where the next class is it)
    classes = 3 if name == "repair-fails-next-class" else 1
    options = fp.PlannerOptions(method="ipopt", joint=False, max_candidates=classes)
    with mock.patch.object(guesses_module, "kinked", return_value=False):
        plan = fp.plan(FEASIBLE[name](), options, progress=lines.append)
    assert plan.success, plan.message
    assert any(TIGHT[name] in line for line in lines), lines


@pytest.mark.slow
@pytest.mark.parametrize("name", REPLAYED)
def test_exact_inputs_reproduce_the_states(planned: Callable[[str], fp.Plan], name: str) -> None:
    """(a) (v_t, v_n) from the path and the time law, integrated through eq. (dk); the
    integrator restarts at the time law's nodes in the end cells, where the push gets up to
    speed within 2^-16 of a cell (without them, DOP853 stepped over the ramp of
    wide-slider-headings and drifted by 3.0e-4 of its length). The integrator's tolerances
    lie well below the bound checked: at rtol 1e-7 its own error on slalom's 3 s push is
    1e-5 of the path's length."""
    plan = planned(name)
    traj, model = plan.trajectory, plan.scenario.model()
    assert traj is not None and plan.path is not None and plan.time_law is not None
    k = END_HALVINGS + 1
    times = plan.time_law.times
    res = fp.simulate(
        model,
        traj.slider_states[0],
        _exact_contact_inputs(plan),
        (0.0, plan.T),
        t_eval=traj.t,
        breaks=np.concatenate([times[1:k], times[-k:-1]]),
        rtol=1e-9,
        atol=1e-11,
    )
    assert res.status == "completed", res.message
    np.testing.assert_allclose(res.t, traj.t, rtol=0, atol=1e-12 * plan.T)
    err = _state_errors(res.states, traj.slider_states, plan)
    assert max(err.values()) < EXACT_TOL.get(name, 1e-5), err


@pytest.mark.parametrize("name", REPLAYED)
def test_sampled_csv_inputs_reproduce_the_states(
    planned: Callable[[str], fp.Plan], name: str, tmp_path: Path
) -> None:
    """(a), weaker: the CSV's v_t and v_n columns under linear hold."""
    plan = planned(name)
    assert plan.trajectory is not None
    csv = tmp_path / "trajectory.csv"
    plan.trajectory.to_csv(csv)
    with open(csv, encoding="utf-8") as fh:
        assert fh.readline().strip() == CSV_HEADER
    columns = dict(zip(CSV_HEADER.split(","), np.loadtxt(csv, delimiter=",", skiprows=1).T, strict=True))
    t = columns["t"]
    states = np.column_stack([columns[k] for k in ("x_s", "y_s", "theta_s", "c")])
    signal = InputSignal(t, np.column_stack([columns["v_t"], columns["v_n"]]), "linear")
    res = fp.simulate(plan.scenario.model(), states[0], signal, t_eval=t, rtol=1e-7, atol=1e-9)
    assert res.status == "completed", res.message
    err = _state_errors(res.states, states, plan)
    assert max(err.values()) < CSV_REPLAY_TOL.get(name, 2e-3), err


@pytest.mark.parametrize("name", NAMES)
def test_geometry_is_collision_free(planned: Callable[[str], fp.Plan], name: str) -> None:
    """(b) on the trajectory rows and on 20001 path samples."""
    plan = planned(name)
    assert plan.trajectory is not None
    scenario, model = plan.scenario, plan.scenario.model()
    tol = RTOL * max(model.width, model.length)
    _check_geometry(scenario, plan.trajectory.states, tol)
    _check_geometry(scenario, _dense_states(plan), tol)


@pytest.mark.parametrize("name", NAMES)
def test_path_never_stops_or_turns_back(planned: Callable[[str], fp.Plan], name: str) -> None:
    """zeta' never vanishes, and turns by far less than a right angle between dense samples."""
    plan = planned(name)
    assert plan.path is not None
    lo, hi = plan.path.domain
    d1 = plan.path(np.linspace(lo, hi, 20001), order=1)
    speed = np.hypot(d1[:, 0], d1[:, 1])
    assert speed.min() > 1e-3 * speed.max()
    cos_turn = np.sum(d1[:-1] * d1[1:], axis=1) / (speed[:-1] * speed[1:])
    assert cos_turn.min() > np.cos(0.1)


@pytest.mark.parametrize("name", NAMES)
def test_pusher_touches_the_pushed_face(planned: Callable[[str], fp.Plan], name: str) -> None:
    """The pusher disk at (x_p, y_p) touches the slider's rectangle at the contact offset c."""
    plan = planned(name)
    assert plan.trajectory is not None
    model, st = plan.scenario.model(), plan.trajectory.states
    sliders = shapely.polygons(_rectangles(st, model.width, model.length))
    gap = np.asarray(shapely.distance(shapely.points(st[:, 4:6]), sliders)) - model.pusher_radius
    assert np.abs(gap).max() < 1e-9 * plan.path_length
    # the contact point, in the body frame, is (c, -b/2)
    d = st[:, 4:6] - st[:, :2]
    c, s = np.cos(st[:, 2]), np.sin(st[:, 2])
    body_x, body_y = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    np.testing.assert_allclose(body_x, st[:, 3], atol=1e-9 * plan.path_length)
    np.testing.assert_allclose(body_y, -model.alpha, atol=1e-9 * plan.path_length)


@pytest.mark.parametrize("name", NAMES)
def test_limits_hold_on_the_trajectory(planned: Callable[[str], fp.Plan], name: str) -> None:
    """(c) from the trajectory's columns; accelerations by finite differences."""
    _check_limits(planned(name))


def _check_limits(plan: fp.Plan) -> None:
    traj, lim, model = plan.trajectory, plan.scenario.pusher.limits, plan.scenario.model()
    assert traj is not None
    assert np.abs(traj.v_p).max() <= lim.max_speed * (1 + RTOL)
    assert np.abs(traj.omega_p).max() <= lim.max_turn_rate * (1 + RTOL)
    assert traj.v_n.min() >= -1e-12 * lim.max_speed
    assert np.abs(traj.c).max() <= 0.5 * model.width * (1 + RTOL)
    np.testing.assert_allclose(traj.v_p, np.hypot(traj.v_t, traj.v_n), rtol=1e-9, atol=1e-12 * lim.max_speed)
    for k in (0, -1):  # at rest at both ends
        assert abs(traj.v_p[k]) <= 1e-9 * lim.max_speed, (k, traj.v_p[k])
        assert abs(traj.omega_p[k]) <= 1e-9 * lim.max_turn_rate, (k, traj.omega_p[k])
    dt = np.diff(traj.t)
    # a difference quotient is a mean of the derivative: it never exceeds the bound
    if lim.max_accel is not None:
        acc = np.abs(np.diff(traj.v_p) / dt)
        assert acc.max() <= lim.max_accel * (1 + RTOL) + 1e-9, acc.max() / lim.max_accel
    if lim.max_angular_accel is not None:
        acc = np.abs(np.diff(traj.omega_p) / dt)
        assert acc.max() <= lim.max_angular_accel * (1 + RTOL) + 1e-9, acc.max() / lim.max_angular_accel


def _dense_worst(plan: fp.Plan, column: int, limit: float) -> float:
    """Largest ``|input| / limit`` over 20001 uniform times, refined around the 8 highest peaks."""
    t = np.linspace(0.0, plan.T, 20001)
    ratio = np.abs(_inputs_at(plan, t)[:, column]) / limit
    peaks = np.flatnonzero((ratio[1:-1] >= ratio[:-2]) & (ratio[1:-1] >= ratio[2:])) + 1
    worst = float(ratio.max())
    for k in peaks[np.argsort(ratio[peaks])[-8:]]:
        fine = np.linspace(t[k - 1], t[k + 1], 2001)
        worst = max(worst, float(np.max(np.abs(_inputs_at(plan, fine)[:, column]))) / limit)
    return worst


@pytest.mark.parametrize("name", NAMES)
def test_velocity_limits_hold_between_samples(planned: Callable[[str], fp.Plan], name: str) -> None:
    """(c), densely: the exact inputs at 20001 times, refined around the peaks."""
    plan = planned(name)
    lim = plan.scenario.pusher.limits
    assert _dense_worst(plan, 2, lim.max_speed) <= 1 + RTOL
    assert _dense_worst(plan, 3, lim.max_turn_rate) <= 1 + RTOL


def test_acceleration_limits_hold_between_samples(planned: Callable[[str], fp.Plan]) -> None:
    """(c), densely, on the scenario with acceleration limits: difference quotients at 40001 times."""
    plan = planned("accel-limits")
    lim = plan.scenario.pusher.limits
    assert lim.max_accel is not None and lim.max_angular_accel is not None
    t = np.linspace(0.0, plan.T, 40001)
    u = _inputs_at(plan, t)
    dt = np.diff(t)
    assert np.abs(np.diff(u[:, 2]) / dt).max() <= lim.max_accel * (1 + RTOL)
    assert np.abs(np.diff(u[:, 3]) / dt).max() <= lim.max_angular_accel * (1 + RTOL)
    # and the limits are used: the plan is about as fast as they allow
    assert np.abs(np.diff(u[:, 2]) / dt).max() > 0.5 * lim.max_accel


@pytest.mark.parametrize("name", NAMES)
def test_start_and_goal_are_reached(planned: Callable[[str], fp.Plan], name: str) -> None:
    """(d) positions and, where given, headings (theta_s, body y-axis) at both ends."""
    plan = planned(name)
    traj, sc = plan.trajectory, plan.scenario
    assert traj is not None
    tol = 1e-9 * plan.path_length
    np.testing.assert_allclose(traj.states[0, :2], sc.start.position, rtol=0, atol=tol)
    np.testing.assert_allclose(traj.states[-1, :2], sc.goal.position, rtol=0, atol=tol)
    for pose, row in ((sc.start, 0), (sc.goal, -1)):
        if pose.heading is not None:
            assert abs(_wrap(traj.theta_s[row] - pose.heading)) < 1e-6
    # the heading is the direction of motion: (-sin theta, cos theta) along zeta'
    assert plan.path is not None
    lo, hi = plan.path.domain
    tau = np.linspace(lo, hi, 101)
    d = plan.path(tau, 1)
    states, _ = states_inputs_along_path(sc.model(), plan.path.derivatives(tau), np.zeros_like(tau))
    direction = np.column_stack([-np.sin(states[:, 2]), np.cos(states[:, 2])])
    np.testing.assert_allclose(direction, d / np.linalg.norm(d, axis=1)[:, None], atol=1e-9)


def test_headings_given_at_both_ends_are_kept_along_the_leads(planned: Callable[[str], fp.Plan]) -> None:
    """slalom fixes heading 0 (pushing towards +y) at start and goal."""
    plan = planned("slalom")
    assert plan.scenario.start.heading == 0.0 and plan.scenario.goal.heading == 0.0
    assert plan.trajectory is not None
    assert abs(_wrap(plan.trajectory.theta_s[0])) < 1e-6
    assert abs(_wrap(plan.trajectory.theta_s[-1])) < 1e-6


# --- infeasible scenarios ----------------------------------------------------------------------


def _scenario(
    start: dict[str, float], goal: dict[str, float], obstacles: list[Any], **extra: Any
) -> fp.Scenario:
    return parse_scenario({**_PAPER, "start": start, "goal": goal, "obstacles": obstacles, **extra})


def _assert_failed(plan: fp.Plan, status: str, message: str) -> None:
    assert not plan.success
    assert plan.status == status, (plan.status, plan.message)
    assert message in plan.message
    assert plan.T == float("inf")
    assert plan.trajectory is None
    with pytest.raises(fp.InfeasibleError, match=message):
        plan.raise_if_failed()


def test_goal_inside_an_obstacle() -> None:
    plan = fp.plan(fp.load_scenario(SCENARIOS / "goal-in-obstacle.yaml"))
    _assert_failed(plan, "infeasible_goal", "goal is inside obstacle 0")
    assert plan.message == "goal is inside obstacle 0"
    assert plan.path is None


def test_start_inside_an_obstacle() -> None:
    plan = fp.plan(_scenario({"x": 1.0, "y": 1.0}, {"x": 6.0, "y": 6.0}, [[[0, 0], [2, 0], [2, 2], [0, 2]]]))
    _assert_failed(plan, "infeasible_start", "start is inside obstacle 0")


# obstacle 1 is 0.6 m right of the slider's centre: clear at heading 0 (half-width 0.5), hit
# at heading pi/4 (half-diagonal 0.707); obstacle 0 is far away
_NEAR_POSE = [
    [[4.0, -3.0], [5.0, -3.0], [5.0, -2.0], [4.0, -2.0]],
    [[0.6, -1.0], [2.0, -1.0], [2.0, 1.0], [0.6, 1.0]],
]


def test_start_heading_that_makes_the_slider_collide() -> None:
    plan = fp.plan(_scenario({"x": 0.0, "y": 0.0, "heading": np.pi / 4}, {"x": 6.0, "y": 6.0}, _NEAR_POSE))
    _assert_failed(plan, "infeasible_start", "start pose collides with obstacle 1")


def test_goal_heading_that_makes_the_slider_collide() -> None:
    plan = fp.plan(_scenario({"x": -6.0, "y": 6.0}, {"x": 0.0, "y": 0.0, "heading": -np.pi / 4}, _NEAR_POSE))
    _assert_failed(plan, "infeasible_goal", "goal pose collides with obstacle 1")


def test_same_start_with_a_free_heading_is_feasible() -> None:
    """Without the heading the planner may turn the slider clear of obstacle 1."""
    plan = fp.plan(_scenario({"x": 0.0, "y": 0.0}, {"x": 6.0, "y": 6.0}, _NEAR_POSE))
    assert plan.status != "infeasible_start", plan.message
    assert plan.success, (plan.status, plan.message)
    assert plan.trajectory is not None
    _check_geometry(plan.scenario, plan.trajectory.states, RTOL)


def _wall_with_gap(gap: float) -> fp.Scenario:
    """A wall across the workspace (y in [4, 5]) whose only opening is ``gap`` wide."""
    h = 0.5 * gap
    return _scenario(
        {"x": 0.0, "y": 0.0},
        {"x": 0.0, "y": 10.0},
        [[[-4, 4], [-h, 4], [-h, 5], [-4, 5]], [[h, 4], [4, 4], [4, 5], [h, 5]]],
        workspace={"xmin": -4.0, "xmax": 4.0, "ymin": -2.0, "ymax": 12.0},
    )


@pytest.mark.parametrize("gap", [0.5, 0.9])
def test_passage_narrower_than_the_slider_has_no_route(gap: float) -> None:
    scenario = _wall_with_gap(gap)  # the slider is 1 m x 1 m
    # first the routes at the least inflation any route needs (half the slider's smaller side
    # plus the clearance; end edges at half that, as the planner does): there must be none.
    # Checked before planning so that a failure costs no step-1 solves.
    model = scenario.model()
    inscribed = 0.5 * min(model.width, model.length) + scenario.clearance
    assert scenario.workspace is not None
    routes = visibility_routes(
        scenario.start.position,
        scenario.goal.position,
        tuple(shapely.Polygon(v) for v in scenario.obstacles),
        inscribed,
        0.5 * inscribed,
        scenario.workspace.bounds,
    )
    assert routes == [], [r.points.tolist() for r in routes]
    plan = fp.plan(scenario)
    _assert_failed(plan, "no_route", "no route is wide enough for the slider")


@pytest.mark.parametrize("far", [1e3, 1e8])
def test_a_far_goal_in_an_open_field_has_the_straight_route(far: float) -> None:
    """No obstacles and no workspace: one route, the straight segment, however far the goal
    (the free set's slack grows with the coordinates, or GEOS's buffer of the region comes
    out empty: at 1e8 m a fixed 1e-9 m slack left no route at all)."""
    routes = visibility_routes((0.0, 0.0), (far, 0.5 * far), (), 0.9, 0.45, None)
    assert len(routes) == 1
    np.testing.assert_allclose(routes[0].points, [[0.0, 0.0], [far, 0.5 * far]], rtol=0, atol=1e-9 * far)
    assert routes[0].length == pytest.approx(far * np.hypot(1.0, 0.5), rel=1e-12)


# --- determinism --------------------------------------------------------------------------------


def test_same_scenario_gives_the_same_plan(planned: Callable[[str], fp.Plan], tmp_path: Path) -> None:
    first = planned("two-blocks")
    lines: list[str] = []
    second = fp.plan(FEASIBLE["two-blocks"](), progress=lines.append)
    assert second.success and first.trajectory is not None and second.trajectory is not None
    assert second.T == first.T
    np.testing.assert_array_equal(second.trajectory.as_array(), first.trajectory.as_array())
    assert first.path is not None and second.path is not None
    np.testing.assert_array_equal(second.path.control_points, first.path.control_points)
    np.testing.assert_array_equal(second.path.knots, first.path.knots)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    first.trajectory.to_csv(a)
    second.trajectory.to_csv(b)
    assert a.read_bytes() == b.read_bytes()
    doc1 = json.loads(json.dumps(first.to_dict()))
    doc2 = json.loads(json.dumps(second.to_dict()))
    assert _without_wall_times(doc1) == _without_wall_times(doc2)
    # progress: one line per step
    text = "\n".join(lines)
    for step in ("routes:", "step 1 (geometric)", "step 2 (timing)", "verification:"):
        assert step in text, (step, lines)


_PLAN_IN_A_FRESH_PROCESS = """
import json, sys
from dataclasses import replace
import flatpush as fp
from flatpush.scenario.fields import random_field
from flatpush.scenario import Pose
sc = random_field(3, seed=5)
plan = fp.plan(replace(sc, start=Pose(sc.start.x, sc.start.y, 0.5), raw={}))
json.dump({"plan": plan.to_dict(), "rows": plan.trajectory.as_array().tolist()}, sys.stdout)
"""


def _burn(stop: Any) -> None:
    while not stop.is_set():
        sum(i * i for i in range(10_000))


def test_a_plan_under_load_in_a_fresh_process_is_the_same() -> None:
    """Deterministic budgets: a plan made in a fresh process while two others keep both
    cores busy equals, bit for bit, one made here (a start heading given, so that the
    joint stage and its repairs run), save its wall times."""
    import multiprocessing
    import subprocess
    import sys

    from flatpush.scenario import Pose

    base = random_field(3, seed=5)
    here = fp.plan(replace(base, start=Pose(base.start.x, base.start.y, 0.5), raw={}))
    assert here.success and here.trajectory is not None
    stop = multiprocessing.Event()
    burners = [multiprocessing.Process(target=_burn, args=(stop,)) for _ in range(2)]
    for b in burners:
        b.start()
    try:
        out = subprocess.run(
            [sys.executable, "-c", _PLAN_IN_A_FRESH_PROCESS], capture_output=True, text=True, check=True
        )
    finally:
        stop.set()
        for b in burners:
            b.join()
    there = json.loads(out.stdout)
    assert _without_wall_times(there["plan"]) == _without_wall_times(json.loads(json.dumps(here.to_dict())))
    np.testing.assert_array_equal(np.array(there["rows"]), here.trajectory.as_array())


def test_blas_runs_on_one_thread_while_planning() -> None:
    """Inside the planner (seen from its progress callback) every BLAS pool has one thread,
    even where the caller gave them two; after it, the pools have two again."""
    from threadpoolctl import threadpool_info, threadpool_limits

    def blas_threads() -> list[int]:
        return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]

    seen: list[list[int]] = []
    with threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        result = fp.plan(FEASIBLE["two-blocks"](), progress=lambda _line: seen.append(blas_threads()))
        after = blas_threads()
    assert result.success and seen and before == [2] * len(before) and before
    assert all(threads == [1] * len(before) for threads in seen)
    assert after == before


def test_plan_rejects_what_is_not_a_scenario() -> None:
    with pytest.raises(fp.InvalidInputError, match="scenario: expected a Scenario"):
        fp.plan(FEASIBLE["two-blocks"]().raw)  # type: ignore[arg-type]


def test_path_along_a_workspace_side_stays_inside() -> None:
    """The workspace bounds are imposed only near its sides (like the separating lines): a
    path squeezed between an obstacle and the top side must still keep the clearance to it,
    checked with shapely on the trajectory."""
    scenario = _scenario(
        {"x": 0.0, "y": 0.0},
        {"x": 10.0, "y": 0.0},
        [[[4.0, -3.0], [6.0, -3.0], [6.0, 0.4], [4.0, 0.4]]],
        workspace={"xmin": -2.0, "xmax": 12.0, "ymin": -3.0, "ymax": 1.7},
    )
    plan = fp.plan(scenario)
    assert plan.success, (plan.status, plan.message)
    assert plan.trajectory is not None
    states = plan.trajectory.states
    _check_geometry(scenario, states, RTOL)
    model = scenario.model()
    sliders = shapely.polygons(_rectangles(states, model.width, model.length))
    top = shapely.LineString([(-2.0, 1.7), (12.0, 1.7)])
    assert np.min(shapely.distance(sliders, top)) < 0.25  # the side was near: its bound was imposed


def test_a_sharp_turn_longer_than_a_solved_class_is_not_solved_again() -> None:
    """A step-1 path that turns sharply inside a cell is solved again with the tangent rows,
    which only lengthen it; not when it is already longer than the shortest path solved."""
    scenario = FEASIBLE["turn-within-one-cell"]()
    model, opts = scenario.model(), fp.PlannerOptions()
    candidate = guesses_module.candidates(scenario, model, opts)[0]
    obstacles = Obstacles.from_vertices(list(scenario.obstacles))
    given_up, _ = planner_module._solve_candidate(scenario, model, obstacles, candidate, opts, longest=1.0)
    assert not given_up.success and given_up.status == "Longer_Than_Given"
    assert given_up.length > 1.0
    solved, _ = planner_module._solve_candidate(scenario, model, obstacles, candidate, opts)
    assert solved.success and solved.length > given_up.length
    assert solved.iterations > given_up.iterations  # the re-solve with the rows ran


def test_a_path_that_step_2_finds_turning_back_is_solved_again_on_a_finer_grid() -> None:
    """Step 2's repair branch: where step 2 reports that the path turns back between grid
    points (``requires_pulling``), step 1 is solved again from that path on a grid twice as
    fine. The report is injected once into the real step 2 on two-blocks; the repaired plan
    is then checked here like the others: geometry on 20001 path samples, limits on its
    trajectory, and the ends."""
    scenario = FEASIBLE["two-blocks"]()
    options = fp.PlannerOptions(joint=False)
    unrepaired = fp.plan(scenario, options)
    real = planner_module.time_and_verify
    statuses: list[str] = []  # the real step 2's, one per call

    def turning_back_once(*args: Any, **kwargs: Any) -> Any:
        outcome = real(*args, **kwargs)
        statuses.append(outcome.timing.status)
        if len(statuses) == 1:
            turned = replace(
                outcome.timing, success=False, status="requires_pulling", message="(injected) turns back"
            )
            return replace(outcome, timing=turned, timed=None)
        return outcome

    lines: list[str] = []
    with mock.patch.object(planner_module, "time_and_verify", turning_back_once):
        plan = fp.plan(scenario, options, progress=lines.append)
    assert plan.success and plan.trajectory is not None
    assert any(
        line.startswith("step 2 (timing): (injected) turns back; re-solving step 1 on a finer grid")
        for line in lines
    ), lines
    assert len(statuses) == 2  # the injected report, then the repaired path's
    assert plan.stats["geometric"]["n_grid"] > unrepaired.stats["geometric"]["n_grid"]
    model = scenario.model()
    tol = RTOL * max(model.width, model.length)
    _check_geometry(scenario, _dense_states(plan), tol)
    _check_limits(plan)
    traj = plan.trajectory
    np.testing.assert_allclose(
        traj.states[[0, -1], :2], [scenario.start.position, scenario.goal.position], atol=tol
    )
