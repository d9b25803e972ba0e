"""Flat maps (flatness.py): closed cases, the inverse map, invariance, chain rule, table."""

from __future__ import annotations

import functools
import math

import casadi
import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import Chebyshev, Polynomial
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

import flatpush as fp
from flatpush.flatness import (
    INPUT_NAMES,
    STATE_NAMES,
    flat_expressions,
    flat_from_states,
    states_inputs_along_path,
    states_inputs_from_flat,
    tau_derivatives_from_z,
    time_derivatives_from_path,
)
from flatpush.paths import BSplinePath, FlatPath, example_path, figure_eight_path
from flatpush.timing import path_time

S = {name: i for i, name in enumerate(STATE_NAMES)}
U = {name: i for i, name in enumerate(INPUT_NAMES)}
ANGLES = [S["theta_s"], S["theta_p"]]


def _wrap(angle: npt.ArrayLike) -> np.ndarray:
    """Angle into (-pi, pi]: compare headings modulo 2 pi."""
    return np.angle(np.exp(1j * np.asarray(angle)))


def _assert_states_equal(got: np.ndarray, want: np.ndarray, atol: float) -> None:
    lin = [i for i in range(7) if i not in ANGLES]
    assert_allclose(got[..., lin], want[..., lin], rtol=0, atol=atol)
    assert_allclose(_wrap(got[..., ANGLES] - want[..., ANGLES]), 0.0, rtol=0, atol=atol)


def _line(direction: float, speed: float, origin: tuple[float, float] = (0.3, -1.2)) -> np.ndarray:
    d = np.zeros((5, 2))
    d[0] = origin
    d[1] = speed * np.array([-math.sin(direction), math.cos(direction)])
    return d


# --- closed cases ------------------------------------------------------------------------


@pytest.mark.parametrize("direction", [0.0, 0.4, 1.9, 3.0, -0.4, -1.9, -3.0, math.pi])
@pytest.mark.parametrize("speed", [0.1, 2.5])
def test_straight_line(square_model: fp.SliderPusher, direction: float, speed: float) -> None:
    m = square_model
    x, u = states_inputs_from_flat(m, _line(direction, speed))
    assert x[S["c"]] == 0.0
    assert u[U["v_t"]] == pytest.approx(0.0, abs=1e-15)
    assert u[U["v_n"]] == pytest.approx(speed, rel=1e-14)
    assert u[U["v_p"]] == pytest.approx(speed, rel=1e-14)
    assert u[U["omega_p"]] == pytest.approx(0.0, abs=1e-15)
    assert _wrap(x[S["theta_s"]] - direction) == pytest.approx(0.0, abs=1e-14)
    assert _wrap(x[S["theta_p"]] - direction) == pytest.approx(0.0, abs=1e-14)
    # the pusher sits alpha behind the slider's centroid
    behind = np.array([0.3, -1.2]) - m.alpha * np.array([-math.sin(direction), math.cos(direction)])
    assert_allclose(x[[S["x_p"], S["y_p"]]], behind, atol=1e-14)


@pytest.mark.parametrize("ccw", [True, False])
@pytest.mark.parametrize(("radius", "speed", "phase"), [(1.5, 0.8, 0.7), (0.7, 2.0, -2.5), (4.0, 0.3, 3.0)])
def test_circle(square_model: fp.SliderPusher, radius: float, speed: float, phase: float, ccw: bool) -> None:
    m = square_model
    sign = 1.0 if ccw else -1.0
    # zeta(t) = R (cos phi, sin phi), phi = phase + s w t, s = +-1 (counter-)clockwise at speed V
    w = sign * speed / radius
    d = np.array(
        [
            radius * w**k * np.array([math.cos(phase + k * math.pi / 2), math.sin(phase + k * math.pi / 2)])
            for k in range(5)
        ]
    )
    # sanity of the construction: speed and position
    assert np.hypot(*d[1]) == pytest.approx(speed)
    assert np.hypot(*d[0]) == pytest.approx(radius)
    x, u = states_inputs_from_flat(m, d)
    beta2 = m.beta**2
    assert x[S["c"]] == pytest.approx(sign * beta2 / radius, rel=1e-13)
    assert u[U["v_n"]] == pytest.approx((1 + beta2 / radius**2) * speed, rel=1e-13)
    assert u[U["v_t"]] == pytest.approx(sign * m.alpha * speed / radius, rel=1e-12)
    assert u[U["v_p"]] == pytest.approx(math.hypot(m.alpha * speed / radius, (1 + beta2 / radius**2) * speed))
    assert u[U["omega_p"]] == pytest.approx(sign * speed / radius, rel=1e-12)
    heading = math.atan2(-d[1, 0], d[1, 1])
    assert _wrap(x[S["theta_s"]] - heading) == pytest.approx(0.0, abs=1e-14)
    assert _wrap(x[S["theta_p"]] - heading - math.atan2(-u[0], u[1])) == pytest.approx(0.0, abs=1e-14)
    assert_allclose(x[[S["x_p"], S["y_p"]]], m.pusher_position(x[:4]), atol=1e-14)


