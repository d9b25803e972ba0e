"""Geometric factors beta_1, beta_2 (geometry.py) and of given pressures (pressure.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import dblquad

from flatpush.geometry import beta_limit_surface, beta_uniform, rectangle_quadrature
from flatpush.pressure import beta_from_points, beta_from_pressure, maxent_pressure

# Holds as written (docs/corrections.md): reference values of beta_2, 7 decimals
BETA2_REFERENCE = [
    (1.0, 1.0, 0.3825979),
    (1.0, 2.0, 0.5932334),
    (0.3, 1.7, 0.4393974),
    (1.0, 0.1, 0.2531915),
    (5.0, 0.5, 1.2659576),
]
SIDES = [(a, b) for a, b, _ in BETA2_REFERENCE] + [(2.0, 2.0), (0.05, 3.0)]


def _mean_distance_dblquad(a: float, b: float) -> float:
    """Independent reference: int ||q|| dA / A by scipy's adaptive dblquad, one quadrant x 4."""
    value, err = dblquad(lambda y, x: math.hypot(x, y), 0.0, a / 2, 0.0, b / 2, epsabs=1e-14, epsrel=1e-13)
    assert err < 1e-10 * a * b
    return 4.0 * value / (a * b)


def _mean_square_distance_dblquad(a: float, b: float) -> float:
    value, _ = dblquad(lambda y, x: x * x + y * y, 0.0, a / 2, 0.0, b / 2, epsabs=1e-14, epsrel=1e-13)
    return 4.0 * value / (a * b)


