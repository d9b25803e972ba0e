"""Step 2 of the planner: time-optimal timing of a path (planning/timing/optimal.py).

References used here: brute-force optima of the discretised problem (SLSQP from random starts,
random feasible points, one LP per node for the componentwise-largest feasible z), toppra on
the same problem (a 2-dof "joint path" q = (pusher arc length, theta_p)), finite differences
for the tau-derivatives of the unit-rate inputs, and numerical time differentiation of the
inputs sampled from the resulting time law.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import toppra
import toppra.algorithm
import toppra.constraint
from numpy.testing import assert_allclose
from numpy.typing import NDArray
from scipy.integrate import cumulative_simpson
from scipy.optimize import linprog, minimize

from flatpush.errors import InfeasibleError, InvalidInputError
from flatpush.flatness import states_inputs_along_path
from flatpush.limits import Limits
from flatpush.model import SliderPusher
from flatpush.paths import BSplinePath, FlatPath, TrigonometricPath
from flatpush.planning.timing.between_nodes import (
    check_timing,
    hold_between_nodes,
    limit_ratios,
    peak_limit_ratio,
)
from flatpush.planning.timing.fastest import fastest_timing, graded_ends, graded_grid
from flatpush.planning.timing.optimal import ACTIVE_NAMES, TimingResult, optimal_timing
from flatpush.planning.timing.reachability import unit_rate_inputs
from flatpush.timing import PiecewiseZTimeLaw, piecewise_z

WAYPOINTS = [[0.0, 0.0], [1.0, 0.3], [2.0, 1.2], [3.0, 1.5], [4.0, 1.0], [5.0, 1.2]]
VELOCITY = Limits(max_speed=2.0, max_turn_rate=1.5)
ACCEL = Limits(max_speed=2.0, max_turn_rate=1.5, max_accel=1.0, max_angular_accel=2.0)


@pytest.fixture
def model() -> SliderPusher:
    return SliderPusher(1.0, 1.0, 0.2)


@pytest.fixture
def path() -> BSplinePath:
    """A smooth degree-5 spline, tau proportional to chord length (a single polynomial piece)."""
    pts = np.array(WAYPOINTS)
    chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    return BSplinePath.from_waypoints(pts, degree=5, tau=chord)


@pytest.fixture
def knotted_path() -> BSplinePath:
    """A degree-5 spline with interior knots, where zeta''''' jumps."""
    pts = np.array([[0, 0], [1, 0.4], [2, 1.5], [3, 1.4], [4, 0.5], [5, 0.8], [6, 1.8], [7, 2.0]])
    return BSplinePath.from_waypoints(pts, degree=5, tau=np.arange(8.0))


def _ellipse() -> TrigonometricPath:
    return TrigonometricPath(
        np.array([0.5, 1.0]),
        np.array([[2.0, 0.0], [0.1, 0.0]]),
        np.array([[0.0, 1.0], [0.0, 0.2]]),
        np.zeros(2),
        (0.0, 5.0),
    )


def _time(grid: NDArray[np.float64], z: NDArray[np.float64]) -> float:
    root = np.sqrt(np.maximum(z, 0.0))
    return float(np.sum(2.0 * np.diff(grid) / (root[:-1] + root[1:])))


# --------------------------------------------------------------------------------------------
# toppra on the same problem


class _ExactJointPath(toppra.interpolator.AbstractGeometricPath):
    """q(tau) = (pusher arc length, theta_p) with exact q' and q'' from unit_rate_inputs."""

    def __init__(self, model: SliderPusher, path: FlatPath) -> None:
        self.model, self.path = model, path

    def __call__(self, ss: NDArray[np.float64], order: int = 0) -> NDArray[np.float64]:
        s = np.atleast_1d(np.asarray(ss, dtype=np.float64))
        if order == 0:  # not used by velocity or acceleration constraints
            return np.zeros((s.size, 2))
        u, du = unit_rate_inputs(self.model, self.path, s)
        return (u if order == 1 else du)[:, 2:4]

    @property
    def dof(self) -> int:
        return 2

    @property
    def path_interval(self) -> NDArray[np.float64]:
        return np.array(self.path.domain)


def _sampled_joint_path(model: SliderPusher, path: FlatPath, grid: NDArray[np.float64]) -> object:
    """toppra.SplineInterpolator through q sampled on the grid (independent of du_geo)."""
    fine = np.linspace(grid[0], grid[-1], 8 * (grid.size - 1) + 1)
    states, inputs = states_inputs_along_path(model, path.derivatives(fine), 1.0)
    assert np.all(inputs[:, 2] > 0)  # v_p >= 0: the arc length is monotone, |dq1/dt| = v_p
    arc = cumulative_simpson(inputs[:, 2], x=fine, initial=0.0)
    q = np.column_stack([arc, np.unwrap(states[:, 6])])[::8]
    return toppra.SplineInterpolator(grid, q)


def _toppra_duration(joint_path: object, grid: NDArray[np.float64], limits: Limits) -> float:
    cons = [toppra.constraint.JointVelocityConstraint(np.array([limits.max_speed, limits.max_turn_rate]))]
    if limits.has_accel_limits:
        acc = np.array([limits.max_accel, limits.max_angular_accel], dtype=np.float64)
        cons.append(toppra.constraint.JointAccelerationConstraint(acc))
    inst = toppra.algorithm.TOPPRA(
        cons, joint_path, gridpoints=grid, solver_wrapper="seidel", parametrizer="ParametrizeConstAccel"
    )
    traj = inst.compute_trajectory(0.0, 0.0)
    assert traj is not None
    return float(traj.duration)


# --------------------------------------------------------------------------------------------
# unit-rate inputs and their derivatives


def test_unit_rate_inputs_match_flatness(model: SliderPusher, path: BSplinePath) -> None:
    tau = np.linspace(*path.domain, 13)
    u, du = unit_rate_inputs(model, path, tau)
    _, ref = states_inputs_along_path(model, path.derivatives(tau), 1.0)
    assert u.shape == du.shape == (13, 4)
    assert_allclose(u, ref, rtol=0, atol=1e-14)


@pytest.mark.parametrize("which", ["ellipse", "spline"])
def test_input_rates_match_finite_differences(model: SliderPusher, path: BSplinePath, which: str) -> None:
    p: FlatPath = path if which == "spline" else _ellipse()
    lo, hi = p.domain
    tau = np.linspace(lo, hi, 9)[1:-1]
    e = 1e-4 * (hi - lo)

    def f(t: NDArray[np.float64]) -> NDArray[np.float64]:
        return unit_rate_inputs(model, p, t)[0]

    fd = (-f(tau + 2 * e) + 8 * f(tau + e) - 8 * f(tau - e) + f(tau - 2 * e)) / (12 * e)
    _, du = unit_rate_inputs(model, p, tau)
    assert_allclose(du, fd, rtol=0, atol=1e-8 * np.abs(du).max())


def test_one_sided_rates_at_knots(model: SliderPusher, knotted_path: BSplinePath) -> None:
    knot = np.array([3.0, 4.0])  # interior knots of the not-a-knot spline
    assert np.all(np.isin(knot, knotted_path.breakpoints()))
    _, right = unit_rate_inputs(model, knotted_path, knot, side="right")
    _, left = unit_rate_inputs(model, knotted_path, knot, side="left")
    assert np.abs(right[:, 3] - left[:, 3]).max() > 1e-3  # d omega_p / dtau jumps
    assert_allclose(right[:, 2], left[:, 2], atol=1e-12)  # v_p needs zeta'''' only: continuous
    e = 1e-3  # one-sided 4th-order stencils

    def f(t: NDArray[np.float64]) -> NDArray[np.float64]:
        return unit_rate_inputs(model, knotted_path, t)[0]

    back = (
        25 * f(knot) - 48 * f(knot - e) + 36 * f(knot - 2 * e) - 16 * f(knot - 3 * e) + 3 * f(knot - 4 * e)
    ) / (12 * e)
    fwd = -(
        25 * f(knot) - 48 * f(knot + e) + 36 * f(knot + 2 * e) - 16 * f(knot + 3 * e) + 3 * f(knot + 4 * e)
    ) / (12 * e)
    assert_allclose(left, back, atol=1e-7 * np.abs(left).max())
    assert_allclose(right, fwd, atol=1e-7 * np.abs(right).max())


