"""plan(..., refine=True): never slower than the two-step plan, and verified independently."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely

import flatpush as fp
from flatpush.geometry import slider_outline
from flatpush.planning import PlannerOptions
from flatpush.planning.joint import refine as refine_module
from flatpush.planning.joint.refine import RefineResult
from flatpush.planning.obstacles import Obstacles
from flatpush.planning.path.problem import GeometricProblem
from flatpush.scenario.fields import random_field

SCENARIOS = Path(__file__).resolve().parent.parent / "examples" / "scenarios"

#: The IPOPT refinement from the two-step plan (the joint stage off): what these tests check.
#: No machine reaches its time limit, so the refinements stop on their iteration budgets.
IPOPT = PlannerOptions(method="ipopt", joint=False, time_limit=1e6)


@pytest.fixture(scope="module")
def plans() -> tuple[fp.Plan, fp.Plan]:
    """The two-step plan, and the plan refined on step 1's spline and on one finer level."""
    scenario = fp.load_scenario(SCENARIOS / "two-blocks.yaml")
    return fp.plan(scenario, IPOPT), fp.plan(scenario, replace(IPOPT, refine_levels=1), refine=True)


def _open_field(model: fp.SliderPusher, goal: tuple[float, float], knots: np.ndarray) -> GeometricProblem:
    """Step 1's problem from the origin to ``goal`` without obstacles, on the quintic
    spline of ``knots``."""
    n = knots.size - 6
    return GeometricProblem(
        model,
        (0.0, 0.0, None),
        (goal[0], goal[1], None),
        Obstacles.from_vertices([]),
        0.0,
        None,
        n,
        knot_vector=knots,
    )


def test_refined_is_no_slower_and_reports_the_ratio(plans: tuple[fp.Plan, fp.Plan]) -> None:
    two_step, refined = plans
    assert two_step.success and refined.success
    info = refined.stats["refine"]
    assert info["T_two_step"] == pytest.approx(two_step.T, rel=1e-9)
    assert refined.T <= two_step.T * (1 + 1e-12)
    assert info["T_two_step_over_T_refined"] == pytest.approx(two_step.T / refined.T, rel=1e-9)
    assert refined.verification is not None and refined.verification.ok
    # every path of the refinement is timed on 4x step 2's cells, the two-step one first
    assert refined.time_law is not None and two_step.time_law is not None
    assert refined.time_law.grid.size > 4 * 1000 > two_step.time_law.grid.size
    assert refined.T <= info["T_two_step_fine_timing"] <= two_step.T


def test_refined_plan_is_collision_free_and_within_limits(plans: tuple[fp.Plan, fp.Plan]) -> None:
    _, refined = plans
    sc, traj = refined.scenario, refined.trajectory
    assert traj is not None
    m = sc.model()
    sliders = shapely.polygons(slider_outline(traj.x_s, traj.y_s, traj.theta_s, m.width, m.length))
    pushers = shapely.points(np.column_stack([traj.x_p, traj.y_p]))
    for vertices in sc.obstacles:
        obstacle = shapely.Polygon(vertices)
        assert not np.any(shapely.intersects(sliders, obstacle))
        assert np.min(shapely.distance(sliders, obstacle)) >= sc.clearance * (1 - 1e-6)
        assert np.min(shapely.distance(pushers, obstacle)) - m.pusher_radius >= sc.clearance * (1 - 1e-6)
    lim = sc.pusher.limits
    assert np.max(np.abs(traj.v_p)) <= lim.max_speed * (1 + 1e-6)
    assert np.max(np.abs(traj.omega_p)) <= lim.max_turn_rate * (1 + 1e-6)
    assert np.min(traj.v_n) >= -1e-9
    assert np.all(m.on_face(traj.c, share=1 + 1e-6))
    np.testing.assert_allclose(traj.states[-1, :2], sc.goal.position, atol=1e-9)


