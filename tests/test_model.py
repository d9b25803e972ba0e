"""The quasi-static model, eq. (dk), and the maps between contact and pusher inputs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import flatpush as fp
from flatpush.geometry import beta_limit_surface, beta_uniform, rotation_matrix
from flatpush.model import dk_rates, heading_from_x_axis, heading_to_x_axis


def _random_states_inputs(
    rng: np.random.Generator, n: int, model: fp.SliderPusher
) -> tuple[np.ndarray, np.ndarray]:
    states = np.column_stack(
        [
            rng.uniform(-3, 3, n),
            rng.uniform(-3, 3, n),
            rng.uniform(-4, 4, n),
            rng.uniform(*model.contact_range, n),
        ]
    )
    inputs = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(0.05, 2, n)])
    return states, inputs


def test_dynamics_matches_eq_dk_written_out(square_model: fp.SliderPusher, rng: np.random.Generator) -> None:
    m = square_model
    states, inputs = _random_states_inputs(rng, 50, m)
    rates = m.dynamics(states, inputs)
    assert rates.shape == (50, 4)
    b, r, beta = 1.0, 0.2, m.beta
    for (x, y, th, c), (vt, vn), got in zip(states, inputs, rates, strict=True):
        expected = [
            -(beta**2) / (beta**2 + c**2) * vn * math.sin(th),
            beta**2 / (beta**2 + c**2) * vn * math.cos(th),
            c / (beta**2 + c**2) * vn,
            vt - (b / 2 + r) * c / (beta**2 + c**2) * vn,
        ]
        assert_allclose(got, expected, rtol=1e-13, atol=1e-15)
        del x, y  # the rates do not depend on the position


def test_dynamics_broadcasts_and_matches_docstring() -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    assert m.dynamics([0, 0, 0, 0], [0, 1]).tolist() == [-0.0, 1.0, 0.0, 0.0]
    states = np.zeros((3, 5, 4))
    states[..., 3] = 0.1
    out = m.dynamics(states, [0.3, 1.0])
    assert out.shape == (3, 5, 4)
    assert_allclose(out, np.broadcast_to(out[0, 0], out.shape))


def test_dk_rates_equals_dynamics(square_model: fp.SliderPusher, rng: np.random.Generator) -> None:
    states, inputs = _random_states_inputs(rng, 20, square_model)
    rates = dk_rates(
        states[:, 2], states[:, 3], inputs[:, 0], inputs[:, 1], square_model.beta, square_model.alpha
    )
    assert_allclose(np.column_stack(rates), square_model.dynamics(states, inputs), rtol=1e-15)


def test_dk_follows_from_least_work(square_model: fp.SliderPusher, rng: np.random.Generator) -> None:
    """Holds as written (docs/corrections.md): (dk) minimises xdot^2 + ydot^2 + beta^2 thetadot^2 subject to
    the contact constraint d/dt (R(theta) p_c + p_s) = R(theta) u, p_c = (c, -(b/2 + r))."""
    m = square_model
    beta2, alpha = m.beta**2, m.alpha
    states, inputs = _random_states_inputs(rng, 25, m)
    for (_, _, th, c), u in zip(states, inputs, strict=True):
        rot = rotation_matrix(th)
        drot = np.array([[-math.sin(th), -math.cos(th)], [math.cos(th), -math.sin(th)]])
        pc = np.array([c, -alpha])
        # unknowns w = (xdot, ydot, thetadot, cdot); constraint A w = R u
        A = np.column_stack([np.eye(2), drot @ pc, rot[:, 0]])
        H = np.diag([1.0, 1.0, beta2, 0.0])
        kkt = np.block([[2 * H, A.T], [A, np.zeros((2, 2))]])
        sol = np.linalg.solve(kkt, np.concatenate([np.zeros(4), rot @ u]))
        w, lam = sol[:4], sol[4:]
        assert_allclose(w, m.dynamics([0, 0, th, c], u), rtol=1e-10, atol=1e-12)
        # the tangential multiplier (body x) vanishes: only the normal part shapes the motion
        assert abs((rot.T @ lam)[0]) < 1e-12


def test_beta_models() -> None:
    assert fp.SliderPusher(1.0, 2.0, 0.1, "uniform").beta == beta_uniform(1.0, 2.0)
    assert fp.SliderPusher(1.0, 2.0, 0.1, "limit_surface").beta == beta_limit_surface(1.0, 2.0)
    given = fp.SliderPusher(1.0, 2.0, 0.1, 0.37)
    assert (given.beta, given.beta_model) == (0.37, "given")
    assert fp.SliderPusher(1.0, 2.0, 0.1).beta_model == "uniform"
    assert fp.SliderPusher(1, 2, 0).pusher_radius == 0.0


def test_model_is_frozen() -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.width = 2.0  # type: ignore[misc]


def test_alpha_contact_range_and_minimum_turning_radius() -> None:
    """correction 6: |c| <= a/2 is |kappa| <= a / (2 beta^2), independent of r and speed."""
    m1 = fp.SliderPusher(1.0, 1.0, 0.2, "uniform")
    m2 = fp.SliderPusher(1.0, 1.0, 0.2, "limit_surface")
    assert m1.alpha == pytest.approx(0.7)
    assert m1.contact_range == (-0.5, 0.5) and m1.contact_scale == 0.5
    assert 1.0 / m1.max_curvature == pytest.approx(1.0 / 3.0, rel=1e-12)
    assert 1.0 / m2.max_curvature == pytest.approx(0.29276, abs=5e-6)
    assert fp.SliderPusher(1.0, 1.0, 3.0).max_curvature == m1.max_curvature


def test_pusher_position_is_p_s_plus_rotated_contact(
    square_model: fp.SliderPusher, rng: np.random.Generator
) -> None:
    m = square_model
    states, _ = _random_states_inputs(rng, 10, m)
    got = m.pusher_position(states)
    rot = rotation_matrix(states[:, 2])
    local = np.column_stack([states[:, 3], np.full(10, -m.alpha)])
    assert_allclose(got, states[:, :2] + np.einsum("nij,nj->ni", rot, local), rtol=1e-14, atol=1e-14)


def test_contact_inputs_inverts_pusher_heading_and_speed(
    square_model: fp.SliderPusher, rng: np.random.Generator
) -> None:
    m = square_model
    states, inputs = _random_states_inputs(rng, 40, m)
    heading = m.pusher_heading(states, inputs)
    speed = np.hypot(inputs[:, 0], inputs[:, 1])
    assert_allclose(m.contact_inputs(states, heading, speed), inputs, rtol=1e-13, atol=1e-14)
    # and the other way round: a pusher pose and speed with v_n > 0
    phi = rng.uniform(-1.5, 1.5, 40)
    vp = rng.uniform(0.1, 2.0, 40)
    u = m.contact_inputs(states, states[:, 2] + phi, vp)
    assert np.all(u[:, 1] > 0)
    assert_allclose(np.hypot(u[:, 0], u[:, 1]), vp, rtol=1e-14)
    assert_allclose(m.pusher_heading(states, u), states[:, 2] + phi, rtol=1e-13, atol=1e-13)


def test_pusher_world_velocity_is_rotated_contact_inputs(
    square_model: fp.SliderPusher, rng: np.random.Generator
) -> None:
    """correction 2: the pusher moves along its body y-axis, R(theta_s) (v_t, v_n) = v_p e(theta_p)."""
    m = square_model
    states, inputs = _random_states_inputs(rng, 30, m)
    th_p = m.pusher_heading(states, inputs)
    vp = np.hypot(inputs[:, 0], inputs[:, 1])
    world = np.einsum("nij,nj->ni", rotation_matrix(states[:, 2]), inputs)
    assert_allclose(world, vp[:, None] * np.column_stack([-np.sin(th_p), np.cos(th_p)]), atol=1e-14)


def test_pusher_inputs_speed_and_turn_rate(square_model: fp.SliderPusher, rng: np.random.Generator) -> None:
    m = square_model
    states, inputs = _random_states_inputs(rng, 30, m)
    rates = rng.normal(size=(30, 2))
    vp, omega = m.pusher_inputs(states, inputs, rates).T
    assert_allclose(vp, np.hypot(*inputs.T), rtol=1e-14)
    # omega_p = d/dt theta_p along the motion: finite difference of the heading
    h = 1e-6
    dx = m.dynamics(states, inputs)
    fwd = m.pusher_heading(states + h * dx, inputs + h * rates)
    bwd = m.pusher_heading(states - h * dx, inputs - h * rates)
    assert_allclose(omega, (fwd - bwd) / (2 * h), rtol=1e-7, atol=1e-8)
    # at rest the turn rate of the inputs is defined as 0
    still = m.pusher_inputs(states[:2], np.zeros((2, 2)), rates[:2])
    assert_allclose(still, 0.0)


def test_pusher_driven_dynamics_matches_contact_form(
    square_model: fp.SliderPusher, rng: np.random.Generator
) -> None:
    m = square_model
    states, inputs = _random_states_inputs(rng, 30, m)
    th_p = m.pusher_heading(states, inputs)
    omega = rng.normal(size=30)
    pusher = np.column_stack([np.hypot(*inputs.T), omega])
    out = m.pusher_driven_dynamics(np.column_stack([states, th_p]), pusher)
    assert out.shape == (30, 5)
    assert_allclose(out[:, :4], m.dynamics(states, inputs), rtol=1e-12, atol=1e-14)
    assert_allclose(out[:, 4], omega)


def test_heading_conversions() -> None:
    th = np.linspace(-4, 4, 17)
    h = heading_to_x_axis(th)
    # the x-axis heading points where the flatpush heading's body y-axis points
    assert_allclose(
        np.column_stack([np.cos(h), np.sin(h)]), np.column_stack([-np.sin(th), np.cos(th)]), atol=1e-15
    )
    assert_allclose(heading_from_x_axis(h), th, atol=1e-15)
