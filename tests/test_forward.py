"""Forward-mode derivatives (flatpush._forward) against central differences, on the flat maps."""

from __future__ import annotations

import numpy as np
import pytest

from flatpush._forward import Dual, Dual2, ops, ops2, seeded, seeded2
from flatpush.flatness import flat_expressions, input_expressions
from flatpush.model import SliderPusher
from flatpush.planning.path.footprint import body_corners, footprint_expressions

RNG = np.random.default_rng(7)
#: zeta and its first four derivatives at 40 samples, (x, y) of each order: shape (10, 40)
POINTS = RNG.normal(size=(10, 40)) + np.array([0, 0, 0.5, 2.0, 0, 0, 0, 0, 0, 0])[:, None]
BETA, ALPHA = 0.4, 0.7


def _numpy(values: np.ndarray, key: str) -> np.ndarray:
    return np.asarray(
        flat_expressions([(values[2 * k], values[2 * k + 1]) for k in range(5)], BETA, ALPHA)[key]
    )


def _fd_gradient(key: str, h: float = 1e-6) -> np.ndarray:
    out = np.zeros_like(POINTS)
    for i in range(POINTS.shape[0]):
        up, down = POINTS.copy(), POINTS.copy()
        up[i] += h
        down[i] -= h
        out[i] = (_numpy(up, key) - _numpy(down, key)) / (2 * h)
    return out


@pytest.mark.parametrize("key", ["c", "v_t", "v_n", "v_p", "omega_p", "x_p", "y_p", "theta_s", "theta_p"])
def test_duals_give_the_values_and_gradients_of_the_flat_maps(key: str) -> None:
    x = seeded(POINTS)
    out = flat_expressions([(x[2 * k], x[2 * k + 1]) for k in range(5)], BETA, ALPHA, ops)[key]
    assert isinstance(out, Dual)
    np.testing.assert_allclose(out.v, _numpy(POINTS, key), rtol=1e-14, atol=1e-14)
    fd = _fd_gradient(key)
    np.testing.assert_allclose(out.d, fd, rtol=1e-6, atol=1e-7 * np.abs(fd).max())


@pytest.mark.parametrize("key", ["c", "v_p", "omega_p"])
def test_second_order_duals_give_the_hessians(key: str) -> None:
    x2 = seeded2(POINTS)
    out = input_expressions([(x2[2 * k], x2[2 * k + 1]) for k in range(5)], BETA, ALPHA, ops2)[key]
    assert isinstance(out, Dual2)
    first = seeded(POINTS)
    grad = flat_expressions([(first[2 * k], first[2 * k + 1]) for k in range(5)], BETA, ALPHA, ops)[key].d
    np.testing.assert_allclose(out.d, grad, rtol=1e-12, atol=1e-12 * np.abs(grad).max())
    h = 1e-5
    for i in range(POINTS.shape[0]):
        up, down = POINTS.copy(), POINTS.copy()
        up[i] += h
        down[i] -= h
        gu = flat_expressions(
            [(s[2 * k], s[2 * k + 1]) for s in [seeded(up)] for k in range(5)], BETA, ALPHA, ops
        )
        gd = flat_expressions(
            [(s[2 * k], s[2 * k + 1]) for s in [seeded(down)] for k in range(5)], BETA, ALPHA, ops
        )
        fd = (gu[key].d - gd[key].d) / (2 * h)
        np.testing.assert_allclose(out.hessian()[i], fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    hess = out.hessian()
    np.testing.assert_allclose(hess, hess.transpose(1, 0, 2), rtol=1e-12, atol=1e-12 * np.abs(hess).max())


def test_footprint_is_the_flat_maps_pusher_and_contact() -> None:
    """The footprint formulas agree with flat_expressions on the pusher's centre and on c,
    and its corners lie at the slider's half sides from the centroid."""
    model = SliderPusher(1.2, 0.8, 0.15, beta=BETA)
    fp_ = footprint_expressions(
        [(POINTS[2 * k], POINTS[2 * k + 1]) for k in range(3)], model.beta, model.alpha, body_corners(model)
    )
    full = flat_expressions([(POINTS[2 * k], POINTS[2 * k + 1]) for k in range(5)], model.beta, model.alpha)
    np.testing.assert_allclose(fp_.pusher_x, full["x_p"], rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(fp_.pusher_y, full["y_p"], rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(fp_.c, full["c"], rtol=1e-13, atol=1e-13)
    corners = np.stack([np.stack(fp_.corners_x), np.stack(fp_.corners_y)], -1)  # (4, N, 2)
    centre = POINTS[[0, 1]].T
    np.testing.assert_allclose(np.linalg.norm(corners - centre, axis=-1), np.hypot(0.6, 0.4), rtol=1e-12)