# --------------------------------------------------------------------------------------------
# 1. velocity limits: the closed form is the optimum of the discretised problem


def test_closed_form_is_discrete_optimum(
    model: SliderPusher, path: BSplinePath, rng: np.random.Generator
) -> None:
    res = optimal_timing(model, path, VELOCITY, n_grid=7)
    assert res.success and res.method == "closed_form"
    grid, zmax = res.grid, res.z_max
    assert_allclose(res.z[1:-1], zmax[1:-1], rtol=1e-15)
    assert res.T == pytest.approx(_time(grid, res.z), rel=1e-12)

    def objective(zi: NDArray[np.float64]) -> float:
        return _time(grid, np.concatenate([[0.0], zi, [0.0]]))

    bounds = [(0.0, float(zm)) for zm in zmax[1:-1]]
    best = np.inf
    for _ in range(8):
        start = zmax[1:-1] * rng.uniform(0.1, 0.9, zmax.size - 2)
        sol = minimize(
            objective, start, method="SLSQP", bounds=bounds, options={"ftol": 1e-14, "maxiter": 500}
        )
        assert sol.fun >= res.T * (1 - 1e-9)
        best = min(best, sol.fun)
    assert best == pytest.approx(res.T, rel=1e-6)
    samples = zmax[1:-1] * rng.uniform(0.0, 1.0, (20000, zmax.size - 2))
    root = np.sqrt(samples)
    h = np.diff(grid)
    times = 2 * h[0] / root[:, 0] + 2 * h[-1] / root[:, -1]
    times = times + np.sum(2 * h[1:-1] / (root[:, :-1] + root[:, 1:]), axis=1)
    assert times.min() >= res.T


