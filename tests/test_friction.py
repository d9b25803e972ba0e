"""Friction at the contact: the motion cone against the limit surface, the modes, mu = 0."""

from __future__ import annotations

import types
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flatpush.friction import MODES, SLIDE_DOWN, SLIDE_UP, STICK, cone_edges, contact_mode, friction_rates
from flatpush.model import dk_rates

CASADI_OPS = types.SimpleNamespace(sin=ca.sin, cos=ca.cos, where=ca.if_else)


def _twist_of_force(fx: float, fy: float, c: float, h: float, beta: float) -> np.ndarray:
    """The body twist (v_x, v_y, omega) of a force at the contact point (c, -h), from the
    gradient of the ellipsoidal limit surface ``f_x^2 + f_y^2 + (m / beta)^2 = const``."""
    m = c * fy - (-h) * fx  # p x f
    return np.array([fx, fy, m / beta**2])


def _contact_velocity(twist: np.ndarray, c: float, h: float) -> np.ndarray:
    """The slider's material point at (c, -h) under a body twist."""
    vx, vy, w = twist
    return np.array([vx - w * (-h), vy + w * c])


@pytest.mark.parametrize("seed", range(5))
def test_cone_edges_against_the_limit_surface(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(20):
        c, h = rng.uniform(-0.4, 0.4), rng.uniform(0.05, 0.5)
        beta, mu = rng.uniform(0.1, 0.6), rng.uniform(0.0, 0.9)
        top, bottom = cone_edges(c, h, beta, mu)
        for sign, gamma in ((1.0, top), (-1.0, bottom)):
            u = _contact_velocity(_twist_of_force(sign * mu, 1.0, c, h, beta), c, h)
            assert u[0] / u[1] == pytest.approx(gamma, rel=1e-12, abs=1e-12)
        assert bottom <= top


def test_modes_hold_their_conditions() -> None:
    """Sticking moves the slider's contact point with the pusher's, by a force inside the
    cone; sliding puts the force on the edge of its slip's side and lets the pusher slip."""
    rng = np.random.default_rng(7)
    beta, h, r, mu = 0.3, 0.2, 0.05, 0.4
    n = 400
    theta, c = rng.uniform(-np.pi, np.pi, n), rng.uniform(-0.25, 0.25, n)
    v_n, v_t, spin = rng.uniform(0.05, 1.0, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-2.0, 2.0, n)
    xdot, ydot, omega, cdot = friction_rates(theta, c, v_t, v_n, spin, beta, h, r, mu)
    # the body twist, and the force it is parallel to (the limit surface's gradient)
    vx = np.cos(theta) * xdot + np.sin(theta) * ydot
    vy = -np.sin(theta) * xdot + np.cos(theta) * ydot
    np.testing.assert_allclose(omega * beta**2, c * vy + h * vx, atol=1e-12)  # omega beta^2 = p x v
    w_t = v_t - r * spin
    top, bottom = cone_edges(c, h, beta, mu)
    mode = contact_mode(w_t, v_n, top, bottom)
    assert {MODES[k] for k in np.unique(mode)} == set(MODES)
    u_t, u_n = vx + omega * h, vy + omega * c
    np.testing.assert_allclose(u_n, v_n, atol=1e-12)  # contact kept in every mode
    stick = mode == STICK
    np.testing.assert_allclose(u_t[stick], w_t[stick], atol=1e-12)
    assert np.all(np.abs(vx[stick]) <= mu * vy[stick] * (1 + 1e-12))
    for code, sign in ((SLIDE_UP, 1.0), (SLIDE_DOWN, -1.0)):
        on = mode == code
        np.testing.assert_allclose(vx[on], sign * mu * vy[on], atol=1e-12)
        assert np.all(sign * (w_t[on] - u_t[on]) > 0.0)  # the pusher slips on the edge's side
    # the offset follows the pusher's centre along the face, in the slider's frame
    np.testing.assert_allclose(cdot, v_t - vx - (h + r) * omega, atol=1e-12)


def test_modes_join_continuously_at_the_cone() -> None:
    beta, h, r, mu, c, v_n = 0.3, 0.2, 0.05, 0.4, 0.1, 0.7
    for edge in cone_edges(c, h, beta, mu):
        below, above = (
            np.array(friction_rates(0.3, c, edge * v_n + d, v_n, 0.0, beta, h, r, mu))
            for d in (-1e-12, 1e-12)
        )
        np.testing.assert_allclose(below, above, atol=1e-10)


def test_zero_friction_is_eq_dk_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    theta, c, v_t, v_n = (rng.uniform(-1, 1, 50) for _ in range(4))
    got = friction_rates(theta, c, v_t, v_n, rng.uniform(-1, 1, 50), 0.3, 0.2, 0.05, 0.0)
    want = dk_rates(theta, c, v_t, v_n, 0.3, 0.25)
    for a, b in zip(got, want, strict=True):
        assert np.array_equal(a, b)


def test_numpy_and_casadi_agree() -> None:
    x = ca.SX.sym("x", 5)
    rates = friction_rates(x[0], x[1], x[2], x[3], x[4], 0.3, 0.2, 0.05, 0.4, ops=CASADI_OPS)
    f = ca.Function("f", [x], [ca.vertcat(*rates)])
    rng = np.random.default_rng(11)
    for _ in range(50):
        v = np.array(
            [
                rng.uniform(-3, 3),
                rng.uniform(-0.25, 0.25),
                rng.uniform(-1.5, 1.5),
                rng.uniform(0.05, 1),
                rng.uniform(-2, 2),
            ]
        )
        np.testing.assert_allclose(
            np.asarray(f(v)).ravel(),
            friction_rates(v[0], v[1], v[2], v[3], v[4], 0.3, 0.2, 0.05, 0.4),
            atol=1e-12,
        )


@pytest.mark.parametrize(
    ("heading", "mode"), [(0.15, STICK), (-0.15, STICK), (1.0, SLIDE_DOWN), (-1.0, SLIDE_UP)]
)
def test_model_simulator_sticks_inside_the_cone_and_slides_outside(heading: float, mode: int) -> None:
    """The execution's simulator under friction: a push within the motion cone keeps the
    contact points together (the disk rolls along the face as the slider turns, since it
    does not spin), one beyond it slips on the side of its mode."""
    from flatpush.execution import ModelSimulator
    from flatpush.model import SliderPusher

    model = SliderPusher(0.6, 0.4, 0.05)
    sim = ModelSimulator(model, friction=0.4)
    sim.reset([0.0, 0.0, 0.0, 0.0], [0.0, -model.alpha, heading])
    dt, c, theta = 0.005, [0.0], [0.0]
    for _ in range(20):
        sim.step(0.2, 0.0, dt)
        contact = sim.contact()
        assert contact is not None
        c.append(contact)
        theta.append(float(sim.slider_pose()[2]))
    slip = np.diff(c) / dt + model.pusher_radius * np.diff(theta) / dt  # cdot + r (thetadot - omega_p)
    if mode == STICK:
        assert np.max(np.abs(slip)) < 1e-6
    else:
        sign = 1.0 if mode == SLIDE_UP else -1.0
        assert np.min(sign * slip) > 1e-3
    # and without friction the same push slides freely, whatever its angle
    free = ModelSimulator(model)
    free.reset([0.0, 0.0, 0.0, 0.0], [0.0, -model.alpha, heading])
    free.step(0.2, 0.0, 20 * dt)
    assert abs(free.contact() - c[-1]) > 1e-3  # type: ignore[operator]


def test_execute_against_friction_records_it(tmp_path: Path) -> None:
    import contextlib
    import io
    import json

    from flatpush.cli import main

    scenario = str(Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "two-blocks.yaml")

    def run(mu: str, folder: str) -> tuple[int, str]:
        err = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            code = main(["execute", scenario, "--true-friction", mu, "-o", str(tmp_path / folder)])
        return code, err.getvalue()

    code, err = run("0.5", "run")
    assert code in (0, 4), err
    record = json.loads((tmp_path / "run" / "execution.json").read_text(encoding="utf-8"))
    assert record["settings"]["friction_true"] == 0.5
    code, err = run("-1", "bad")
    assert code == 2 and "--true-friction: expected a finite number >= 0" in err
    assert not (tmp_path / "bad").exists()


def _spiral_derivatives(t: np.ndarray) -> np.ndarray:
    """zeta and four time derivatives, (5, n, 2), of an interpolating spline through a
    spiral whose curvature grows steadily (heading a t^2 at unit speed)."""
    from scipy.interpolate import make_interp_spline

    fine = np.linspace(t[0], t[-1], 801)
    heading = 0.4 * fine**2
    direction = np.column_stack([-np.sin(heading), np.cos(heading)])
    steps = 0.5 * (direction[1:] + direction[:-1]) * np.diff(fine)[:, None]
    points = np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
    spline = make_interp_spline(fine, points, k=7)
    return np.stack([spline(t, nu=k) for k in range(5)])


@pytest.mark.parametrize("mu", [0.2, 0.5])
def test_sliding_flat_map_against_simulation(mu: float) -> None:
    """A push that slides up all along: the flat map with the tilted force gives the inputs,
    and the frictional model driven by them (the disk not spinning) follows the map's states."""
    from scipy.interpolate import CubicSpline

    from flatpush.flatness import SlideMap, flat_expressions

    beta, h, r = 0.3, 0.2, 0.05
    slide = SlideMap(mu, 1, h)
    t = np.linspace(0.1, 2.0, 2001)
    derivs = _spiral_derivatives(t)
    expr = flat_expressions([(d[:, 0], d[:, 1]) for d in derivs], beta, h + r, slide=slide)
    theta, c = expr["theta_s"], expr["c"]
    # the mode holds: the pusher slips towards +x, and the contact point's velocity lies
    # beyond the motion cone's upper edge
    slip = np.gradient(c, t) + r * np.gradient(theta, t)
    assert np.min(slip[2:-2]) > 0.0
    top, _ = cone_edges(c, h, beta, mu)
    assert np.all(expr["v_t"] > top * expr["v_n"])
    v_t, v_n = CubicSpline(t, expr["v_t"]), CubicSpline(t, expr["v_n"])

    def rhs(tt: float, y: np.ndarray) -> list[float]:
        return list(friction_rates(y[2], y[3], v_t(tt), v_n(tt), 0.0, beta, h, r, mu))

    y0 = [expr["x_s"][0], expr["y_s"][0], theta[0], c[0]]
    sim = solve_ivp(rhs, (t[0], t[-1]), y0, t_eval=t, rtol=1e-10, atol=1e-12)
    want = np.column_stack([expr["x_s"], expr["y_s"], np.unwrap(theta), c])
    np.testing.assert_allclose(sim.y.T, want, atol=1e-6)


def test_sliding_flat_map_at_zero_friction_is_the_frictionless_map() -> None:
    from flatpush.flatness import SlideMap, flat_expressions

    t = np.linspace(0.1, 2.0, 101)
    pairs = [(d[:, 0], d[:, 1]) for d in _spiral_derivatives(t)]
    today = flat_expressions(pairs, 0.3, 0.25)
    for sign in (1, -1):
        sliding = flat_expressions(pairs, 0.3, 0.25, slide=SlideMap(0.0, sign, 0.2))
        for key in ("theta_s", "c", "x_p", "y_p", "v_t", "v_n", "v_p", "omega_p"):
            np.testing.assert_allclose(sliding[key], today[key], rtol=1e-12, atol=1e-12)
