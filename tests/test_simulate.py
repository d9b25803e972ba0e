"""Open-loop rollouts (simulate.py): round trips of the flat maps, events, noise, holds."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypedDict

import numpy as np
import pytest
from numpy.testing import assert_allclose
from numpy.typing import NDArray

import flatpush as fp
from flatpush.paths import example_path
from flatpush.simulate import Hold, InputSignal, white_noise
from flatpush.timing import path_time

# the type of the ``exact_inputs`` fixture (conftest.py)
ExactInputs = Callable[..., Callable[[float], NDArray[np.float64]]]


def _path_size(path: fp.FlatPath) -> float:
    pts = path(np.linspace(*path.domain, 201))
    return float(np.max(np.ptp(pts, axis=0)))


def _states_error(sim: np.ndarray, ref: np.ndarray, size: float) -> np.ndarray:
    """Errors of (x_s, y_s, theta_s, c) relative to the path size (angles in rad)."""
    err = np.abs(sim - ref).max(axis=0)
    return err / np.array([size, size, 1.0, size])


# --- round trips: open-loop integration reproduces the flat path ---------------------------


@pytest.mark.parametrize("number", [1, 2, 3])
def test_round_trip_contact_inputs(
    square_model: fp.SliderPusher, exact_inputs: ExactInputs, number: int
) -> None:
    m = square_model
    p = example_path(number, T=20.0)
    law = path_time(p)
    ref = fp.trajectory_from_path(m, p, law, n=201)
    res = fp.simulate(m, ref.slider_states[0], exact_inputs(m, p, law, "contact"), (0.0, 20.0), t_eval=ref.t)
    assert res.status == "completed", res.message
    assert res.success
    assert res.t_end == 20.0
    assert_allclose(res.t, ref.t)
    err = _states_error(res.states, ref.slider_states, _path_size(p))
    assert np.all(err < 1e-6), err
    # the flat path itself
    assert ref.tau is not None
    assert np.max(np.hypot(*(res.states[:, :2] - p(ref.tau)).T)) < 1e-6 * _path_size(p)
    assert_allclose(res.inputs, ref.contact_inputs, atol=1e-12)


def test_round_trip_pusher_inputs(square_model: fp.SliderPusher, exact_inputs: ExactInputs) -> None:
    """Driven by (v_p, omega_p): more sensitive (open-loop pushing is unstable)."""
    m = square_model
    p = example_path(1, T=20.0)
    law = path_time(p)
    ref = fp.trajectory_from_path(m, p, law, n=201)
    res = fp.simulate_pusher(
        m,
        ref.slider_states[0],
        float(ref.theta_p[0]),
        exact_inputs(m, p, law, "pusher"),
        (0.0, 20.0),
        t_eval=ref.t,
    )
    assert res.status == "completed", res.message
    assert res.states.shape == (201, 5)
    err = _states_error(res.states[:, :4], ref.slider_states, _path_size(p))
    assert np.all(err < 1e-6), err
    assert_allclose(res.states[:, 4], ref.theta_p, atol=1e-6)


def test_round_trip_starting_and_ending_at_rest(exact_inputs: ExactInputs) -> None:
    """A time law of the planner's kind, z = tau_dot^2 piecewise linear with z_0 = z_K = 0: the
    push starts and ends at rest (correction 10)."""
    m = fp.SliderPusher(1.0, 1.0, 0.2, "limit_surface")
    p = example_path(1)
    z = np.concatenate([[0.0], 1.0 + 0.5 * np.sin(np.arange(1, 20)), [0.0]])
    law = fp.piecewise_z(np.linspace(0.0, 20.0, 21), z)
    ref = fp.trajectory_from_path(m, p, law, n=151)
    assert ref.v_n[0] == 0.0 and ref.v_n[-1] == 0.0
    res = fp.simulate(m, ref.slider_states[0], exact_inputs(m, p, law, "contact"), (0.0, law.T), t_eval=ref.t)
    assert res.status == "completed", res.message
    assert np.all(_states_error(res.states, ref.slider_states, _path_size(p)) < 1e-6)
    # the pusher-driven push amplifies the integrator's error (v_p has a kink at every node
    # of the law, unknown to the integrator): 2e-4 at rtol 1e-10 with scipy 1.17, 6e-9 at 1e-12
    res = fp.simulate_pusher(
        m,
        ref.slider_states[0],
        float(ref.theta_p[0]),
        exact_inputs(m, p, law, "pusher"),
        (0.0, law.T),
        t_eval=ref.t,
        rtol=1e-12,
        atol=1e-14,
    )
    assert res.status == "completed", res.message
    assert np.all(_states_error(res.states[:, :4], ref.slider_states, _path_size(p)) < 1e-5)


def test_round_trip_under_another_time_law(exact_inputs: ExactInputs) -> None:
    """A law that never stops, with a varying rate: z piecewise linear and positive."""
    m = fp.SliderPusher(1.0, 1.0, 0.2, "uniform")
    p = example_path(3)
    law = fp.piecewise_z(np.linspace(0.0, 20.0, 11), 0.5 + 0.3 * np.cos(np.arange(11.0)))
    ref = fp.trajectory_from_path(m, p, law, n=151)
    res = fp.simulate(m, ref.slider_states[0], exact_inputs(m, p, law, "contact"), (0.0, law.T), t_eval=ref.t)
    assert res.status == "completed", res.message
    assert np.all(_states_error(res.states, ref.slider_states, _path_size(p)) < 1e-6)


# --- sampled inputs: the holds -------------------------------------------------------------


@pytest.fixture(scope="module")
def ellipse_reference() -> tuple[fp.SliderPusher, fp.Trajectory]:
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    p = example_path(1)
    return m, fp.trajectory_from_path(m, p, path_time(p), n=201)


@pytest.mark.parametrize(("hold", "tol"), [("linear", 1e-2), ("zoh", 0.2)])
def test_sampled_inputs_with_holds(
    ellipse_reference: tuple[fp.SliderPusher, fp.Trajectory], hold: Hold, tol: float
) -> None:
    m, ref = ellipse_reference
    sig = InputSignal.contact_from(ref, hold)
    assert sig.hold == hold
    res = fp.simulate(m, ref.slider_states[0], sig, t_eval=ref.t)
    assert res.status == "completed"
    assert res.t_end == pytest.approx(20.0)
    err = np.abs(res.states - ref.slider_states).max()
    assert err < tol
    assert err > 1e-9  # sampled, not exact


def test_holds_differ_as_documented() -> None:
    sig_lin = InputSignal(np.array([0.0, 1.0, 2.0]), np.array([[0.0, 1.0], [1.0, 3.0], [2.0, 2.0]]))
    sig_zoh = InputSignal(sig_lin.t, sig_lin.values, "zoh")
    assert_allclose(sig_lin(0.5), [0.5, 2.0])
    assert_allclose(sig_zoh(0.5), [0.0, 1.0])
    assert_allclose(sig_zoh(1.0), [1.0, 3.0])
    assert_allclose(sig_zoh(1.999), [1.0, 3.0])
    assert_allclose(sig_zoh.discontinuities(), [1.0, 2.0])
    assert sig_lin.discontinuities().size == 0
    # zoh is integrated cell by cell: a constant input per cell gives the exact straight push
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    steps = InputSignal(np.array([0.0, 1.0, 2.0]), np.array([[0.0, 1.0], [0.0, 2.0], [0.0, 2.0]]), "zoh")
    res = fp.simulate(m, [0, 0, 0, 0.0], steps, t_eval=[0.0, 1.0, 2.0])
    assert_allclose(res.states[-1], [0.0, 3.0, 0.0, 0.0], atol=1e-12)
    lin = InputSignal(steps.t, steps.values, "linear")
    res = fp.simulate(m, [0, 0, 0, 0.0], lin, t_eval=[0.0, 1.0, 2.0])
    assert_allclose(res.states[-1], [0.0, 3.5, 0.0, 0.0], atol=1e-12)


# --- contact-loss events --------------------------------------------------------------------


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_contact_edge_event(square_model: fp.SliderPusher, sign: float) -> None:
    m = square_model
    res = fp.simulate(m, [0, 0, 0, 0.0], lambda t: [sign * 1.0, 0.2], (0.0, 5.0))
    assert res.status == "contact_edge"
    assert not res.success
    assert 0.0 < res.t_end < 5.0
    assert res.t[-1] == res.t_end
    lo, hi = m.contact_range
    assert res.states[-1, 3] == pytest.approx(hi if sign > 0 else lo, abs=1e-9)
    assert np.all(m.on_face(res.states[:, 3], reach=1e-9))
    assert "corner" in res.message
    # before the event the contact drifts freely: c = v_t t - alpha int thetadot, never past a/2


def test_contact_edge_event_pusher_driven(square_model: fp.SliderPusher) -> None:
    m = square_model
    # a fixed pusher heading while the slider turns left: v_t > 0 drives c to the corner
    res = fp.simulate_pusher(m, [0, 0, 0, 0.1], 0.0, lambda t: [1.0, 0.0], (0.0, 10.0))
    assert res.status == "contact_edge"
    assert res.states[-1, 3] == pytest.approx(m.contact_range[1], abs=1e-9)
    assert res.states[-1, 4] == 0.0


def test_separation_event() -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    res = fp.simulate(m, [0, 0, 0, 0.1], lambda t: [0.0, 1.0 - t], (0.0, 5.0))
    assert res.status == "separation"
    assert res.t_end == pytest.approx(1.0, abs=1e-9)
    assert res.inputs[-1, 1] == pytest.approx(0.0, abs=1e-9)
    assert np.all(res.t <= res.t_end)
    assert "moved away" in res.message


def test_separation_event_pusher_driven() -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    # the pusher turns away until it moves parallel to the face (v_n = 0 at theta_p - theta_s = pi/2)
    res = fp.simulate_pusher(m, [0, 0, 0, 0.0], 0.0, lambda t: [1.0, 2.0], (0.0, 5.0))
    assert res.status == "separation"
    th_s, th_p = res.states[-1, 2], res.states[-1, 4]
    assert np.cos(th_p - th_s) == pytest.approx(0.0, abs=1e-9)
    assert th_p == pytest.approx(2.0 * res.t_end)
    res = fp.simulate_pusher(m, [0, 0, 0, 0.0], 0.0, lambda t: [1.0 - t, 0.0], (0.0, 5.0))
    assert res.status == "separation"
    assert res.t_end == pytest.approx(1.0, abs=1e-9)


def test_initially_out_of_contact() -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    res = fp.simulate(m, [0, 0, 0, 0.6], lambda t: [0.0, 1.0], (0.0, 1.0))
    assert (res.status, res.t_end, res.t.size) == ("contact_edge", 0.0, 1)
    res = fp.simulate(m, [0, 0, 0, 0.0], lambda t: [0.0, -1.0], (0.0, 1.0))
    assert (res.status, res.t_end) == ("separation", 0.0)


def test_straight_push_is_exact() -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    res = fp.simulate(m, [1.0, 2.0, 0.3, 0.0], lambda t: [0.0, 0.5], (0.0, 4.0), t_eval=np.linspace(0, 4, 5))
    expected_y = 2.0 + 0.5 * np.linspace(0, 4, 5) * np.cos(0.3)
    assert_allclose(res.states[:, 1], expected_y, atol=1e-12)
    assert_allclose(res.states[:, 2:], [[0.3, 0.0]] * 5, atol=1e-14)


def test_breaks_keep_a_sharp_start_and_stop_exact() -> None:
    """A straight push at 0.5 m/s that starts and stops within 1e-8 s, as a plan's graded end
    cells do: restarted at the ramps' ends, the rollout is exact; without, DOP853 at rtol 1e-7
    stepped over the ramps and ended 2.6e-6 m short."""
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    T, tau = 4.0, 1e-8

    def speed(t: float) -> float:
        return 0.5 * min(1.0, t / tau, (T - t) / tau)

    y_end = 2.0 + 0.5 * (T - tau) * np.cos(0.3)
    x0 = [1.0, 2.0, 0.3, 0.0]
    res = fp.simulate(m, x0, lambda t: [0.0, speed(t)], (0.0, T), breaks=[tau, T - tau], rtol=1e-7, atol=1e-9)
    assert res.status == "completed" and res.states[-1, 1] == pytest.approx(y_end, abs=1e-12)
    res = fp.simulate_pusher(
        m, x0, 0.3, lambda t: [speed(t), 0.0], (0.0, T), breaks=[tau, T - tau], rtol=1e-7, atol=1e-9
    )
    assert res.status == "completed" and res.states[-1, 1] == pytest.approx(y_end, abs=1e-12)
    with pytest.raises(fp.InvalidInputError, match="breaks"):
        fp.simulate(m, x0, lambda t: [0.0, speed(t)], (0.0, T), breaks=[np.nan])


# --- noise ------------------------------------------------------------------------------------


class _NoiseOptions(TypedDict):
    """The keyword arguments of :func:`flatpush.simulate` shared by the noisy rollouts below."""

    noise_sigma: float
    noise_intervals: int
    t_eval: NDArray[np.float64]


def test_noise_reproducible_with_seed() -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    x0 = [0.0, 0.0, 0.2, 0.05]

    def push(t: float) -> list[float]:
        return [0.05 * np.sin(t), 0.5]

    kw: _NoiseOptions = {"noise_sigma": 0.05, "noise_intervals": 100, "t_eval": np.linspace(0, 5, 201)}
    a = fp.simulate(m, x0, push, (0.0, 5.0), seed=7, **kw)
    b = fp.simulate(m, x0, push, (0.0, 5.0), seed=7, **kw)
    c = fp.simulate(m, x0, push, (0.0, 5.0), seed=8, **kw)
    clean = fp.simulate(m, x0, push, (0.0, 5.0), t_eval=kw["t_eval"])
    assert a.status == c.status == clean.status == "completed"
    assert_allclose(a.states, b.states, rtol=0, atol=0)
    assert_allclose(a.inputs, b.inputs, rtol=0, atol=0)
    assert np.abs(a.states - c.states).max() > 1e-3
    # the noise is in the applied inputs, with about the requested spread, piecewise constant
    noise = a.inputs - clean.inputs
    assert 0.035 < noise.std() < 0.065
    assert np.abs(a.states - clean.states).max() > 1e-3
    # without a seed two rollouts differ
    d = fp.simulate(m, x0, push, (0.0, 5.0), **kw)
    e = fp.simulate(m, x0, push, (0.0, 5.0), **kw)
    assert np.abs(d.states - e.states).max() > 0


def test_white_noise_is_piecewise_constant() -> None:
    w = white_noise((0.0, 10.0), 0.5, 20, 2, seed=3)
    assert w.hold == "zoh"
    assert w.values.shape == (20, 2)
    assert_allclose(w(0.1), w(0.49))
    assert not np.allclose(w(0.49), w(0.51))
    assert_allclose(white_noise((0.0, 10.0), 0.5, 20, 2, seed=3).values, w.values)
    assert_allclose(white_noise((0.0, 10.0), 0.0, 20, 2, seed=3).values, 0.0)


# --- output times ---------------------------------------------------------------------------


def test_noise_cells_without_output_times(ellipse_reference: tuple[fp.SliderPusher, fp.Trajectory]) -> None:
    m, ref = ellipse_reference
    # 101 output times over 20 s (every 0.2 s) but 250 noise cells of 0.08 s: the paper's setting
    res = fp.simulate(
        m,
        ref.slider_states[0],
        InputSignal.contact_from(ref),
        t_eval=np.linspace(0, 20, 101),
        noise_sigma=0.05,
        noise_intervals=250,
        seed=1,
    )
    assert res.t.size == 101


def test_event_before_first_output_time() -> None:
    m = fp.SliderPusher(1.0, 1.0, 0.2)
    res = fp.simulate(m, [0, 0, 0, 0.0], lambda t: [1.0, 0.2], (0.0, 5.0), t_eval=[1.0, 2.0])
    assert res.status == "contact_edge"
    assert res.t.tolist() == [pytest.approx(res.t_end)]