def _feasible_polytope(
    model: SliderPusher, path: FlatPath, res: TimingResult, scheme: str
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[tuple[float, float]]]:
    """The discretised constraints, built independently: A z_interior <= b and bounds."""
    grid = res.grid
    n, h = grid.size - 1, np.diff(grid)
    u_geo, du_geo = unit_rate_inputs(model, path, grid)
    rows, rhs = [], []
    for k in range(n):  # cell k: tau_ddot = (z_{k+1} - z_k) / (2 h_k)
        for col, lim in ((2, ACCEL.max_accel), (3, ACCEL.max_angular_accel)):
            for j in [k, k + 1] if scheme == "interpolation" else [k]:  # u g_j + z_j g'_j
                row = np.zeros(n + 1)
                row[k + 1] += u_geo[j, col] / (2 * h[k])
                row[k] -= u_geo[j, col] / (2 * h[k])
                row[j] += du_geo[j, col]
                rows += [row, -row]
                rhs += [lim, lim]
    bounds = [(0.0, float(zm)) for zm in res.z_max[1:-1]]
    return np.array(rows)[:, 1:-1], np.array(rhs), bounds  # z_0 = z_K = 0


def _convex_optimum(
    grid: NDArray[np.float64],
    a_ub: NDArray[np.float64],
    b_ub: NDArray[np.float64],
    bounds: list,
    starts: list,
) -> float:
    """min T over the polytope by SLSQP from feasible starts (T is convex in z)."""

    def objective(zi: NDArray[np.float64]) -> float:
        return _time(grid, np.concatenate([[0.0], zi, [0.0]]))

    cons = {"type": "ineq", "fun": lambda zi: b_ub - a_ub @ zi, "jac": lambda zi: -a_ub}
    best = np.inf
    for start in starts:
        sol = minimize(
            objective,
            start,
            method="SLSQP",
            bounds=bounds,
            constraints=[cons],
            options={"ftol": 1e-15, "maxiter": 1000},
        )
        if np.all(a_ub @ sol.x <= b_ub + 1e-9) and np.all(sol.x >= -1e-12):
            best = min(best, float(sol.fun))
    return best