def _uniform(qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
    return np.ones_like(qx)


@pytest.mark.parametrize(("a", "b", "ref"), BETA2_REFERENCE)
def test_beta_limit_surface_reference_values(a: float, b: float, ref: float) -> None:
    assert beta_limit_surface(a, b) == pytest.approx(ref, abs=1e-7)


@pytest.mark.parametrize(("a", "b"), SIDES)
def test_beta_limit_surface_against_dblquad(a: float, b: float) -> None:
    assert beta_limit_surface(a, b) == pytest.approx(_mean_distance_dblquad(a, b), rel=1e-11)


@pytest.mark.parametrize(("a", "b"), SIDES)
def test_beta_limit_surface_equals_the_papers_two_closed_forms(a: float, b: float) -> None:
    # the main-text form and the appendix form are the same function
    d = math.hypot(a, b)
    main = a * a / (12 * b) * math.log((d + b) / a) - b * b / (12 * a) * math.log((d - a) / b) + d / 6
    appendix = (a**3 * math.log((d + b) / a) - b**3 * math.log((d - a) / b) + 2 * d * a * b) / (12 * a * b)
    assert beta_limit_surface(a, b) == pytest.approx(main, rel=1e-12)
    assert beta_limit_surface(a, b) == pytest.approx(appendix, rel=1e-12)


@pytest.mark.parametrize(("a", "b"), SIDES)
def test_beta_uniform_closed_form(a: float, b: float) -> None:
    assert beta_uniform(a, b) ** 2 == pytest.approx((a * a + b * b) / 12.0, rel=1e-14)
    assert beta_uniform(a, b) ** 2 == pytest.approx(_mean_square_distance_dblquad(a, b), rel=1e-11)


@pytest.mark.parametrize(("a", "b"), SIDES)
def test_beta_from_uniform_pressure_equals_closed_forms(a: float, b: float) -> None:
    assert beta_from_pressure(_uniform, a, b, kind="least_work") == pytest.approx(
        beta_uniform(a, b), rel=1e-8
    )
    assert beta_from_pressure(_uniform, a, b, kind="limit_surface") == pytest.approx(
        beta_limit_surface(a, b), rel=1e-8
    )


def test_beta_from_pressure_scales_out_the_force_unit() -> None:
    # only ratios of the pressure matter
    one = beta_from_pressure(lambda x, y: 1.0 + x * x, 1.0, 2.0, "limit_surface")
    many = beta_from_pressure(lambda x, y: 250.0 * (1.0 + x * x), 1.0, 2.0, "limit_surface")
    assert many == pytest.approx(one, rel=1e-13)


def test_beta_from_pressure_rim_pressure_increases_beta() -> None:
    # pressure at the rim resists rotation more than uniform pressure (paper, section 2)
    rim = beta_from_pressure(lambda x, y: x * x + y * y, 1.0, 1.0, "least_work")
    centre = beta_from_pressure(lambda x, y: np.exp(-10 * (x * x + y * y)), 1.0, 1.0, "least_work")
    assert centre < beta_uniform(1.0, 1.0) < rim


def test_rectangle_quadrature_integrates_polynomials_exactly() -> None:
    q, w = rectangle_quadrature(1.5, 0.7, n=8)
    assert w.sum() == pytest.approx(1.5 * 0.7, rel=1e-14)
    # int x^2 y^4 over [-a/2, a/2] x [-b/2, b/2]
    exact = (2 * 0.75**3 / 3) * (2 * 0.35**5 / 5)
    assert w @ (q[:, 0] ** 2 * q[:, 1] ** 4) == pytest.approx(exact, rel=1e-13)


def test_beta_from_points_discrete() -> None:
    pts = [[1.0, 0.0], [-1.0, 0.0], [0.0, 2.0], [0.0, -2.0]]
    w = [1.0, 1.0, 1.0, 1.0]
    assert beta_from_points(pts, w, "least_work") == pytest.approx(math.sqrt(2.5), rel=1e-14)
    assert beta_from_points(pts, w, "limit_surface") == pytest.approx(1.5, rel=1e-14)


# --- correction 7: the ratio beta_1 / beta_2 ------------------------------------------------


def _ratio(a: float, b: float) -> float:
    return beta_uniform(a, b) / beta_limit_surface(a, b)


def test_beta_ratio_square_and_elongated() -> None:
    assert _ratio(1.0, 1.0) == pytest.approx(1.067, abs=5e-4)
    assert _ratio(10.0, 1.0) == pytest.approx(1.146, abs=5e-4)
    # the paper's "roughly 20%" is wrong for the factors; only the squares differ by 14-31%
    assert _ratio(1.0, 1.0) ** 2 - 1 == pytest.approx(0.14, abs=0.01)
    assert _ratio(10.0, 1.0) ** 2 - 1 == pytest.approx(0.31, abs=0.01)
    assert not 1.15 < _ratio(1.0, 1.0) < 1.25


@pytest.mark.parametrize("aspect", [1.0, 1.7, 3.0, 10.0, 123.0])
def test_beta_ratio_symmetric_in_aspect(aspect: float) -> None:
    assert _ratio(aspect, 1.0) == pytest.approx(_ratio(1.0, aspect), rel=1e-13)
    # and scale invariant
    assert _ratio(3.0 * aspect, 3.0) == pytest.approx(_ratio(aspect, 1.0), rel=1e-13)


def test_beta_ratio_monotone_towards_thin_rod_limit() -> None:
    aspects = np.geomspace(1.0, 1e4, 40)
    ratios = np.array([_ratio(s, 1.0) for s in aspects])
    assert np.all(np.diff(ratios) > 0)
    assert ratios[-1] == pytest.approx(2.0 / math.sqrt(3.0), rel=1e-6)
    assert np.all(ratios < 2.0 / math.sqrt(3.0))


# --- appendix C: MaxEnt pressures that swap the factors ---------------------------------


@pytest.mark.parametrize(("a", "b"), [(1.0, 1.0), (1.0, 2.0)])
def test_maxent_pressures_reach_the_other_models_factor(a: float, b: float) -> None:
    rho1 = maxent_pressure(a, b, beta_limit_surface(a, b), "least_work", force=3.0)
    assert rho1.power == 2
    assert rho1.lam > 0  # beta_2 < beta_1: concentrated towards the centroid
    assert beta_from_pressure(rho1, a, b, "least_work") == pytest.approx(beta_limit_surface(a, b), rel=1e-9)
    rho2 = maxent_pressure(a, b, beta_uniform(a, b), "limit_surface")
    assert rho2.power == 1
    assert rho2.lam < 0  # beta_1 > beta_2: pushed towards the rim
    assert beta_from_pressure(rho2, a, b, "limit_surface") == pytest.approx(beta_uniform(a, b), rel=1e-9)
    # normalised to the force
    q, w = rectangle_quadrature(a, b, 64)
    assert w @ rho1(q[:, 0], q[:, 1]) == pytest.approx(3.0, rel=1e-10)
    assert_allclose(rho1(np.array([2 * a]), np.array([0.0])), 0.0)
