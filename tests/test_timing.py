"""Time laws tau(t) (timing.py): speed profiles, curvature-based rate, piecewise-linear z."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad

import flatpush as fp
from flatpush.paths import FlatPath, example_path, figure_eight_path
from flatpush.timing import (
    PiecewiseZTimeLaw,
    TimeLaw,
    cell_duration_residuals,
    cell_durations,
    constant_speed,
    curvature_speed,
    path_time,
    piecewise_z,
    speed_profile,
    trapezoidal_speed,
)


@pytest.fixture(scope="module")
def eight() -> FlatPath:
    return figure_eight_path()


def _slider_speed(path: FlatPath, law: TimeLaw, t: np.ndarray) -> np.ndarray:
    """|d zeta / dt| = |zeta'(tau)| tau_dot."""
    return path.speed(law.tau(t)) * law.tau_dot(t)


def _check_ends(path: FlatPath, law: TimeLaw) -> None:
    lo, hi = path.domain
    assert float(law.tau(0.0)) == pytest.approx(lo, abs=1e-12)
    assert float(law.tau(law.T)) == pytest.approx(hi, abs=1e-10 * (hi - lo))


def _check_tau_dot_is_derivative(law: TimeLaw, t: np.ndarray, h: float = 1e-5, tol: float = 1e-7) -> None:
    fd = (law.tau(t + h) - law.tau(t - h)) / (2 * h)
    assert_allclose(law.tau_dot(t), fd, rtol=0, atol=tol * max(1.0, float(np.abs(fd).max())))


def test_path_time_is_identity() -> None:
    p = example_path(1, T=20.0)
    law = path_time(p)
    t = np.linspace(0, 20, 11)
    assert law.T == 20.0
    assert_allclose(law.tau(t), t)
    assert_allclose(law.tau_dot(t), 1.0)
    assert_allclose(law.tau(25.0), 20.0)  # clipped to [0, T]


@pytest.mark.parametrize("T", [3.0, 17.5])
def test_constant_speed(eight: FlatPath, T: float) -> None:
    law = constant_speed(eight, T=T)
    t = np.linspace(0, T, 801)
    assert law.T == T
    assert_allclose(_slider_speed(eight, law, t), eight.length / T, rtol=1e-12)
    _check_ends(eight, law)
    _check_tau_dot_is_derivative(law, np.linspace(0.01 * T, 0.99 * T, 50))
    # given a speed instead: the same law
    by_speed = constant_speed(eight, speed=eight.length / T)
    assert by_speed.T == pytest.approx(T, rel=1e-14)
    assert_allclose(by_speed.tau(t), law.tau(t), atol=1e-12)


@pytest.mark.parametrize("ramp", [1.0 / 3.0, 0.2, 0.5])
def test_trapezoidal_speed(eight: FlatPath, ramp: float) -> None:
    T = 12.0
    law = trapezoidal_speed(eight, T, ramp=ramp)
    L = eight.length
    # the shape: linear ramps of length ramp T, then a plateau; int vhat = T (1 - ramp)
    assert law.eta == pytest.approx(L / (T * (1 - ramp)), rel=1e-12)
    t = np.linspace(0, T, 1201)
    tr = ramp * T
    shape = np.clip(np.minimum(t, T - t) / tr, 0.0, 1.0)
    v = _slider_speed(eight, law, t)
    assert_allclose(v, law.eta * shape, rtol=0, atol=1e-10 * law.eta)
    assert_allclose(law.speed(t), law.eta * shape, rtol=0, atol=1e-12 * law.eta)
    # at rest at both ends, total time T, and the whole path is travelled
    assert v[0] == 0.0
    assert v[-1] == pytest.approx(0.0, abs=1e-12)
    assert law.T == T
    _check_ends(eight, law)
    # arc length travelled by time t equals the integral of the speed
    for tt in (0.5 * tr, tr, 0.5 * T, T - 0.3 * tr):
        s_ref, _ = quad(lambda x: law.eta * min(x, T - x, tr) / tr, 0, tt, points=[tr, T - tr], epsabs=1e-13)
        assert float(eight.arc_length(law.tau(tt))) == pytest.approx(s_ref, rel=1e-10)
    # tau is monotone and tau_dot is its derivative
    assert np.all(np.diff(law.tau(t)) > 0)
    _check_tau_dot_is_derivative(law, np.linspace(0.3, T - 0.3, 40))


def test_trapezoidal_default_is_the_papers_three_phases(eight: FlatPath) -> None:
    law = trapezoidal_speed(eight, 9.0)
    assert law.eta == pytest.approx(eight.length / 6.0, rel=1e-12)
    assert float(law.speed(3.0)) == pytest.approx(law.eta)
    assert float(law.speed(1.5)) == pytest.approx(0.5 * law.eta)