def test_refined_inputs_reproduce_the_states(plans: tuple[fp.Plan, fp.Plan]) -> None:
    _, refined = plans
    traj = refined.trajectory
    assert traj is not None
    res = fp.simulate(
        refined.scenario.model(),
        traj.slider_states[0],
        fp.InputSignal.contact_from(traj),
        t_eval=traj.t,
        rtol=1e-8,
        atol=1e-10,
    )
    assert res.success
    err = np.max(np.linalg.norm(res.states[:, :2] - traj.states[:, :2], axis=1))
    assert err <= 5e-3 * refined.path_length


def test_refinement_keeps_to_its_time_budget(plans: tuple[fp.Plan, fp.Plan], planner_clock: Any) -> None:
    """On a stand-in clock that advances 0.1 s at each reading, a budget of 2 s passes
    after a few IPOPT iterations (it needs hundreds here), whatever the machine's speed:
    IPOPT stops at the budget, and the plan still comes back verified, no slower than the
    two-step plan."""
    two_step, _ = plans
    planner_clock.step = 0.1
    opts = replace(IPOPT, time_limit=1e9, refine_time_limit=2.0)
    rushed = fp.plan(two_step.scenario, opts, refine=True)
    info = rushed.stats["refine"]
    assert info["attempts"] and info["attempts"][0]["status"] == "Maximum_WallTime_Exceeded"
    assert rushed.success and rushed.verification is not None and rushed.verification.ok
    assert rushed.T <= two_step.T * (1 + 1e-12)