@pytest.mark.parametrize("scheme", ["interpolation", "collocation"])
def test_certified_greedy_is_componentwise_largest_feasible_z(
    model: SliderPusher, scheme: str, rng: np.random.Generator
) -> None:
    """Brute force: each z_k maximised by its own LP over the feasible polytope."""
    ellipse = _ellipse()
    res = optimal_timing(model, ellipse, ACCEL, n_grid=8, scheme=scheme)  # type: ignore[arg-type]
    assert res.success and res.method == "reachability" and res.certified and res.optimality_gap == 0
    a_ub, b_ub, bounds = _feasible_polytope(model, ellipse, res, scheme)
    assert np.all(a_ub @ res.z[1:-1] <= b_ub * (1 + 1e-9))
    for k in range(1, res.n_cells):
        c = np.zeros(res.n_cells - 1)
        c[k - 1] = -1.0
        lp = linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
        assert lp.status == 0 and res.z[k] == pytest.approx(-lp.fun, rel=1e-9, abs=1e-12)
    for _ in range(20):  # no feasible z is faster: random LP vertices
        lp = linprog(-rng.uniform(0, 1, res.n_cells - 1), A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
        assert _time(res.grid, np.concatenate([[0.0], lp.x, [0.0]])) >= res.T * (1 - 1e-12)


@pytest.mark.parametrize("scheme", ["interpolation", "collocation"])
def test_polish_finds_the_optimum_where_greedy_is_not_certified(
    model: SliderPusher, path: BSplinePath, scheme: str, rng: np.random.Generator
) -> None:
    """Near a zero of omega_p at unit rate the greedy pass is suboptimal on a coarse grid."""
    greedy = optimal_timing(model, path, ACCEL, n_grid=8, scheme=scheme)  # type: ignore[arg-type]
    exact = optimal_timing(model, path, ACCEL, n_grid=8, scheme=scheme, polish=True)  # type: ignore[arg-type]
    assert not exact.certified and exact.method == "reachability+barrier" and exact.optimality_gap < 1e-8
    assert exact.T <= greedy.T
    a_ub, b_ub, bounds = _feasible_polytope(model, path, exact, scheme)
    assert np.all(a_ub @ exact.z[1:-1] <= b_ub + 1e-12) and np.all(exact.z <= exact.z_max)
    starts = []
    for _ in range(6):
        lp = linprog(-rng.uniform(0, 1, 7), A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
        starts.append(0.5 * lp.x + 0.5 * exact.z[1:-1])
    best = _convex_optimum(exact.grid, a_ub, b_ub, bounds, starts)
    assert exact.T <= best * (1 + 1e-8)
    assert exact.T == pytest.approx(best, rel=1e-6)
    if greedy.method == "reachability":
        assert "not certified" in greedy.message
        assert np.all(a_ub @ greedy.z[1:-1] <= b_ub * (1 + 1e-9))  # the greedy profile is feasible
    else:  # the greedy pass stalled (z = 0 inside) and was polished anyway
        assert greedy.T == pytest.approx(exact.T, rel=1e-12)


def test_greedy_loss_is_measurable(model: SliderPusher, path: BSplinePath) -> None:
    greedy = optimal_timing(model, path, ACCEL, n_grid=64, scheme="collocation")
    exact = optimal_timing(model, path, ACCEL, n_grid=64, scheme="collocation", polish=True)
    assert greedy.method == "reachability" and not greedy.certified and greedy.status == "uncertified"
    assert exact.status == "optimal"
    assert greedy.T > 1.02 * exact.T  # 2.5 % measured
    fine = optimal_timing(model, path, ACCEL, n_grid=1000)
    fine_exact = optimal_timing(model, path, ACCEL, n_grid=1000, polish=True)
    assert fine_exact.T <= fine.T <= fine_exact.T * (1 + 1e-5)  # 3e-7 measured


def test_greedy_stall_is_polished(model: SliderPusher, path: BSplinePath) -> None:
    """On 16 cells the greedy pass stops dead at node 15 (as toppra does): polished instead."""
    res = optimal_timing(model, path, ACCEL, n_grid=16)
    assert res.success and res.method == "reachability+barrier" and not res.certified
    assert np.all(res.z[1:-1] > 0) and np.isfinite(res.T) and res.newton_steps > 0


# --------------------------------------------------------------------------------------------
# 2. acceleration limits: satisfied, and as fast as toppra


def test_accel_timing_satisfies_limits(model: SliderPusher, path: BSplinePath) -> None:
    res = optimal_timing(model, path, ACCEL, n_grid=2000).raise_if_failed()
    assert res.time_law is not None
    # on the grid (both ends of every cell, the cell's own tau_ddot): exact
    nodes = check_timing(model, path, ACCEL, res, refine=1, rtol=0.0)
    assert nodes.worst <= 1 + 1e-9
    # densely sampled time law, inputs from the flat maps, differentiated numerically in time
    law = res.time_law
    t = np.linspace(0.0, law.T, 40001)
    _, inputs = states_inputs_along_path(model, path.derivatives(law.tau(t)), law.tau_dot(t))
    v_p, omega_p = inputs[:, 2], inputs[:, 3]
    dv, domega = np.gradient(v_p, t), np.gradient(omega_p, t)
    assert np.abs(v_p).max() <= ACCEL.max_speed * (1 + 1e-3)
    assert np.abs(omega_p).max() <= ACCEL.max_turn_rate * (1 + 1e-3)
    assert np.abs(dv).max() <= ACCEL.max_accel * (1 + 2e-3)  # type: ignore[operator]
    assert np.abs(domega).max() <= ACCEL.max_angular_accel * (1 + 2e-3)  # type: ignore[operator]
    assert np.abs(dv).max() >= 0.99 * ACCEL.max_accel  # type: ignore[operator]
    # and the between-node check agrees with the numerical rates
    fine = check_timing(model, path, ACCEL, res, refine=10)
    assert fine.max_ratio["accel"] == pytest.approx(np.abs(dv).max() / 1.0, rel=2e-3)  # max_accel = 1
    assert set(res.active) <= set(ACTIVE_NAMES)
    assert {"accel", "angular_accel"} <= set(res.active)


def test_accel_limits_at_knots(model: SliderPusher, knotted_path: BSplinePath) -> None:
    """Grid nodes on knots, where d omega_p / dtau jumps: both one-sided rates are enforced."""
    grid = np.linspace(*knotted_path.domain, 71)
    res = optimal_timing(model, knotted_path, ACCEL, grid=grid).raise_if_failed()
    assert check_timing(model, knotted_path, ACCEL, res, refine=1, rtol=0.0).worst <= 1 + 1e-9


def test_peak_between_nodes_is_found_at_a_knot_inside_a_cell(
    model: SliderPusher, knotted_path: BSplinePath
) -> None:
    """The angular acceleration jumps with zeta''''' at a knot inside a cell and peaks there
    (a rate concentrated around the knot, loose velocity limits): the search reaches it."""
    lo, hi = knotted_path.domain
    grid = np.linspace(lo, hi, 31)  # the knots fall inside cells
    knot = 4.0
    assert knot in knotted_path.breakpoints() and np.min(np.abs(grid - knot)) > 1e-3
    limits = Limits(max_speed=1e3, max_turn_rate=1e3, max_accel=1e3, max_angular_accel=1.0)
    z = 1e-2 + 0.99 * np.clip(1.0 - np.abs(grid - knot), 0.0, 1.0)
    tau = np.concatenate([np.linspace(lo, hi, 200001), [knot - 1e-10, knot + 1e-10]])
    dense = limit_ratios(model, knotted_path, limits, grid, z, tau)
    assert np.argmax(dense) >= 200001  # the largest ratio is at the knot
    assert peak_limit_ratio(model, knotted_path, limits, grid, z) >= float(dense.max()) * (1.0 - 1e-8)


def test_graded_end_cells_start_and_stop_at_rest_almost_instantly(model: SliderPusher) -> None:
    """A straight push of 4 m at 2 m/s takes 2 s when the speed may jump. At rest at both
    ends, z linear in each cell takes twice as long over each end cell as at speed, so
    equal cells give T = 2 (1 + 2/K); the planner's end cells, halved 16 times, leave 2^-16
    of that."""
    x = np.linspace(0.0, 4.0, 6)
    line = BSplinePath.from_waypoints(np.column_stack([x, 0.0 * x]), degree=5, tau=x)
    limits = Limits(max_speed=2.0, max_turn_rate=1.0)
    grid = graded_grid(line, 100)
    assert grid.size == 101 + 32 and grid[1] - grid[0] == pytest.approx(0.04 / 2**16)
    uniform = optimal_timing(model, line, limits, n_grid=100).raise_if_failed()
    assert uniform.time_law is not None
    assert uniform.time_law.T == pytest.approx(2.0 * (1.0 + 2.0 / 100), rel=1e-9)
    _, law, scale = fastest_timing(model, line, limits, n_grid=100)
    assert law is not None and scale == pytest.approx(1.0, abs=1e-8)
    assert law.T == pytest.approx(2.0 * (1.0 + 2.0 / (100 * 2**16)), rel=1e-9)


def test_graded_ends_halve_uneven_end_cells_towards_the_ends() -> None:
    nodes = np.array([0.0, 0.1, 0.5, 0.6, 1.0])
    np.testing.assert_allclose(
        graded_ends(nodes, 3), [0.0, 0.0125, 0.025, 0.05, 0.1, 0.5, 0.6, 0.8, 0.9, 0.95, 1.0]
    )


def test_uniform_scaling_slows_by_the_root_of_an_acceleration_excess(
    model: SliderPusher, knotted_path: BSplinePath
) -> None:
    """A timing 4x over its acceleration limits only: slowing it by 2 (z / 4) is enough and
    exactly enough, since the accelerations scale with z and the velocities with its root."""
    grid = np.linspace(*knotted_path.domain, 41)
    z = 0.5 + 0.4 * np.sin(grid)
    loose = Limits(max_speed=1e3, max_turn_rate=1e3, max_accel=1.0, max_angular_accel=1.0)
    peak = peak_limit_ratio(model, knotted_path, loose, grid, z)
    limits = replace(loose, max_accel=peak / 4.0, max_angular_accel=peak / 4.0)
    assert peak_limit_ratio(model, knotted_path, limits, grid, z) == pytest.approx(4.0, rel=1e-9)
    _, _, law, scale = hold_between_nodes(
        model, knotted_path, limits, grid, z, resolve=lambda finer: None, max_splits=0
    )
    assert scale == pytest.approx(2.0, rel=1e-8)
    assert peak_limit_ratio(model, knotted_path, limits, grid, z / scale**2) == pytest.approx(1.0, abs=1e-8)
    assert law.T == pytest.approx(2.0 * piecewise_z(grid, z).T, rel=1e-8)


@pytest.mark.parametrize("limits", [ACCEL, VELOCITY], ids=["accel", "velocity"])
def test_as_fast_as_toppra(model: SliderPusher, path: BSplinePath, limits: Limits) -> None:
    grid = np.linspace(*path.domain, 801)
    res = optimal_timing(model, path, limits, grid=grid).raise_if_failed()
    exact = _toppra_duration(_ExactJointPath(model, path), grid, limits)
    sampled = _toppra_duration(_sampled_joint_path(model, path, grid), grid, limits)
    # the same discretised problem: toppra backs off by 1e-4 per step, so it is a hair slower
    assert res.T <= exact * (1 + 1e-9)
    assert res.T == pytest.approx(exact, rel=2e-4)
    # toppra's own spline through sampled q (no use of our derivatives)
    assert res.T <= sampled * 1.005
    assert res.T == pytest.approx(sampled, rel=5e-3)


# --------------------------------------------------------------------------------------------
# 4. end conditions, monotone time, failures


@pytest.mark.parametrize("limits", [VELOCITY, ACCEL], ids=["velocity", "accel"])
def test_rest_to_rest_and_monotone(model: SliderPusher, path: BSplinePath, limits: Limits) -> None:
    res = optimal_timing(model, path, limits, n_grid=300)
    assert isinstance(res, TimingResult) and res.success
    assert res.status == ("optimal" if res.certified else "uncertified")
    assert res.z[0] == 0.0 and res.z[-1] == 0.0 and np.all(res.z[1:-1] > 0)
    assert res.active[0] == res.active[-1] == "rest"
    assert res.grid.shape == res.z.shape == (301,) and res.tau_ddot.shape == (300,)
    assert_allclose(res.tau_ddot, np.diff(res.z) / (2 * np.diff(res.grid)))
    assert res.time_law is not None and res.T == res.time_law.T and np.isfinite(res.T)
    assert np.all(np.diff(res.time_law.times) > 0)
    t = np.linspace(0.0, res.T, 5001)
    tau = res.time_law.tau(t)
    assert np.all(np.diff(tau) >= 0) and tau[0] == path.domain[0]
    assert tau[-1] == pytest.approx(path.domain[1], abs=1e-12)
    assert np.all(res.z <= res.z_max)
    assert res.wall_time > 0 and res.raise_if_failed() is res


def test_velocity_active_labels(model: SliderPusher, path: BSplinePath) -> None:
    res = optimal_timing(model, path, VELOCITY, n_grid=200)
    v = res.unit_inputs[:, 2] ** 2 / VELOCITY.max_speed**2
    w = res.unit_inputs[:, 3] ** 2 / VELOCITY.max_turn_rate**2
    expected = np.where(v >= w, "speed", "turn_rate")[1:-1]
    assert list(res.active[1:-1]) == list(expected)


def test_reversing_path_requires_pulling(model: SliderPusher) -> None:
    """Up a line and back down: at the cusp the slider would have to be pulled (v_n < 0)."""
    back_and_forth = TrigonometricPath(
        np.array([1.0]), np.array([[0.0, 0.0]]), np.array([[0.1, 1.0]]), np.zeros(2), (0.3, 2.9)
    )
    for limits in (VELOCITY, ACCEL):
        res = optimal_timing(model, back_and_forth, limits, n_grid=100)
        assert not res.success and res.status == "requires_pulling"
        assert "v_n < 0" in res.message and res.time_law is None and res.T == np.inf
        with pytest.raises(InfeasibleError, match="requires_pulling"):
            res.raise_if_failed()
    # a grid node exactly on the cusp: zeta' = 0 there
    on_cusp = np.concatenate([np.linspace(0.3, np.pi / 2, 20), np.linspace(np.pi / 2, 2.9, 21)[1:]])
    res = optimal_timing(model, back_and_forth, VELOCITY, grid=on_cusp)
    assert not res.success and res.status == "singular_path" and "zeta' = 0" in res.message


# --------------------------------------------------------------------------------------------
# 5. between-node check


@pytest.mark.parametrize("limits", [VELOCITY, ACCEL], ids=["velocity", "accel"])
def test_check_finds_violations_on_coarse_grids(
    model: SliderPusher, path: BSplinePath, limits: Limits
) -> None:
    coarse = check_timing(model, path, limits, optimal_timing(model, path, limits, n_grid=15))
    fine = check_timing(model, path, limits, optimal_timing(model, path, limits, n_grid=600))
    assert not coarse.ok and coarse.violating_cells.size > 0 and coarse.worst > 1.01
    assert fine.worst - 1 < 0.05 * (coarse.worst - 1)
    assert fine.violating_cells.size / 600 < coarse.violating_cells.size / 15
    assert coarse.tau.shape == (15, 11) and set(coarse.ratios) == set(coarse.max_ratio)
    # the worst sample of the coarse grid lies inside a violating cell
    k = int(np.argmax(np.max(np.stack(list(coarse.ratios.values())), axis=(0, 2))))
    assert k in coarse.violating_cells


def test_check_accepts_time_law_and_scaled_limits(model: SliderPusher, path: BSplinePath) -> None:
    res = optimal_timing(model, path, VELOCITY, n_grid=200)
    assert res.time_law is not None
    direct = check_timing(model, path, VELOCITY, res.time_law)
    assert direct.max_ratio == check_timing(model, path, VELOCITY, res).max_ratio
    slower = piecewise_z(res.grid, 0.9 * res.z)  # 5% below the limits at the nodes
    assert check_timing(model, path, VELOCITY, slower, rtol=0.0).ok


# --------------------------------------------------------------------------------------------
# validation


def test_validation_messages(model: SliderPusher, path: BSplinePath) -> None:
    with pytest.raises(InvalidInputError, match="max_speed: expected a finite number > 0"):
        Limits(-1.0, 1.0)
    with pytest.raises(InvalidInputError, match="max_angular_accel: expected a finite number > 0"):
        Limits(1.0, 1.0, 1.0, 0.0)
    with pytest.raises(InvalidInputError, match="limits: expected a Limits"):
        optimal_timing(model, path, (1.0, 1.0))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="scheme: expected 'interpolation' or 'collocation'"):
        optimal_timing(model, path, ACCEL, scheme="trapezoid")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="n_grid: expected an integer >= 2"):
        optimal_timing(model, path, VELOCITY, n_grid=1)
    lo, hi = path.domain
    with pytest.raises(InvalidInputError, match="grid: expected nodes from"):
        optimal_timing(model, path, VELOCITY, grid=np.linspace(lo, 0.5 * hi, 10))
    with pytest.raises(InvalidInputError, match="grid: expected at least 3 increasing nodes"):
        optimal_timing(model, path, VELOCITY, grid=[lo, hi, 0.5 * hi])
    res = optimal_timing(model, path, VELOCITY, n_grid=10)
    with pytest.raises(InvalidInputError, match="refine: expected an integer >= 1"):
        check_timing(model, path, VELOCITY, res, refine=0)
    with pytest.raises(InvalidInputError, match="rtol: expected a number >= 0"):
        check_timing(model, path, VELOCITY, res, rtol=-1.0)
    with pytest.raises(InvalidInputError, match="timing: expected a TimingResult or PiecewiseZTimeLaw"):
        check_timing(model, path, VELOCITY, res.z)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="side: expected 'right' or 'left'"):
        unit_rate_inputs(model, path, [0.5], side="middle")  # type: ignore[arg-type]
    line = TrigonometricPath(
        np.array([1.0]), np.zeros((1, 2)), np.array([[0.0, 1.0]]), np.zeros(2), (0.0, 3.0)
    )
    with pytest.raises(InvalidInputError, match="expected a nonzero speed"):
        unit_rate_inputs(model, line, [np.pi / 2])
    failed = optimal_timing(model, line, VELOCITY, grid=[0, 0.5, 1, np.pi / 2, 2, 2.5, 3])
    assert failed.status == "singular_path"
    with pytest.raises(InvalidInputError, match="timing: expected a successful TimingResult"):
        check_timing(model, line, VELOCITY, failed)


