"""Convex polygon sliders and eq. (dk) on face k (the reduction to the paper's model)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from scipy.integrate import solve_ivp

from flatpush import SliderPusher
from flatpush.errors import InvalidInputError
from flatpush.flatness import flat_expressions
from flatpush.geometry import beta_limit_surface, beta_uniform
from flatpush.paths import example_path
from flatpush.polygon import ConvexPolygon, FaceModel


def regular(n: int, radius: float, turn: float = 0.1) -> ConvexPolygon:
    angles = turn + 2.0 * np.pi * np.arange(n) / n
    return ConvexPolygon(radius * np.column_stack([np.cos(angles), np.sin(angles)]))


def centred(vertices: list[list[float]]) -> np.ndarray:
    v = np.asarray(vertices, dtype=float)
    w = np.roll(v, -1, axis=0)
    cross = v[:, 0] * w[:, 1] - v[:, 1] * w[:, 0]
    centroid = ((v + w) * cross[:, None]).sum(0) / (3.0 * cross.sum())
    return v - centroid


def test_face_0_of_a_rectangle_is_the_papers_model() -> None:
    m = SliderPusher(0.7, 0.5, 0.1)
    box = ConvexPolygon.rectangle(0.7, 0.5)
    face = box.face(0)
    fm = FaceModel(face, m.beta, m.pusher_radius)
    assert face.psi == 0.0 and fm.alpha == pytest.approx(m.alpha, abs=1e-15)
    assert (face.c_min, face.c_max) == pytest.approx(m.contact_range, abs=1e-15)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 4))
    u = rng.normal(size=(50, 2))
    np.testing.assert_array_equal(
        np.column_stack(fm.rates(x[:, 2], x[:, 3], u[:, 0], u[:, 1])), m.dynamics(x, u)
    )
    np.testing.assert_allclose(
        fm.pusher_position(x[:, 0], x[:, 1], x[:, 2], x[:, 3]), m.pusher_position(x), atol=1e-14
    )


def test_the_rectangles_faces_and_factors() -> None:
    box = ConvexPolygon.rectangle(0.7, 0.5)
    assert [round(f.psi, 12) for f in box.faces] == [
        0.0,
        round(math.pi / 2, 12),
        round(math.pi, 12),
        round(-math.pi / 2, 12),
    ]
    assert [f.distance for f in box.faces] == pytest.approx([0.25, 0.35, 0.25, 0.35])
    assert box.beta_uniform() == pytest.approx(beta_uniform(0.7, 0.5), rel=1e-13)
    assert box.beta_limit_surface() == pytest.approx(beta_limit_surface(0.7, 0.5), rel=1e-12)


@pytest.mark.parametrize("shape", ["pentagon", "triangle"])
def test_polygon_factors_against_a_fine_grid(shape: str) -> None:
    poly = regular(5, 0.6) if shape == "pentagon" else ConvexPolygon(centred([[0, 0], [1.0, 0], [0.3, 0.8]]))
    lo, hi = poly.vertices.min(0), poly.vertices.max(0)
    g = np.stack(np.meshgrid(*(np.linspace(a, b, 801) for a, b in zip(lo, hi, strict=True))), -1).reshape(
        -1, 2
    )
    q = g[shapely.contains_xy(shapely.Polygon(poly.vertices), g[:, 0], g[:, 1])]
    r = np.hypot(q[:, 0], q[:, 1])
    assert poly.beta_uniform() == pytest.approx(math.sqrt(np.mean(r**2)), rel=2e-3)
    assert poly.beta_limit_surface() == pytest.approx(np.mean(r), rel=2e-3)


@pytest.mark.parametrize("k", [1, 3])
def test_flat_maps_on_face_k_agree_with_a_simulation(k: int) -> None:
    """The flat maps with alpha_k give theta_F, c and the inputs; eq. (dk) on face k, run on
    those inputs from the mapped start, follows the flat output and the mapped states."""
    poly = regular(5, 0.6)
    beta = poly.beta_uniform()
    model = FaceModel(poly.face(k), beta, 0.08)
    path = example_path(1)

    def flat(t: np.ndarray) -> dict:
        d = path.derivatives(np.atleast_1d(t))  # zeta(t): tau is time here
        return flat_expressions([(d[j, :, 0], d[j, :, 1]) for j in range(5)], beta, model.alpha)

    def rhs(t: float, x: np.ndarray) -> list[float]:
        e = flat(np.array([t]))
        return [float(v[0]) for v in model.rates(x[2], x[3], e["v_t"], e["v_n"])]

    e0 = flat(np.array([0.0]))
    x0 = [e0["x_s"][0], e0["y_s"][0], model.slider_heading(e0["theta_s"][0]), e0["c"][0]]
    t = np.linspace(0.0, 5.0, 11)
    sol = solve_ivp(rhs, (0.0, 5.0), x0, t_eval=t, rtol=1e-10, atol=1e-12)
    e = flat(t)
    np.testing.assert_allclose(sol.y[0], e["x_s"], atol=1e-7)
    np.testing.assert_allclose(sol.y[1], e["y_s"], atol=1e-7)
    np.testing.assert_allclose(np.unwrap(model.face_heading(sol.y[2])), np.unwrap(e["theta_s"]), atol=1e-7)
    np.testing.assert_allclose(sol.y[3], e["c"], atol=1e-7)
    # the pusher's centre: f_k + c e_k + r n_k on the slider, the flat map's (x_p, y_p)
    pusher = model.pusher_position(sol.y[0], sol.y[1], sol.y[2], sol.y[3])
    np.testing.assert_allclose(pusher, np.column_stack([e["x_p"], e["y_p"]]), atol=1e-7)


def test_a_face_whose_foot_lies_beside_it_cannot_push_straight() -> None:
    obtuse = ConvexPolygon(centred([[0.0, 0.0], [2.0, 0.0], [2.6, 0.4]]))
    ranges = [(f.c_min, f.c_max) for f in obtuse.faces]
    assert any(lo > 0.0 or hi < 0.0 for lo, hi in ranges)
    assert all(f.distance > 0.0 for f in obtuse.faces)


@pytest.mark.parametrize(
    ("vertices", "message"),
    [
        (
            [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            r"expected the area centroid at the origin .* got a centroid at \(0\.333, 0\.333\)",
        ),
        (
            centred([[0, 0], [2, 0], [2, 2], [1, 0.5], [0, 2]]).tolist(),
            "expected a convex polygon .* reflex angle",
        ),
        ([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]], "expected a polygon with an area"),
        ([[-1.0, -1.0], [1.0, -1.0], [1.0, -1.0], [0.0, 1.0]], "expected distinct consecutive vertices"),
        (
            [[-1.0, -1.0], [-1.0, 1.0], [1.0, 1.0], [1.0, -1.0]],
            "expected the vertices counter-clockwise, got them clockwise",
        ),
        (
            [[-1.0, -1.0], [0.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]],
            "expected a convex polygon .* three vertices on a line",
        ),
        ([[0.0, 0.0], [1.0, 0.0]], r"expected at least 3 vertices"),
    ],
)
def test_bad_polygons_are_refused(vertices: list[list[float]], message: str) -> None:
    with pytest.raises(InvalidInputError, match="slider.polygon: " + message):
        ConvexPolygon(np.asarray(vertices))


@pytest.mark.parametrize("shape", ["rectangle", "pentagon", "triangle"])
def test_uniform_pressure_by_quadrature_gives_the_closed_forms(shape: str) -> None:
    poly = {
        "rectangle": ConvexPolygon.rectangle(0.7, 0.5),
        "pentagon": regular(5, 0.6),
        "triangle": ConvexPolygon(centred([[0, 0], [1.0, 0], [0.3, 0.8]])),
    }[shape]
    _, weights = poly.quadrature()
    assert weights.sum() == pytest.approx(poly.area, rel=1e-13)
    uniform = lambda x, y: np.ones_like(x)  # noqa: E731
    assert poly.beta_from_pressure(uniform, "least_work") == pytest.approx(poly.beta_uniform(), rel=1e-12)
    assert poly.beta_from_pressure(uniform, "limit_surface") == pytest.approx(
        poly.beta_limit_surface(), rel=1e-9
    )


def test_a_pressure_over_a_polygon_against_a_fine_grid() -> None:
    poly = regular(5, 0.6)
    rim = lambda x, y: 1.0 + 3.0 * (x * x + y * y) / 0.36  # noqa: E731  (centred: the pentagon is symmetric)
    lo, hi = poly.vertices.min(0), poly.vertices.max(0)
    g = np.stack(np.meshgrid(*(np.linspace(a, b, 801) for a, b in zip(lo, hi, strict=True))), -1).reshape(
        -1, 2
    )
    q = g[shapely.contains_xy(shapely.Polygon(poly.vertices), g[:, 0], g[:, 1])]
    w = rim(q[:, 0], q[:, 1])
    r2 = q[:, 0] ** 2 + q[:, 1] ** 2
    assert poly.beta_from_pressure(rim, "least_work") == pytest.approx(math.sqrt(w @ r2 / w.sum()), rel=2e-3)
    assert poly.beta_from_pressure(rim, "limit_surface") == pytest.approx(w @ np.sqrt(r2) / w.sum(), rel=2e-3)
    with pytest.raises(InvalidInputError, match="centre of pressure"):
        poly.beta_from_pressure(lambda x, y: 1.0 + x, "least_work")