def test_iteration_budget_spans_every_solve_and_gives_the_same_plan_twice() -> None:
    """A budget that ends in the middle of the last solve of a two-obstacle field's
    refinement (the lines' extra gap dropped, after the first level): the solve before it
    runs as without the budget, the last one stops when the iterations of both together
    reach the budget, and a second run gives the same plan, its T and control points bit
    for bit (no wall-clock limit in reach). The field's solves are far shorter than the
    fixture's."""
    scenario = random_field(2, seed=2)
    unlimited = fp.plan(scenario, replace(IPOPT, refine_levels=0), refine=True)
    full = [a["iterations"] for a in unlimited.stats["refine"]["attempts"]]
    assert len(full) >= 2 and full[-1] >= 2  # the budget cuts a solve after the first
    budget = sum(full) - full[-1] + full[-1] // 2
    opts = replace(IPOPT, refine_levels=0, refine_max_iter=budget)
    first, second = (fp.plan(scenario, opts, refine=True) for _ in range(2))
    attempts = first.stats["refine"]["attempts"]
    assert [a["iterations"] for a in attempts] == [*full[:-1], full[-1] // 2]
    assert attempts[-1]["status"] == "Maximum_Iterations_Exceeded"
    assert first.success and first.verification is not None and first.verification.ok
    assert first.T <= unlimited.stats["refine"]["T_two_step"] * (1 + 1e-12)
    assert second.T == first.T
    assert first.path is not None and second.path is not None
    np.testing.assert_array_equal(second.path.control_points, first.path.control_points)


def test_refinement_under_acceleration_limits_holds_them_between_nodes() -> None:
    """With acceleration limits the NLP holds them inside its cells too, so the exact
    re-timing of the refined path loses little against the NLP's own duration, and the
    refined motion keeps the limits when differentiated numerically."""
    scenario = fp.load_scenario(SCENARIOS / "accel-limits.yaml")
    refined = fp.plan(scenario, replace(IPOPT, refine_levels=0), refine=True)
    info = refined.stats["refine"]
    assert refined.success and info["used"]
    assert refined.T < info["T_two_step"]
    # z linear in each cell costs most under acceleration limits: on 4x the cells, the
    # two-step path alone is faster by 0.34%
    assert info["T_two_step_fine_timing"] < info["T_two_step"] * (1.0 - 2e-3)
    attempt = info["attempts"][-1]
    assert attempt["verified"]
    assert attempt["T_refined"] <= attempt["T_estimate"] * 1.005
    traj = refined.trajectory
    assert traj is not None
    lim = scenario.pusher.limits
    for value, bound in ((traj.v_p, lim.max_accel), (traj.omega_p, lim.max_angular_accel)):
        assert bound is not None
        rate = np.diff(value) / np.diff(traj.t)
        assert np.max(np.abs(rate)) <= bound * 1.01


def test_subdivided_spline_is_the_same_path() -> None:
    """Knot insertion on uneven knots: one more knot per span, the same path and derivatives."""
    from flatpush.paths import BSplinePath
    from flatpush.planning.path.problem import subdivided

    rng = np.random.default_rng(3)
    interior = np.sort(rng.uniform(0.0, 1.0, 6))
    knots = np.concatenate([np.zeros(6), interior, np.ones(6)])
    n = knots.size - 6
    path = BSplinePath(knots, rng.normal(size=(n, 2)), 5)
    problem = _open_field(fp.SliderPusher(1.0, 1.0, 0.2), (1.0, 1.0), knots)
    finer = subdivided(problem)
    same = finer.fit(path)
    assert finer.n_control == n + interior.size + 1
    assert np.all(np.isin(knots, finer.knots))
    assert finer.tau.size > problem.tau.size
    tau = np.linspace(0.0, 1.0, 2001)
    for k in range(5):
        scale = np.max(np.abs(path(tau, k)))
        np.testing.assert_allclose(same(tau, k), path(tau, k), atol=1e-9 * scale)


def test_finer_levels_start_from_the_best_plan_and_never_lose(plans: tuple[fp.Plan, fp.Plan]) -> None:
    _, refined = plans
    attempts = refined.stats["refine"]["attempts"]
    levels = [a["level"] for a in attempts if not a["lean_lines"]]
    assert levels[0] == 0 and levels[-1] == 1, attempts
    coarse = [a for a in attempts if a["level"] == 0 and a.get("verified")]
    fine = [a for a in attempts if a["level"] == 1]
    assert fine[0]["n_control"] > attempts[0]["n_control"]
    assert refined.success and refined.verification is not None and refined.verification.ok
    assert refined.T <= min(a["T_refined"] for a in coarse) * (1 + 1e-12)


def test_a_last_solve_from_the_best_plan_drops_the_lines_extra_gap(plans: tuple[fp.Plan, fp.Plan]) -> None:
    """two-blocks keeps a clearance and its best refined plan is an optimum, so the lines'
    extra gap is dropped by one solve more, on that plan's spline and within the iterations
    that found it; the faster verified plan is kept."""
    _, refined = plans
    info = refined.stats["refine"]
    *levels, last = info["attempts"]
    assert info["used"] and refined.scenario.clearance > 0.0
    assert [a["lean_lines"] for a in levels] == [False] * len(levels) and last["lean_lines"]
    verified = [a for a in levels if a.get("verified")]
    best = min(verified, key=lambda a: a["T_refined"])
    assert best["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and best["converged"]
    assert (last["level"], last["n_control"]) == (best["level"], best["n_control"])
    assert 0 < last["iterations"] <= best["iterations"]
    candidates = [best["T_refined"]] + ([last["T_refined"]] if last.get("verified") else [])
    assert refined.T == pytest.approx(min(candidates), rel=1e-12)
    # the refinement reports the status of the solve whose plan it kept
    kept = last if last.get("verified") and last["T_refined"] < best["T_refined"] else best
    assert info["status"] == kept["status"]


def test_lean_lines_keep_the_clearance_and_a_least_gap() -> None:
    """The lines keep the footprints clearance + margin + 1e-3 of the smaller side away,
    or with ``lean_lines`` the larger of the two: never zero, which any line would meet."""
    model = fp.SliderPusher(0.4, 0.2, 0.05)
    problem = _open_field(model, (2.0, 0.0), np.r_[np.zeros(6), np.ones(6)])

    def gap(clearance: float, margin: float, lean: bool) -> float:
        opts = replace(problem.options, clearance_margin=margin, lean_lines=lean)
        return replace(problem, clearance=clearance, options=opts).separation_gap

    assert gap(0.05, 0.01, False) == pytest.approx(0.06 + 2e-4, rel=1e-12)
    assert gap(0.05, 0.01, True) == pytest.approx(0.06, rel=1e-12)
    assert gap(0.0, 0.0, False) == gap(0.0, 0.0, True) == pytest.approx(2e-4, rel=1e-12)
    assert gap(1e-4, 0.0, True) == pytest.approx(2e-4, rel=1e-12)


def test_a_round_that_crossed_a_piece_restarts_from_the_furthest_safe_blend() -> None:
    """A straight push, and the same push shifted sideways through a square it has no
    separating line for: the restart is the furthest blend of the two whose footprints
    (slider rectangle and pusher disk, from the flat maps) stay clear of the square, to
    the bisection's 1/64, and its rates are the same blend."""
    from flatpush.paths import BSplinePath
    from flatpush.planning.joint.refine import _backed_off

    model = fp.SliderPusher(0.2, 0.2, 0.05)
    square = [(1.4, 0.4), (1.6, 0.4), (1.6, 0.6), (1.4, 0.6)]
    n = 8
    P0 = np.column_stack([np.linspace(0.0, 3.0, n), np.zeros(n)])
    P1 = P0 + np.array([0.0, 0.8])
    problem = GeometricProblem(
        model, (0.0, 0.0, None), (3.0, 0.0, None), Obstacles.from_vertices([np.asarray(square)]), 0.0, None, n
    )
    w0, w1 = np.full(problem.tau.size, 1.0), np.full(problem.tau.size, 3.0)
    no_lines = np.empty((0, 2), dtype=np.intp)
    P, w = _backed_off(problem, no_lines, P0, w0, P1, w1)

    obstacle = shapely.Polygon(square)

    def clear(points: np.ndarray) -> bool:
        path, tau = BSplinePath(problem.knots, points, 5), np.linspace(0.0, 1.0, 401)
        derivs = np.stack([path(tau, k) for k in range(5)])
        states, _ = fp.states_inputs_along_path(model, derivs, np.ones(tau.size))
        sliders = shapely.polygons(
            slider_outline(states[:, 0], states[:, 1], states[:, 2], model.width, model.length)
        )
        pushers = shapely.buffer(shapely.points(states[:, 4:6]), model.pusher_radius)
        return not np.any(shapely.intersects(sliders, obstacle) | shapely.intersects(pushers, obstacle))

    lam = (P - P0)[0, 1] / 0.8
    np.testing.assert_allclose(P, P0 + lam * (P1 - P0), atol=1e-12)
    np.testing.assert_allclose(w, w0 + lam * (w1 - w0), atol=1e-12)
    # the slider's side, half its width a = 0.2 off the path, touches the square at a shift
    # of 0.3 (lam = 0.375); the footprint test (the hull of the slider and the pusher's
    # centre, grown by the pusher radius 0.05) is stricter by that radius at the side: 0.25
    # (lam = 0.3125), found to the bisection's 1/64
    assert 0.3125 - 1 / 64 <= lam < 0.3125
    assert clear(P) and not clear(P0 + (0.375 + 1 / 64) * (P1 - P0))


def test_the_start_is_lowered_into_the_limits_only_where_they_are_exceeded() -> None:
    """Rates on 6 nodes, three points inside each of the 5 cells: a speed limit node-wise,
    a squared turn rate inside the cells exceeded in cell 2 only. The rates of that cell's
    two nodes come down until it holds at the margin; the others keep theirs. An
    acceleration-like limit exceeded anywhere lowers the whole profile instead."""
    import casadi as ca

    from flatpush.planning.joint.refine import _into_limits

    n_pts, margin = 6, 0.995
    cell = np.repeat(np.arange(n_pts - 1), 3)
    frac = np.tile([0.25, 0.5, 0.75], n_pts - 1)
    x = ca.SX.sym("x", 2 + n_pts)  # two other variables, then the rates
    w = x[2:]
    z = w**2
    z_in = (1 - ca.DM(frac)) * z[cell.tolist()] + ca.DM(frac) * z[(cell + 1).tolist()]
    geo = np.where(cell == 2, 1.5, 0.5)  # the turn rate per unit rate, high in cell 2
    lin = w * 0.9
    vel = z_in * ca.DM(geo**2)
    x0 = np.concatenate([[7.0, -7.0], np.ones(n_pts)])

    def values(rates: np.ndarray, fn: ca.Function) -> list[np.ndarray]:
        return [np.abs(np.asarray(v, dtype=float).ravel()) for v in fn(np.concatenate([x0[:2], rates]))]

    only_vel = ca.Function("limits", [x], [lin, vel, ca.SX(0, 1)])
    rates = _into_limits(only_vel, x0, cell, margin)
    assert all(v.max(initial=0.0) <= margin * (1 + 1e-12) for v in values(rates, only_vel))
    np.testing.assert_allclose(rates[[0, 1, 4, 5]], 1.0)
    np.testing.assert_allclose(rates[[2, 3]], np.sqrt(margin) / 1.5)
    np.testing.assert_allclose(x0[2:], 1.0)  # the start itself is left as it was

    accel = ca.Function("limits", [x], [lin, vel, 1.2 * z_in])
    rates = _into_limits(accel, x0, cell, margin)
    peaks = [v.max() for v in values(rates, accel)]
    assert max(peaks) <= margin * (1 + 1e-12)
    assert peaks[2] == pytest.approx(margin)
    np.testing.assert_allclose(rates[[0, 1, 4, 5]], rates[0])  # one factor for the whole profile


def test_the_refinement_nlp_keeps_its_start_feasible_when_its_speed_exceeds_step_1s_bounds() -> None:
    """A straight push on a spline with two short knot spans at the start: its ``|zeta'|``
    there exceeds step 1's bound (2.5 times the control polygon's length), so the NLP
    made afresh excludes the start; with ``start_speeds`` every constraint holds at it."""
    import casadi as ca

    knots = np.concatenate([np.zeros(6), [0.01, 0.02, 0.5], np.ones(6)])
    n = knots.size - 6
    P = np.column_stack([np.linspace(0.0, 3.0, n), np.zeros(n)])
    problem = _open_field(fp.SliderPusher(0.2, 0.2, 0.05), (3.0, 0.0), knots)
    speed = np.linalg.norm(problem.basis[1] @ P, axis=1)
    assert speed.max() > 2.5 * 3.0 * 1.1

    def worst(start_speeds: bool) -> float:
        nlp = problem.build(P, np.empty((0, 2), dtype=np.intp), orders=5, start_speeds=start_speeds)
        g = np.asarray(ca.Function("g", [nlp.x], [nlp.g])(nlp.x0), dtype=float).ravel()
        return float(np.max(np.maximum(nlp.lbg - g, 0.0) + np.maximum(g - nlp.ubg, 0.0)))

    assert worst(False) > 1.0
    assert worst(True) <= 1e-6


def test_the_monitor_keeps_the_best_iterate_that_meets_every_bound_and_stops_at_the_deadline() -> None:
    """Iterates of min x0 + x1 subject to x0 x1 >= 1, x >= 0 offered in turn, as IPOPT's
    callback receives them (x, f, g): the lowest objective among the feasible ones is kept,
    a lower but infeasible one is not, and the stop flag rises once the deadline has passed."""
    import time

    import casadi as ca

    from flatpush.planning.joint.refine import FEASIBLE, _Monitor

    bounds = (np.zeros(2), np.full(2, np.inf), np.ones(1), np.full(1, np.inf))
    monitor = _Monitor(bounds, time.perf_counter() + 3600.0)

    def offer(point: list[float]) -> int:
        x0, x1 = point
        args = [ca.DM(point), ca.DM(x0 + x1), ca.DM(x0 * x1), ca.DM.zeros(2), ca.DM.zeros(1), ca.DM()]
        return int(monitor.eval(args)[0])

    assert monitor.best is None
    assert offer([3.0, 1.0]) == 0  # feasible, 4
    assert offer([0.5, 0.5]) == 0  # lower (1) but x0 x1 = 0.25 < 1
    assert offer([1.0, 1.0 - 0.5 * FEASIBLE]) == 0  # feasible to FEASIBLE, 2
    assert offer([2.0, 2.0]) == 0  # feasible but higher
    assert offer([-1.0, -3.0]) == 0  # x0 x1 = 3, but below the bounds on x
    assert monitor.best is not None
    np.testing.assert_allclose(monitor.best, [1.0, 1.0 - 0.5 * FEASIBLE])
    monitor.deadline = time.perf_counter() - 1.0
    assert offer([5.0, 5.0]) == 1


def test_the_monitor_reports_the_iteration_and_the_iterates_duration() -> None:
    """With ``every = 0`` each call is a line: IPOPT's iteration (the first call is the
    start, iteration 0) and the sum of the iterate's durations, ``x[durations]``."""
    import time

    import casadi as ca

    from flatpush.planning.joint.refine import _Monitor

    lines: list[str] = []
    bounds = (np.zeros(3), np.full(3, np.inf), np.zeros(0), np.zeros(0))  # no constraints
    monitor = _Monitor(bounds, time.perf_counter() + 3600.0, lines.append, slice(1, 3), every=0.0)
    for x in ([9.0, 0.25, 0.5], [9.0, 0.125, 0.25]):
        monitor.eval([ca.DM(x), ca.DM(0.0), ca.DM.zeros(0), ca.DM.zeros(3), ca.DM.zeros(0), ca.DM()])
    assert lines == [
        "iteration 0, the iterate's T = 0.7500 s on the refinement grid",
        "iteration 1, the iterate's T = 0.3750 s on the refinement grid",
    ]
    quiet = _Monitor(bounds, time.perf_counter() + 3600.0, lines.append, slice(1, 3))  # every 10 s
    quiet.eval([ca.DM([1.0, 1.0, 1.0]), ca.DM(0.0), ca.DM.zeros(0), ca.DM.zeros(3), ca.DM.zeros(0), ca.DM()])
    assert len(lines) == 2
    assert monitor.best is not None and quiet.best is not None  # feasible: within the bounds on x


def test_a_first_level_that_does_not_improve_is_tried_again_from_the_node_wise_rates(
    plans: tuple[fp.Plan, fp.Plan], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first solve is made to fail (it returns its start): the first level is solved
    again, from the node-wise optimum's rates, which are faster than the plan's (slowed
    down between the nodes), and the plan stays verified and no slower."""
    two_step, _ = plans
    laws = []
    real = refine_module.refine_path

    def first_fails(problem: Any, path: Any, law: Any, *args: Any, **kwargs: Any) -> Any:
        laws.append(law)
        if len(laws) == 1:
            return RefineResult(False, "Restoration_Failed", path, np.inf, 5, 0.0)
        return real(problem, path, law, *args, **kwargs)

    monkeypatch.setattr(refine_module, "refine_path", first_fails)
    refined = fp.plan(two_step.scenario, replace(IPOPT, refine_levels=0), refine=True)
    attempts = refined.stats["refine"]["attempts"]
    assert [(a["level"], a["start_rates"]) for a in attempts] == [(0, "plan"), (0, "node-wise")]
    assert attempts[0]["iterations"] == 5 and attempts[1]["iterations"] > 5
    assert laws[1].T < laws[0].T == refined.stats["refine"]["T_two_step_fine_timing"]
    assert refined.success and refined.verification is not None and refined.verification.ok
    assert refined.T <= two_step.T * (1 + 1e-12)


def test_ipopt_refines_the_joint_stage_s_plan_on_its_own_spline() -> None:
    """With the joint stage on, IPOPT's refinement starts from the joint plan, whose spline
    is finer than step 1's: the plan comes back verified and no slower than the joint
    plan, and every position stays clear of the obstacles (shapely)."""
    scenario = fp.load_scenario(SCENARIOS / "two-blocks.yaml")
    opts = PlannerOptions(method="ipopt", refine_levels=0, time_limit=1e6)
    joint = fp.plan(scenario, opts)
    refined = fp.plan(scenario, opts, refine=True)
    assert joint.success and refined.success, refined.message
    assert joint.path is not None and joint.stats["joint"]["levels"]
    assert refined.stats["refine"]["attempts"][0]["n_control"] == joint.path.control_points.shape[0]
    assert refined.T <= joint.T * (1 + 1e-12)
    traj, m = refined.trajectory, scenario.model()
    assert traj is not None
    sliders = shapely.polygons(slider_outline(traj.x_s, traj.y_s, traj.theta_s, m.width, m.length))
    for vertices in scenario.obstacles:
        assert np.min(shapely.distance(sliders, shapely.Polygon(vertices))) >= scenario.clearance * (1 - 1e-6)