@pytest.mark.parametrize("heading", [0.5, 2.5, -2.5, -0.5])  # one per quadrant
def test_theta_s_uses_atan2_in_all_quadrants(heading: float) -> None:
    """correction 1: theta_s = atan2(-xdot, ydot); the paper's -arctan(xdot / ydot) is off by pi
    where ydot < 0."""
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    d = _line(heading, 1.3)
    x, _ = states_inputs_from_flat(m, d)
    assert x[S["theta_s"]] == pytest.approx(heading, abs=1e-14)
    paper = -math.atan(d[1, 0] / d[1, 1])
    if d[1, 1] < 0:
        assert abs(_wrap(paper - heading)) == pytest.approx(math.pi, abs=1e-12)
    else:
        assert paper == pytest.approx(heading, abs=1e-14)


@pytest.mark.parametrize("number", [1, 2, 3])
def test_theta_s_is_the_direction_of_motion_along_example_paths(number: int) -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    p = example_path(number)
    traj = fp.trajectory_from_path(m, p, path_time(p), n=2001)
    assert traj.tau is not None
    vel = p(traj.tau, 1)
    unit = vel / np.hypot(vel[:, 0], vel[:, 1])[:, None]
    assert_allclose(np.column_stack([-np.sin(traj.theta_s), np.cos(traj.theta_s)]), unit, atol=1e-13)
    # the trajectory's angles are unwrapped (continuous)
    assert np.max(np.abs(np.diff(traj.theta_s))) < 0.1
    assert np.max(np.abs(np.diff(traj.theta_p))) < 0.1
    if number == 1:
        # the ellipse turns through every direction, and the paper's formula fails on about half
        paper = -np.arctan(vel[:, 0] / vel[:, 1])
        off = np.abs(_wrap(paper - traj.theta_s)) > 1.0
        assert 0.3 < off.mean() < 0.7


def test_pusher_pose_identities(square_model: fp.SliderPusher) -> None:
    m = square_model
    p = example_path(3)
    tau = np.linspace(*p.domain, 401)
    x, u = states_inputs_along_path(m, p.derivatives(tau), np.ones_like(tau))
    assert_allclose(x[:, [S["x_p"], S["y_p"]]], m.pusher_position(x[:, :4]), atol=1e-13)
    assert_allclose(u[:, U["v_p"]] ** 2, u[:, U["v_t"]] ** 2 + u[:, U["v_n"]] ** 2, rtol=1e-13)
    assert_allclose(_wrap(x[:, S["theta_p"]] - m.pusher_heading(x[:, :4], u[:, :2])), 0.0, atol=1e-13)
    # c = beta^2 kappa (signed curvature of the slider path)
    assert_allclose(x[:, S["c"]], m.beta**2 * p.curvature(tau), rtol=1e-12, atol=1e-14)


def test_v_n_where_c_vanishes(square_model: fp.SliderPusher) -> None:
    """correction 3: v_n = (beta^2 + c^2) |zeta dot| / beta^2 stays finite where c = 0 (the
    lemniscate's inflection points), where the appendix form (beta^2 + c^2) thetadot / c is 0/0."""
    m = square_model
    p = example_path(2)
    t = np.array([0.25 * 20.0, 0.75 * 20.0])  # wt = pi/2, 3 pi/2: inflection at the origin
    x, u = states_inputs_along_path(m, p.derivatives(t), np.ones(2))
    assert_allclose(x[:, S["c"]], 0.0, atol=1e-15)
    speed = p.speed(t)
    assert np.all(np.isfinite(u))
    assert_allclose(u[:, U["v_n"]], speed, rtol=1e-14)
    tt = np.linspace(0, 20, 1001)
    x, u = states_inputs_along_path(m, p.derivatives(tt), np.ones_like(tt))
    c = x[:, S["c"]]
    assert_allclose(u[:, U["v_n"]], (m.beta**2 + c**2) * p.speed(tt) / m.beta**2, rtol=1e-13)