@pytest.mark.parametrize(
    "limits",
    [Limits(2.0, 1.5, max_accel=1.0), Limits(2.0, 1.5, max_angular_accel=2.0)],
    ids=["accel-only", "angular-only"],
)
def test_single_acceleration_limit(model: SliderPusher, path: BSplinePath, limits: Limits) -> None:
    res = optimal_timing(model, path, limits, n_grid=400, polish=True).raise_if_failed()
    both = optimal_timing(model, path, ACCEL, n_grid=400, polish=True)  # exact optima: comparable
    velocity = optimal_timing(model, path, VELOCITY, n_grid=400)
    assert velocity.T < res.T <= both.T * (1 + 1e-9)
    check = check_timing(model, path, limits, res, refine=1, rtol=0.0)
    assert check.worst <= 1 + 1e-9 and set(check.ratios) == {
        "speed",
        "turn_rate",
        *(["accel"] if limits.max_accel else ["angular_accel"]),
    }


@pytest.mark.parametrize("n_grid", [8, 64, 256])
def test_reachable_sets_bound_the_greedy_profiles_loss(
    model: SliderPusher, path: BSplinePath, n_grid: int
) -> None:
    """The uncertified greedy profile's ``optimality_gap`` bounds its true loss to the optimum,
    and a tolerance above that bound keeps the greedy profile, reported optimal."""
    greedy = optimal_timing(model, path, ACCEL, n_grid=n_grid)
    exact = optimal_timing(model, path, ACCEL, n_grid=n_grid, polish=True)
    if greedy.certified or greedy.method != "reachability":
        pytest.skip("the greedy pass is certified (or stalled) on this grid")
    loss = 1.0 - exact.T / greedy.T
    assert 0.0 <= loss <= greedy.optimality_gap + 1e-12
    assert greedy.status == "uncertified" and "not certified" in greedy.message
    kept = optimal_timing(
        model, path, ACCEL, n_grid=n_grid, polish=True, gap_tolerance=2.0 * greedy.optimality_gap
    )
    assert kept.method == "reachability" and kept.status == "optimal" and kept.T == greedy.T
    assert "within" in kept.message


