"""Flat paths (paths.py): B-splines, trigonometric curves, arc length, the figure-eight."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad
from scipy.interpolate import BSpline, PPoly

from flatpush.errors import InvalidInputError
from flatpush.paths import (
    BSplinePath,
    FlatPath,
    TrigonometricPath,
    clamped_uniform_knots,
    example_path,
    figure_eight_path,
)

WAYPOINTS = [(-2, -1), (-2, 1), (0, 1), (0, -1), (2, -1), (2, 1)]


def _random_spline(rng: np.random.Generator, n: int = 12, degree: int = 5) -> BSplinePath:
    knots = clamped_uniform_knots(n, degree, (0.0, 3.0))
    return BSplinePath(knots, rng.normal(size=(n, 2)), degree)


def _circle(radius: float, ccw: bool = True, centre: tuple[float, float] = (0.5, -1.0)) -> TrigonometricPath:
    s = 1.0 if ccw else -1.0
    return TrigonometricPath(
        np.array([1.0]),
        np.array([[radius, 0.0]]),
        np.array([[0.0, s * radius]]),
        np.array(centre),
        (0.0, 2 * math.pi),
    )


def _fd_check(path: FlatPath, tau: np.ndarray, h: float, atol: float) -> None:
    """Derivative of order k+1 against a 4th-order central difference of order k."""
    for k in range(4):
        fd = (path(tau - 2 * h, k) - 8 * path(tau - h, k) + 8 * path(tau + h, k) - path(tau + 2 * h, k)) / (
            12 * h
        )
        assert_allclose(path(tau, k + 1), fd, rtol=0, atol=atol, err_msg=f"order {k + 1}")


def test_bspline_derivatives_against_finite_differences(rng: np.random.Generator) -> None:
    p = _random_spline(rng)
    # stay away from the knots, where the 5th derivative (not the 4th) jumps
    knots = np.unique(p.knots)
    tau = 0.5 * (knots[:-1] + knots[1:])
    _fd_check(p, tau, 1e-3, atol=1e-6 * float(np.abs(p(tau, 4)).max()))


def test_bspline_beyond_degree_is_zero_and_shapes(rng: np.random.Generator) -> None:
    p = _random_spline(rng, degree=5)
    assert_allclose(p(np.array([0.3, 1.0]), 6), 0.0)
    assert p(1.0).shape == (2,)
    assert p(np.zeros((3, 4))).shape == (3, 4, 2)
    assert p.derivatives(np.linspace(0, 3, 7)).shape == (5, 7, 2)
    grid = np.linspace(0, 3, 12).reshape(3, 4)
    assert_allclose(p.derivatives(grid, up_to=6), np.stack([p(grid, k) for k in range(7)]), rtol=0, atol=0)
    assert p.derivatives(1.0, up_to=2).shape == (3, 2)
    with pytest.raises(InvalidInputError, match="up_to"):
        p.derivatives(1.0, up_to=-1)
    with pytest.raises(InvalidInputError, match="tau"):
        p.derivatives(3.1)
    # the right end is evaluated (not nan) and equals the last control point (clamped knots)
    assert_allclose(p(3.0), p.control_points[-1], atol=1e-14)
    assert_allclose(p(0.0), p.control_points[0], atol=1e-14)
    assert np.all(np.isfinite(p.derivatives(np.array([3.0]))))
    # the left limit of the derivatives at the right end
    assert_allclose(p(3.0, 3), p(3.0 - 1e-9, 3), rtol=1e-6)


def test_bspline_matches_scipy(rng: np.random.Generator) -> None:
    p = _random_spline(rng)
    ref = BSpline(p.knots, p.control_points, 5)
    tau = np.linspace(0.0, 2.999, 50)
    for k in range(5):
        assert_allclose(p(tau, k), ref(tau, nu=k), rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("degree", [3, 5])
def test_from_waypoints_interpolates(degree: int) -> None:
    pts = np.array([[0, 0], [1, 0], [2, 1], [3, 1], [4, 0], [5, 0], [6, 2], [7, 2]], dtype=float)
    p = BSplinePath.from_waypoints(pts, degree=degree)
    assert p.degree == degree
    assert p.domain == (0.0, 1.0)
    assert_allclose(p(np.linspace(0, 1, len(pts))), pts, atol=1e-12)
    taus = np.array([0.0, 0.5, 1.5, 1.7, 3.0, 4.1, 4.2, 6.0])
    q = BSplinePath.from_waypoints(pts, degree=degree, tau=taus)
    assert q.domain == (0.0, 6.0)
    assert_allclose(q(taus), pts, atol=1e-12)


def test_example_path_3_interpolates_the_papers_waypoints() -> None:
    p = example_path(3, T=20.0)
    assert p.domain == (0.0, 20.0)
    assert_allclose(p(np.linspace(0, 20, 6)), WAYPOINTS, atol=1e-12)


def test_example_paths_1_and_2_formulas() -> None:
    T = 20.0
    t = np.linspace(0, T, 33)
    w = 2 * math.pi / T
    assert_allclose(example_path(1, T)(t), np.column_stack([2 * np.cos(w * t), np.sin(w * t)]), atol=1e-14)
    assert_allclose(
        example_path(2, T)(t),
        np.column_stack([2 * np.cos(w * t), 2 * np.cos(w * t) * np.sin(w * t)]),
        atol=1e-14,
    )
    assert_allclose(
        example_path(1, T)(t, 1), np.column_stack([-2 * w * np.sin(w * t), w * np.cos(w * t)]), atol=1e-14
    )


def test_fit_reproduces_a_spline_in_its_space() -> None:
    tau = np.linspace(0.0, 2.0, 400)
    pts = np.column_stack([tau**3 - tau, np.sin(tau)])
    p = BSplinePath.fit(tau, pts, n_control=20, degree=5)
    assert p.domain == (0.0, 2.0)
    assert np.max(np.abs(p(tau)[:, 0] - pts[:, 0])) < 1e-12  # the cubic is in the spline space
    assert np.max(np.abs(p(tau)[:, 1] - pts[:, 1])) < 1e-8


def test_clamped_uniform_knots() -> None:
    k = clamped_uniform_knots(8, 3, (1.0, 2.0))
    assert k.size == 8 + 3 + 1
    assert_allclose(k[:4], 1.0)
    assert_allclose(k[-4:], 2.0)
    assert_allclose(np.diff(k[3:-3]), 0.2)


@pytest.mark.parametrize(
    ("make", "tol"),
    [(lambda: example_path(1), 1e-11), (lambda: example_path(3), 1e-11), (figure_eight_path, 1e-10)],
)
def test_arc_length_against_quad(make: Callable[[], FlatPath], tol: float) -> None:
    p = make()
    lo, hi = p.domain
    knots = p.breakpoints()
    pts = knots[(knots > lo) & (knots < hi)]
    for tau in [lo + 0.1 * (hi - lo), lo + 0.5 * (hi - lo), lo + 0.77 * (hi - lo), hi]:
        inner = pts[pts < tau]
        ref, _ = quad(
            lambda s: float(p.speed(s)),
            lo,
            tau,
            points=inner if inner.size else None,
            limit=500,
            epsabs=1e-13,
            epsrel=1e-13,
        )
        assert float(p.arc_length(tau)) == pytest.approx(ref, rel=tol)
    assert p.length == pytest.approx(float(p.arc_length(hi)), rel=1e-15)
    assert float(p.arc_length(lo)) == 0.0


def test_ellipse_length() -> None:
    # perimeter of the ellipse with semi-axes 2, 1: 4 a E(e^2), E the complete elliptic integral
    from scipy.special import ellipe

    assert example_path(1).length == pytest.approx(4 * 2 * ellipe(1 - 0.25), rel=1e-12)
    assert _circle(1.7).length == pytest.approx(2 * math.pi * 1.7, rel=1e-13)


@pytest.mark.parametrize("make", [lambda: example_path(1), lambda: example_path(3), figure_eight_path])
def test_tau_from_arc_length_inverts(make: Callable[[], FlatPath]) -> None:
    p = make()
    tau = np.linspace(*p.domain, 37)
    s = p.arc_length(tau)
    assert np.all(np.diff(s) > 0)
    assert_allclose(p.tau_from_arc_length(s), tau, rtol=0, atol=1e-10 * (p.domain[1] - p.domain[0]))
    s_grid = np.linspace(0.0, p.length, 23)
    assert_allclose(p.arc_length(p.tau_from_arc_length(s_grid)), s_grid, rtol=0, atol=1e-10 * p.length)


@pytest.mark.parametrize("radius", [0.3, 1.0, 4.0])
def test_signed_curvature_of_circles(radius: float) -> None:
    tau = np.linspace(0, 2 * math.pi, 9)
    assert_allclose(_circle(radius, ccw=True).curvature(tau), 1.0 / radius, rtol=1e-13)
    assert_allclose(_circle(radius, ccw=False).curvature(tau), -1.0 / radius, rtol=1e-13)
    # a B-spline through points of a circle, traversed clockwise, has kappa close to -1/R
    phi = np.linspace(0.0, -math.pi, 40)
    arc = BSplinePath.from_waypoints(radius * np.column_stack([np.cos(phi), np.sin(phi)]))
    assert_allclose(arc.curvature(np.linspace(0.2, 0.8, 7)), -1.0 / radius, rtol=1e-6)


def test_heading_uses_atan2_in_all_quadrants() -> None:
    p = _circle(1.0)
    tau = np.array([0.3, 1.8, 3.5, 5.0])  # tangent directions in all four quadrants
    tangent = p(tau, 1)
    h = p.heading(tau)
    assert_allclose(
        np.column_stack([-np.sin(h), np.cos(h)]), tangent / np.hypot(*tangent.T)[:, None], atol=1e-14
    )
    assert np.all((h > -math.pi) & (h <= math.pi))


def test_trigonometric_derivatives_against_finite_differences() -> None:
    p = TrigonometricPath(
        np.array([0.7, 2.0, 3.1]),
        np.array([[1.0, 0.2], [0.3, -0.5], [0.05, 0.1]]),
        np.array([[0.1, 1.0], [-0.2, 0.4], [0.1, 0.02]]),
        np.array([1.0, -2.0]),
        (-1.0, 4.0),
    )
    tau = np.linspace(-0.9, 3.9, 25)
    _fd_check(p, tau, 1e-3, atol=1e-9)
    assert_allclose(p(0.0), [1.0 + 1.0 + 0.3 + 0.05, -2.0 + 0.2 - 0.5 + 0.1], atol=1e-15)
    # fifth derivative in closed form too
    w = p.frequencies
    ref = -(w**5 * np.sin(w * 1.3)) @ p.cos_coefficients + (w**5 * np.cos(w * 1.3)) @ p.sin_coefficients
    assert_allclose(p(1.3, 5), ref, atol=1e-12)


# --- the figure-eight of the velocity-profile examples (correction 8) -------------------------


def _corrected_figure_eight(tau: np.ndarray) -> np.ndarray:
    first = tau <= 1.5 * math.pi
    y = np.where(first, 2.0 * np.sin(tau) + 2.0, -2.0 * np.sin(tau) - 2.0)
    return np.column_stack([4.0 * np.cos(tau), y])


def test_figure_eight_is_c3_exact_limits() -> None:
    """Continuous derivatives up to order 3 (and 4) across every knot: left and right limits of
    the polynomial pieces agree."""
    p = figure_eight_path()
    assert p.degree == 5
    for dim in range(2):
        pp = PPoly.from_spline(BSpline(p.knots, p.control_points[:, dim], p.degree))
        widths = np.diff(pp.x)
        cells = np.flatnonzero(widths > 0)
        assert cells.size > 10
        for k in range(4):
            d = pp.derivative(k)
            left = np.array([np.polyval(d.c[:, i], widths[i]) for i in cells[:-1]])  # end of piece i
            right = d.c[-1, cells[1:]]  # start of piece i+1
            scale = float(np.abs(right).max())
            assert_allclose(left, right, rtol=0, atol=1e-12 * scale, err_msg=f"dim {dim}, order {k}")


def test_figure_eight_is_c3_through_the_api() -> None:
    p = figure_eight_path()
    inner = np.unique(p.knots)[1:-1]
    eps = 1e-7
    for k in range(4):
        jump = np.abs(p(inner + eps, k) - p(inner - eps, k)).max()
        bound = 2 * eps * np.abs(p(np.linspace(*p.domain, 2001), k + 1)).max()
        assert jump <= 1.5 * bound, k
    # the paper's piecewise curve is only C1: its second derivative jumps at 3 pi / 2
    j = 1.5 * math.pi
    second = [
        np.array([-4 * math.cos(j), -2 * math.sin(j)]),  # piece 1: (4 cos, 2 sin + 2)''
        np.array([-4 * math.cos(j), 2 * math.sin(j)]),  # piece 2: (4 cos, -2 sin - 2)''
    ]
    assert np.abs(second[0] - second[1]).max() == pytest.approx(4.0)
    # and its curvature goes from +1/8 to -1/8 there (a jump of 1/4); tangent (4, 0) on both sides
    kappa = [(4.0 * d[1] - 0.0 * d[0]) / 4.0**3 for d in second]
    assert kappa == pytest.approx([0.125, -0.125])


def test_figure_eight_is_close_to_the_corrected_curve() -> None:
    p = figure_eight_path()
    assert p.domain == pytest.approx((0.0, 3 * math.pi))
    tau = np.linspace(0.0, 3 * math.pi, 4001)
    err = np.hypot(*(p(tau) - _corrected_figure_eight(tau)).T)
    assert err.max() < 5e-3
    away = np.abs(tau - 1.5 * math.pi) > 0.6
    assert err[away].max() < 1e-3
    # it is continuous at the joint and its curvature passes smoothly from +1/8 to -1/8
    assert_allclose(p(1.5 * math.pi), [0.0, 0.0], atol=5e-3)
    kappa = p.curvature(np.array([1.5 * math.pi - 1.0, 1.5 * math.pi + 1.0]))
    assert kappa[0] > 0.1 and kappa[1] < -0.1
    assert np.max(np.abs(np.diff(p.curvature(tau)))) < 1e-2