def test_at_rest_states_defined_inputs_zero(square_model: fp.SliderPusher) -> None:
    p = example_path(1)
    tau = np.linspace(0, 20, 11)
    x1, u1 = states_inputs_along_path(square_model, p.derivatives(tau), np.ones_like(tau))
    x0, u0 = states_inputs_along_path(square_model, p.derivatives(tau), np.zeros_like(tau))
    assert_allclose(x0, x1, rtol=0, atol=0)
    assert np.all(u0 == 0.0)
    assert np.all(u1[:, U["v_n"]] > 0)


# --- the trajectory along a path against finite differences ------------------------------


def _ddt(f: np.ndarray, dt: float) -> np.ndarray:
    """Fourth-order central difference on samples 2..n-3."""
    return (f[:-4] - 8 * f[1:-3] + 8 * f[3:-1] - f[4:]) / (12 * dt)


@pytest.fixture(scope="module")
def dense_trajectory() -> tuple[fp.SliderPusher, fp.Trajectory]:
    m = fp.SliderPusher(1.0, 1.0, 0.2, "limit_surface")
    p = example_path(3)
    return m, fp.trajectory_from_path(m, p, path_time(p), n=20001)


def test_pusher_velocity_by_finite_differences(
    dense_trajectory: tuple[fp.SliderPusher, fp.Trajectory],
) -> None:
    """correction 2: (xdot_p, ydot_p) = v_p (-sin theta_p, cos theta_p)."""
    _, tr = dense_trajectory
    dt = tr.t[1] - tr.t[0]
    vx, vy = _ddt(tr.x_p, dt), _ddt(tr.y_p, dt)
    inner = slice(2, -2)
    assert_allclose(vx, -tr.v_p[inner] * np.sin(tr.theta_p[inner]), atol=1e-8)
    assert_allclose(vy, tr.v_p[inner] * np.cos(tr.theta_p[inner]), atol=1e-8)


def test_turn_rates_by_finite_differences(dense_trajectory: tuple[fp.SliderPusher, fp.Trajectory]) -> None:
    m, tr = dense_trajectory
    dt = tr.t[1] - tr.t[0]
    inner = slice(2, -2)
    assert_allclose(_ddt(tr.theta_p, dt), tr.omega_p[inner], atol=1e-8)
    rates = m.dynamics(tr.slider_states, tr.contact_inputs)
    assert_allclose(_ddt(tr.theta_s, dt), rates[inner, 2], atol=1e-8)
    assert_allclose(_ddt(tr.c, dt), rates[inner, 3], atol=1e-8)
    assert_allclose(_ddt(tr.x_s, dt), rates[inner, 0], atol=1e-8)
    assert_allclose(_ddt(tr.y_s, dt), rates[inner, 1], atol=1e-8)


# --- the inverse map ---------------------------------------------------------------------