@pytest.mark.parametrize("kappa0", [0.1, 0.5, 3.0])
def test_curvature_speed(eight: FlatPath, kappa0: float) -> None:
    T = 10.0
    law = curvature_speed(eight, T, kappa0)
    assert law.T == T
    t = np.linspace(0, T, 1501)
    tau = law.tau(t)
    v = _slider_speed(eight, law, t)
    # speed proportional to 1 / (kappa0 + |kappa|): a constant product
    product = v * (kappa0 + np.abs(eight.curvature(tau)))
    assert_allclose(product, product[0], rtol=1e-9)
    # slower where the path turns more
    kappa = np.abs(eight.curvature(tau))
    assert v[np.argmax(kappa)] == pytest.approx(v.min(), rel=1e-3)
    # total time T = int dtau / tau_dot, computed independently
    total, _ = quad(
        lambda s: 1.0 / float(law.rate(np.array([s]))[0]),
        *eight.domain,
        limit=500,
        epsabs=1e-12,
        epsrel=1e-12,
    )
    assert total * law.T / law.elapsed.total == pytest.approx(T, rel=1e-9)
    assert law.elapsed.total == pytest.approx(total, rel=1e-9)
    _check_ends(eight, law)
    assert np.all(np.diff(tau) > 0)
    _check_tau_dot_is_derivative(law, np.linspace(0.1, T - 0.1, 40))


def test_curvature_speed_matches_the_papers_chi_on_the_ellipse() -> None:
    # chi = psi / (kappa0 + kappa), psi = 1 / |zeta'|, up to the factor that imposes T
    p = example_path(1)
    law = curvature_speed(p, 7.0, 0.4)
    tau = np.linspace(0, 20, 101)
    chi = 1.0 / (p.speed(tau) * (0.4 + np.abs(p.curvature(tau))))
    ratio = law.rate(tau) / chi
    assert_allclose(ratio, 1.0, rtol=1e-13)


def test_speed_profile_with_a_callable(eight: FlatPath) -> None:
    T = 6.0

    def vhat(t: np.ndarray) -> np.ndarray:
        return 1.0 + 0.5 * np.sin(t)

    law = speed_profile(eight, vhat, T)
    integral, _ = quad(lambda t: 1.0 + 0.5 * math.sin(t), 0, T)
    assert law.eta == pytest.approx(eight.length / integral, rel=1e-12)  # eta int vhat = length
    t = np.linspace(0, T, 601)
    assert_allclose(_slider_speed(eight, law, t), law.eta * vhat(t), rtol=1e-10)
    _check_ends(eight, law)
    _check_tau_dot_is_derivative(law, np.linspace(0.1, T - 0.1, 30))


def test_speed_profile_shape_only_matters(eight: FlatPath) -> None:
    a = speed_profile(eight, lambda t: 2.0 + t, 5.0)
    b = speed_profile(eight, lambda t: 10.0 * (2.0 + t), 5.0)
    t = np.linspace(0, 5, 21)
    assert_allclose(a.tau(t), b.tau(t), atol=1e-12)
    assert b.eta == pytest.approx(a.eta / 10.0)


# --- z = tau_dot^2 piecewise linear -------------------------------------------------------


@pytest.fixture
def z_law() -> PiecewiseZTimeLaw:
    grid = np.linspace(0.0, 3 * math.pi, 13)
    z = np.concatenate([[0.0], 0.5 + np.abs(np.sin(np.arange(1, 12))), [0.0]])  # start, end at rest
    return piecewise_z(grid, z)


def test_piecewise_z_total_time(z_law: PiecewiseZTimeLaw) -> None:
    g, z = z_law.grid, z_law.z
    h = np.diff(g)
    assert z_law.T == pytest.approx(np.sum(2 * h / (np.sqrt(z[:-1]) + np.sqrt(z[1:]))), rel=1e-14)
    # and int dtau / sqrt(z(tau)) by quadrature: the closed form is exact. The end cells, where
    # z -> 0, have the integrable singularity (tau - tau_0)^(-1/2): use quad's algebraic weight
    total = sum(
        quad(lambda s, k=k: 1.0 / math.sqrt(np.interp(s, g, z)), g[k], g[k + 1], epsabs=1e-12, epsrel=1e-12)[
            0
        ]
        for k in range(1, g.size - 2)
    )
    slope0, slope1 = z[1] / h[0], z[-2] / h[-1]
    total += quad(lambda s: 1.0 / math.sqrt(slope0), g[0], g[1], weight="alg", wvar=(-0.5, 0.0))[0]
    total += quad(lambda s: 1.0 / math.sqrt(slope1), g[-2], g[-1], weight="alg", wvar=(0.0, -0.5))[0]
    assert z_law.T == pytest.approx(total, rel=1e-8)