def test_fastest_timing_splits_cells_instead_of_slowing_everywhere(model: SliderPusher) -> None:
    """Between-node peaks removed by splitting cells: the limits hold on a dense check, and T
    is no longer than with the uniform scaling alone."""
    path = BSplinePath.from_waypoints([[0, 0], [0, 1], [1, 2], [2, 2], [3, 3], [3, 4]])
    limits = Limits(2.0, 1.5)
    uniform, law_u, scale_u = fastest_timing(model, path, limits, n_grid=40, max_splits=0)
    split, law_s, scale_s = fastest_timing(model, path, limits, n_grid=40)
    assert law_u is not None and law_s is not None and scale_u > 1.0
    assert split.grid.size > uniform.grid.size and scale_s <= scale_u
    assert law_s.T <= law_u.T
    check = check_timing(model, path, limits, law_s, refine=40, rtol=1e-9)
    assert check.ok


def test_peak_search_on_a_saturated_timing_matches_dense_sampling(
    model: SliderPusher, knotted_path: BSplinePath
) -> None:
    """The optimum under acceleration limits saturates a limit on many cells, so many cells
    start a search; those whose peak cannot pass the worst drop out as their brackets
    shrink. The peak is still that of a dense sampling (knots included, from both sides)."""
    grid = np.linspace(*knotted_path.domain, 61)
    res = optimal_timing(model, knotted_path, ACCEL, grid=grid).raise_if_failed()
    assert res.time_law is not None
    z = res.time_law.z
    lo, hi = knotted_path.domain
    knots = knotted_path.breakpoints()
    tau = np.concatenate([np.linspace(lo, hi, 400001), knots - 1e-10, knots + 1e-10])
    dense = limit_ratios(model, knotted_path, ACCEL, grid, z, np.clip(tau, lo, hi))
    samples = limit_ratios(model, knotted_path, ACCEL, grid, z, np.linspace(lo, hi, 60 * 16 + 1))
    assert np.mean(samples >= 0.99) > 0.25  # saturated: 33% of the samples within 1% of a limit
    peak = peak_limit_ratio(model, knotted_path, ACCEL, grid, z)
    assert peak == pytest.approx(float(dense.max()), rel=1e-7)