@pytest.mark.parametrize("number", [1, 3])
def test_flat_from_states_inverts_the_map(square_model: fp.SliderPusher, number: int) -> None:
    m = square_model
    p = example_path(number)
    t = np.array([1.3, 6.1, 10.0, 14.7, 18.2])
    h = 1e-3

    def contact(tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, u = states_inputs_along_path(m, p.derivatives(tt), np.ones_like(tt))
        return x, u

    x, u = contact(t)
    stencil = [contact(t + k * h)[1][:, :2] for k in (-2, -1, 1, 2)]
    rates = (stencil[0] - 8 * stencil[1] + 8 * stencil[2] - stencil[3]) / (12 * h)
    ref = p.derivatives(t, up_to=2)
    out = flat_from_states(m, x[:, :4], u[:, :2], rates)
    assert out.shape == (3, 5, 2)
    assert_allclose(out, ref, rtol=0, atol=1e-9)
    short = flat_from_states(m, x[:, :4], u[:, :2])
    assert short.shape == (2, 5, 2)
    assert_allclose(short, ref[:2], rtol=0, atol=1e-13)
    # the model's own pusher inputs agree with the flat omega_p and v_p
    assert_allclose(m.pusher_inputs(x[:, :4], u[:, :2], rates), u[:, 2:], rtol=0, atol=1e-9)


# --- one formula, two backends -----------------------------------------------------------


def test_casadi_form_agrees_with_numpy(rng: np.random.Generator) -> None:
    beta, alpha = 0.38, 0.7
    syms = [(casadi.SX.sym(f"x{k}"), casadi.SX.sym(f"y{k}")) for k in range(5)]
    expr = flat_expressions(syms, beta, alpha, ops=casadi)
    names = [*STATE_NAMES, *INPUT_NAMES, "speed", "kappa", "thetadot_s"]
    flat_in = [s for pair in syms for s in pair]
    fun = casadi.Function("flat", flat_in, [expr[k] for k in names])
    n = 40
    vals = rng.normal(size=(5, 2, n)) * np.array([2.0, 1.0, 1.0, 1.0, 1.0])[:, None, None]
    num = flat_expressions([(vals[k, 0], vals[k, 1]) for k in range(5)], beta, alpha, ops=np)
    outs = fun(*[vals[k, j] for k in range(5) for j in range(2)])
    for name, sym_val in zip(names, outs, strict=True):
        got = np.asarray(sym_val, dtype=float).ravel()
        want = np.asarray(num[name], dtype=float)
        if name in ("theta_s", "theta_p"):
            assert_allclose(_wrap(got - want), 0.0, atol=1e-12, err_msg=name)
        else:
            assert_allclose(got, want, rtol=1e-10, atol=1e-12, err_msg=name)


# --- Theorem 2 and correction 4: invariance under reparametrisation ---------------------------


@functools.cache
def _invariance_path(which: str) -> FlatPath:
    return figure_eight_path() if which == "eight" else example_path(int(which), T=20.0)


def _warp(coeffs: list[float], s: np.ndarray) -> list[np.ndarray]:
    """g(s) = s + sum a_k sin(k pi s) / (k pi) and its derivatives of order 1..4 (g' > 0)."""
    out = [s.copy(), np.ones_like(s), np.zeros_like(s), np.zeros_like(s), np.zeros_like(s)]
    for k, a in enumerate(coeffs, start=1):
        w = k * math.pi
        out[0] += a * np.sin(w * s) / w
        out[1] += a * np.cos(w * s)
        out[2] += -a * w * np.sin(w * s)
        out[3] += -a * w**2 * np.cos(w * s)
        out[4] += a * w**3 * np.sin(w * s)
    return out


@settings(max_examples=30, deadline=None)
@given(
    which=st.sampled_from(["1", "2", "3", "eight"]),
    beta=st.sampled_from(["uniform", "limit_surface"]),
    coeffs=st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
    duration=st.floats(0.5, 60.0),
    other_rate=st.floats(1e-3, 1e3),
)
def test_states_invariant_inputs_linear_in_tau_dot(
    which: str, beta: str, coeffs: list[float], duration: float, other_rate: float
) -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2, beta)
    path = _invariance_path(which)
    lo, hi = path.domain
    span = hi - lo
    s = np.linspace(0.0, 1.0, 41)
    g = _warp(coeffs, s)
    assert np.all(g[1] > 0)
    tau = np.clip(lo + span * g[0], lo, hi)
    tau_derivs = np.stack([span * g[k] / duration**k for k in (1, 2, 3, 4)])
    pd = path.derivatives(tau)
    x_t, u_t = states_inputs_from_flat(m, time_derivatives_from_path(pd, tau_derivs))
    x_geo, u_geo = states_inputs_along_path(m, pd, 1.0)
    x_any, u_any = states_inputs_along_path(m, pd, other_rate * tau_derivs[0])
    scale = max(1.0, float(np.abs(pd[0]).max()))
    _assert_states_equal(x_t, x_geo, atol=1e-9 * scale)
    _assert_states_equal(x_any, x_geo, atol=1e-12 * scale)
    expected = tau_derivs[0][:, None] * u_geo
    assert_allclose(u_t, expected, rtol=1e-9, atol=1e-9 * float(np.abs(expected).max()))
    assert_allclose(u_any, other_rate * expected, rtol=1e-12, atol=1e-14 * other_rate)


def test_time_derivatives_from_path_exact_for_polynomials() -> None:
    """Chain rule to order 4 against exact polynomial composition zeta(tau(t))."""
    waypoints: list[list[float]] = [[0, 0], [1, 0.5], [2, 1], [2.5, 2], [2, 3], [1, 3.2]]
    path = BSplinePath.from_waypoints(waypoints)
    assert path.breakpoints().size == 2  # one polynomial piece of degree 5
    grid = np.linspace(0.0, 1.0, 31)
    px = Polynomial.fit(grid, path(grid)[:, 0], 5, domain=[0, 1], window=[0, 1])
    py = Polynomial.fit(grid, path(grid)[:, 1], 5, domain=[0, 1], window=[0, 1])
    q = Polynomial([0.05, 0.3, 0.4, 0.2])  # tau(t), increasing on [0, 1]
    cx, cy = px(q), py(q)
    t = np.linspace(0.0, 1.0, 9)
    tau_derivs = np.stack([q.deriv(k)(t) for k in (1, 2, 3, 4)])
    got = time_derivatives_from_path(path.derivatives(q(t)), tau_derivs)
    want = np.stack(
        [
            np.column_stack([cx.deriv(k)(t), cy.deriv(k)(t)]) if k else np.column_stack([cx(t), cy(t)])
            for k in range(5)
        ]
    )
    assert_allclose(got, want, rtol=1e-9, atol=1e-9)