def test_cell_durations_numpy_and_casadi(z_law: PiecewiseZTimeLaw) -> None:
    g, rate = z_law.grid, np.sqrt(z_law.z)
    h = np.diff(g)
    dt = cell_durations(h, rate)
    assert_allclose(dt, np.diff(z_law.times), rtol=1e-13)  # the law's own times (it calls this)
    # every cell away from the resting ends by quadrature of dtau / sqrt(z), z linear in
    # tau: independent of the closed form
    inner = range(1, g.size - 2)
    one = [
        quad(lambda s: 1.0 / math.sqrt(np.interp(s, g, z_law.z)), g[k], g[k + 1], epsrel=1e-12)[0]
        for k in inner
    ]
    assert_allclose(dt[1:-1], one, rtol=1e-10)
    # the same formula on CasADi symbols, and its equation form
    w, d = ca.SX.sym("w", rate.size), ca.SX.sym("d", h.size)
    f = ca.Function("f", [w, d], [cell_durations(ca.DM(h), w), cell_duration_residuals(d, ca.DM(h), w)])
    sym_dt, res = (np.asarray(v).ravel() for v in f(rate, dt))
    assert_allclose(sym_dt, dt, rtol=1e-14)
    assert_allclose(res, 0.0, atol=1e-12)
    off = np.asarray(f(rate, 1.01 * dt)[1]).ravel()
    assert_allclose(off, 0.02 * h, rtol=1e-9)  # 1.01 dt (w_k + w_k+1) - 2 h = 0.01 * 2 h


def test_piecewise_z_tau_and_tau_dot(z_law: PiecewiseZTimeLaw) -> None:
    t = np.linspace(0.0, z_law.T, 3001)
    tau = z_law.tau(t)
    tau_dot = z_law.tau_dot(t)
    assert np.all(np.diff(tau) > 0)
    assert tau[0] == 0.0
    assert tau[-1] == pytest.approx(3 * math.pi, rel=1e-14)
    # the nodes are reached at the cumulative times
    assert_allclose(z_law.tau(z_law.times), z_law.grid, rtol=0, atol=1e-12)
    # z = tau_dot^2 is linear in tau between nodes
    assert_allclose(tau_dot**2, np.interp(tau, z_law.grid, z_law.z), rtol=0, atol=1e-12)
    # tau_dot is the derivative of tau: central differences are exact on a quadratic cell
    h = 1e-4
    inner = t[np.min(np.abs(t[:, None] - z_law.times[None, :]), axis=1) > 2 * h]
    _check_tau_dot_is_derivative(z_law, inner, h=h, tol=1e-9)
    # tau_ddot = z'/2, constant per cell
    fd2 = (z_law.tau_dot(inner + h) - z_law.tau_dot(inner - h)) / (2 * h)
    assert_allclose(z_law.tau_ddot(inner), fd2, atol=1e-8)
    # at rest at both ends
    assert tau_dot[0] == 0.0
    assert tau_dot[-1] == pytest.approx(0.0, abs=1e-12)


def test_piecewise_z_constant_is_constant_rate() -> None:
    law = piecewise_z([0.0, 1.0, 3.0], [4.0, 4.0, 4.0])
    assert law.T == pytest.approx(1.5)
    t = np.linspace(0, 1.5, 7)
    assert_allclose(law.tau(t), 2.0 * t, atol=1e-14)
    assert_allclose(law.tau_dot(t), 2.0)


def test_time_laws_feed_trajectories(eight: FlatPath) -> None:
    """Theorem 2 through the whole chain: the same path under different laws visits the same
    states at the same tau, and inputs scale with tau_dot."""
    m = fp.SliderPusher(1.0, 1.0, 0.2, "limit_surface")
    b = fp.trajectory_from_path(m, eight, trapezoidal_speed(eight, 7.0), t=np.linspace(0.5, 6.5, 301))
    tau = b.tau
    assert tau is not None
    # states depend on tau only (compare at exactly the same tau)
    x_b, u_b = fp.states_inputs_along_path(m, eight.derivatives(tau), np.ones_like(tau))
    assert_allclose(b.states[:, [0, 1, 3, 4, 5]], x_b[:, [0, 1, 3, 4, 5]], atol=1e-12)
    law = trapezoidal_speed(eight, 7.0)
    assert_allclose(b.inputs, law.tau_dot(b.t)[:, None] * u_b, rtol=1e-12, atol=1e-14)