def test_velocity_excess_between_nodes_is_removed_cell_by_cell(
    model: SliderPusher, path: BSplinePath
) -> None:
    """With velocity limits only, z is lowered at the nodes of the cells that exceed a limit
    between them: every limit then holds on a dense sampling, nodes away from those cells
    keep their z (but for the uniform scaling of what the samples missed, here 7e-7), and
    the push is faster than after the uniform scaling alone."""
    res = optimal_timing(model, path, VELOCITY, n_grid=60).raise_if_failed()
    grid, z = res.grid, res.z
    assert peak_limit_ratio(model, path, VELOCITY, grid, z) > 1.0 + 1e-4  # exceeded between nodes

    def hold(passes: int) -> tuple[PiecewiseZTimeLaw, float]:
        _, _, law, scale = hold_between_nodes(
            model, path, VELOCITY, grid, z, resolve=lambda finer: None, max_splits=0, local_passes=passes
        )
        return law, scale

    (local, s_local), (uniform, s_uniform) = hold(3), hold(0)
    for law in (local, uniform):
        assert check_timing(model, path, VELOCITY, law, refine=400, rtol=1e-9).ok
    assert local.T == pytest.approx(s_local * piecewise_z(grid, z).T, rel=1e-12)
    assert 1.0 < s_local < s_uniform and local.T < uniform.T
    dense = np.linspace(grid[0], grid[-1], 200 * grid.size)
    over = np.unique(
        np.searchsorted(grid, dense[limit_ratios(model, path, VELOCITY, grid, z, dense) > 1.0]) - 1
    )
    near = np.isin(np.arange(grid.size), np.concatenate([over, over + 1]))
    assert 0 < near.sum() < grid.size - 2
    assert np.all(local.z[~near] >= z[~near] * (1.0 - 1e-5))
    assert np.all(local.z[near & (z > 0.0)] < z[near & (z > 0.0)] * (1.0 - 1e-5))