# --- correction 5: derivatives of tau from z = tau_dot^2 ------------------------------------


def test_tau_derivatives_from_z_against_the_ode() -> None:
    def z(tau: np.ndarray) -> np.ndarray:
        return 1.0 + 0.5 * np.sin(3.0 * tau)

    t_end = 4.0
    sol = solve_ivp(
        lambda t, y: np.sqrt(z(y)),
        (0.0, t_end),
        [0.2],
        method="DOP853",
        rtol=1e-13,
        atol=1e-14,
        dense_output=True,
    )
    assert sol.success
    nodes = 0.5 * t_end * (1 + np.cos(np.pi * (np.arange(241) + 0.5) / 241))
    cheb = Chebyshev.fit(nodes, sol.sol(nodes)[0], 90, domain=[0.0, t_end])
    t = np.linspace(0.4, 3.6, 17)
    numeric = np.stack([cheb.deriv(k)(t) for k in (1, 2, 3, 4)])
    tau = sol.sol(t)[0]
    dz, ddz, v = 1.5 * np.cos(3 * tau), -4.5 * np.sin(3 * tau), -13.5 * np.cos(3 * tau)
    closed = tau_derivatives_from_z(z(tau), dz, ddz, v)
    assert closed.shape == (4, t.size)
    scale = np.abs(numeric).max(axis=1, keepdims=True)
    assert_allclose(closed, numeric, rtol=0, atol=1e-5 * scale.max())
    assert np.all(np.abs(closed - numeric) <= 1e-5 * scale)
    # the paper's fourth derivative z v/2 + z''/4 (factor z' dropped) is wrong
    paper = 0.5 * z(tau) * v + 0.25 * ddz
    assert np.max(np.abs(paper - numeric[3])) > 0.5
    assert np.max(np.abs(closed[3] - numeric[3])) < 1e-3 * np.max(np.abs(paper - numeric[3]))


# --- the example table of docs/corrections.md ------------------------------------------------------

# (path, beta) -> ranges of c, v_n, v_p, omega_p; "+-x" means [-x, x]
EXAMPLE_TABLE = {
    (1, "uniform"): [(0.0417, 0.3333), (0.4608, 0.6349), (0.4885, 0.7310), (0.0039, 0.9860)],
    (1, "limit_surface"): [(0.0366, 0.2928), (0.4509, 0.6341), (0.4858, 0.7058), (0.0083, 0.9493)],
    (2, "uniform"): [(-0.3992, 0.3992), (0.6118, 0.8886), (0.6383, 1.2003), (-1.8893, 1.8893)],
    (2, "limit_surface"): [(-0.3506, 0.3506), (0.6012, 0.8886), (0.6352, 1.1488), (-1.7910, 1.7910)],
}


@pytest.mark.parametrize(("number", "beta"), list(EXAMPLE_TABLE))
def test_example_table(number: int, beta: str) -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2, beta)
    p = example_path(number, T=20.0)
    tr = fp.trajectory_from_path(m, p, path_time(p), n=20001)
    columns = [tr.c, tr.v_n, tr.v_p, tr.omega_p]
    for (lo, hi), col, name in zip(
        EXAMPLE_TABLE[number, beta], columns, ["c", "v_n", "v_p", "omega_p"], strict=True
    ):
        assert col.min() == pytest.approx(lo, abs=1e-4), name
        assert col.max() == pytest.approx(hi, abs=1e-4), name
    if number == 1:
        # the ellipse (2 cos, sin): kappa in [1/4, 2], so c in beta^2 [1/4, 2]
        assert tr.c.min() == pytest.approx(m.beta**2 / 4, rel=1e-6)
        assert tr.c.max() == pytest.approx(2 * m.beta**2, rel=1e-6)


# --- documented contract of the angle range ----------------------------------------------


def test_theta_p_in_documented_range() -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    p = example_path(1)
    tau = np.linspace(0, 20, 2001)
    x, _ = states_inputs_along_path(m, p.derivatives(tau), np.ones_like(tau))
    assert np.all((x[:, ANGLES] > -math.pi) & (x[:, ANGLES] <= math.pi))
