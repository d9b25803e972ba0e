"""Bad input at the public entry points: one message each, naming the parameter and what was
expected (DESIGN: validate at public entry points, never assert)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

import flatpush as fp
from flatpush.flatness import states_inputs_along_path, states_inputs_from_flat
from flatpush.geometry import beta_limit_surface, beta_uniform
from flatpush.paths import BSplinePath, TrigonometricPath, clamped_uniform_knots, example_path
from flatpush.pressure import beta_from_points, beta_from_pressure, maxent_pressure
from flatpush.simulate import InputSignal
from flatpush.timing import (
    constant_speed,
    curvature_speed,
    path_time,
    piecewise_z,
    speed_profile,
    trapezoidal_speed,
)

NAN, INF = float("nan"), float("inf")
M = fp.SliderPusher(1.0, 1.0, 0.2)
P = example_path(1)
# every control point equal: zero speed everywhere, the heading is undefined
STILL = BSplinePath.from_waypoints([[1.0, 1.0]] * 6)
KNOTS = clamped_uniform_knots(6, 5)
NAN_POINTS = np.array([[0, 0], [1, NAN], [2, 0], [3, 0], [4, 0], [5, 0]], dtype=float)


def _uniform(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.ones_like(x)


def _push(t: float) -> list[float]:
    return [0.0, 1.0]


POSITIVE = r"expected a finite number > 0"
NONNEG = r"expected a finite number >= 0"

CASES: list[tuple[str, Callable[[], object], str]] = [
    # slider geometry
    ("width zero", lambda: fp.SliderPusher(0.0, 1.0, 0.2), rf"^width: {POSITIVE}, got 0\.0$"),
    ("width negative", lambda: fp.SliderPusher(-1.0, 1.0, 0.2), rf"^width: {POSITIVE}, got -1\.0$"),
    ("width nan", lambda: fp.SliderPusher(NAN, 1.0, 0.2), rf"^width: {POSITIVE}, got nan$"),
    ("width inf", lambda: fp.SliderPusher(INF, 1.0, 0.2), rf"^width: {POSITIVE}, got inf$"),
    ("width string", lambda: fp.SliderPusher("1", 1.0, 0.2), rf"^width: {POSITIVE}, got '1'$"),  # type: ignore[arg-type]
    ("length zero", lambda: fp.SliderPusher(1.0, 0.0, 0.2), rf"^length: {POSITIVE}, got 0\.0$"),
    ("length negative", lambda: fp.SliderPusher(1.0, -2.0, 0.2), rf"^length: {POSITIVE}, got -2\.0$"),
    ("radius negative", lambda: fp.SliderPusher(1.0, 1.0, -0.1), rf"^pusher_radius: {NONNEG}, got -0\.1$"),
    ("radius nan", lambda: fp.SliderPusher(1.0, 1.0, NAN), rf"^pusher_radius: {NONNEG}, got nan$"),
    (
        "beta unknown string",
        lambda: fp.SliderPusher(1.0, 1.0, 0.2, "friction"),
        r"^beta: expected 'uniform', 'limit_surface' or a number > 0, got 'friction'$",
    ),
    ("beta zero", lambda: fp.SliderPusher(1.0, 1.0, 0.2, 0.0), rf"^beta: {POSITIVE}, got 0\.0$"),
    ("beta negative", lambda: fp.SliderPusher(1.0, 1.0, 0.2, -0.3), rf"^beta: {POSITIVE}, got -0\.3$"),
    ("beta nan", lambda: fp.SliderPusher(1.0, 1.0, 0.2, NAN), rf"^beta: {POSITIVE}, got nan$"),
    ("beta bool", lambda: fp.SliderPusher(1.0, 1.0, 0.2, True), rf"^beta: {POSITIVE}, got True$"),
    ("beta_uniform width", lambda: beta_uniform(0.0, 1.0), rf"^width: {POSITIVE}, got 0\.0$"),
    ("beta_limit_surface length", lambda: beta_limit_surface(1.0, -1.0), rf"^length: {POSITIVE}, got -1\.0$"),
    ("beta_limit_surface nan", lambda: beta_limit_surface(NAN, 1.0), rf"^width: {POSITIVE}, got nan$"),
    # pressure
    (
        "beta_from_pressure kind",
        lambda: beta_from_pressure(_uniform, 1.0, 1.0, kind="friction"),  # type: ignore[arg-type]
        r"^kind: expected 'least_work' or 'limit_surface', got 'friction'$",
    ),
    (
        "beta_from_points kind",
        lambda: beta_from_points([[0.0, 0.0]], [1.0], kind="rms"),  # type: ignore[arg-type]
        r"^kind: expected 'least_work' or 'limit_surface', got 'rms'$",
    ),
    (
        "beta_from_pressure width",
        lambda: beta_from_pressure(_uniform, -1.0, 1.0),
        rf"^width: {POSITIVE}, got -1\.0$",
    ),
    (
        "rho not callable",
        lambda: beta_from_pressure(1.0, 1.0, 1.0),  # type: ignore[arg-type]
        r"^rho: expected a callable rho\(qx, qy\)",
    ),
    (
        "rho off centre",
        lambda: beta_from_pressure(lambda x, y: 1.0 + x, 1.0, 1.0),
        r"^rho: expected a pressure whose centre lies at the slider's centroid",
    ),
    (
        "weights negative",
        lambda: beta_from_points([[1.0, 0.0], [-1.0, 0.0]], [1.0, -1.0]),
        r"^weights: expected non-negative values, not all zero$",
    ),
    (
        "maxent beta too large",
        lambda: maxent_pressure(1.0, 1.0, 0.8, "least_work"),
        r"^beta: expected a value < half the diagonal \(0\.707107\), got 0\.8$",
    ),
    # paths
    (
        "nan control point",
        lambda: BSplinePath(KNOTS, NAN_POINTS, 5),
        r"^control_points: expected finite numbers, got non-finite values$",
    ),
    (
        "nan waypoint",
        lambda: BSplinePath.from_waypoints(NAN_POINTS),
        r"^points: expected finite numbers, got non-finite values$",
    ),
    (
        "too few control points",
        lambda: BSplinePath(clamped_uniform_knots(6, 5)[:-1], np.zeros((5, 2)), 5),
        r"^control_points: expected at least degree \+ 1 = 6 points, got 5$",
    ),
    (
        "trig nan coefficient",
        lambda: TrigonometricPath(
            np.array([1.0]), np.array([[NAN, 0.0]]), np.zeros((1, 2)), np.zeros(2), (0.0, 1.0)
        ),
        r"^cos_coefficients: expected finite numbers, got non-finite values$",
    ),
    (
        "trig empty domain",
        lambda: TrigonometricPath(
            np.array([1.0]), np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(2), (1.0, 0.0)
        ),
        r"^tau_range: expected lo < hi, got \(1\.0, 0\.0\)$",
    ),
    ("tau outside domain", lambda: P(25.0), r"^tau: expected values in \[0, 20\], got \[25, 25\]$"),
    ("negative order", lambda: P(1.0, order=-1), r"^order: expected an integer >= 0, got -1$"),
    ("example number", lambda: example_path(4), r"^number: expected 1, 2 or 3, got 4$"),
    ("example T", lambda: example_path(1, T=0.0), rf"^T: {POSITIVE}, got 0\.0$"),
    # the heading is undefined where the slider does not move
    (
        "zero speed, trajectory_from_path",
        lambda: fp.trajectory_from_path(M, STILL, path_time(STILL)),
        r"^path: expected a nonzero speed \|dzeta\| > 0 \(the heading is undefined where it is zero\), got .* at sample 0$",
    ),
    (
        "zero speed, states_inputs_along_path",
        lambda: states_inputs_along_path(M, STILL.derivatives(np.linspace(0, 1, 5)), np.ones(5)),
        r"^path: expected a nonzero speed \|dzeta\| > 0",
    ),
    (
        "zero speed, states_inputs_from_flat",
        lambda: states_inputs_from_flat(M, np.zeros((5, 3, 2))),
        r"^zeta_derivs: expected a nonzero speed \|dzeta\| > 0 .*, got 0 at sample 0$",
    ),
    (
        "flat derivs shape",
        lambda: states_inputs_from_flat(M, np.zeros((4, 2))),
        r"^zeta_derivs: expected shape \(5, \.\.\., 2\) \(orders 0 to 4 of zeta\), got \(4, 2\)$",
    ),
    (
        "tau_dot nan",
        lambda: states_inputs_along_path(M, P.derivatives(np.array([1.0])), np.array([NAN])),
        r"^tau_dot: expected finite numbers, got non-finite values$",
    ),
    # time laws
    ("constant_speed T zero", lambda: constant_speed(P, T=0.0), rf"^T: {POSITIVE}, got 0\.0$"),
    ("constant_speed T nan", lambda: constant_speed(P, T=NAN), rf"^T: {POSITIVE}, got nan$"),
    ("constant_speed speed", lambda: constant_speed(P, speed=-1.0), rf"^speed: {POSITIVE}, got -1\.0$"),
    ("constant_speed neither", lambda: constant_speed(P), r"^T: expected exactly one of T or speed$"),
    ("trapezoidal T negative", lambda: trapezoidal_speed(P, -1.0), rf"^T: {POSITIVE}, got -1\.0$"),
    ("trapezoidal T nan", lambda: trapezoidal_speed(P, NAN), rf"^T: {POSITIVE}, got nan$"),
    (
        "trapezoidal ramp",
        lambda: trapezoidal_speed(P, 1.0, ramp=0.7),
        r"^ramp: expected a fraction in \(0, 0\.5\], got 0\.7$",
    ),
    ("curvature T zero", lambda: curvature_speed(P, 0.0, 1.0), rf"^T: {POSITIVE}, got 0\.0$"),
    ("curvature T nan", lambda: curvature_speed(P, NAN, 1.0), rf"^T: {POSITIVE}, got nan$"),
    ("kappa0 zero", lambda: curvature_speed(P, 1.0, 0.0), rf"^kappa0: {POSITIVE}, got 0\.0$"),
    ("kappa0 negative", lambda: curvature_speed(P, 1.0, -2.0), rf"^kappa0: {POSITIVE}, got -2\.0$"),
    ("kappa0 nan", lambda: curvature_speed(P, 1.0, NAN), rf"^kappa0: {POSITIVE}, got nan$"),
    ("speed_profile T zero", lambda: speed_profile(P, np.ones_like, 0.0), rf"^T: {POSITIVE}, got 0\.0$"),
    ("speed_profile T inf", lambda: speed_profile(P, np.ones_like, INF), rf"^T: {POSITIVE}, got inf$"),
    (
        "speed_profile not callable",
        lambda: speed_profile(P, 3.0, 1.0),  # type: ignore[arg-type]
        r"^vhat: expected a callable speed profile vhat\(t\), got 3\.0$",
    ),
    (
        "speed_profile negative",
        lambda: speed_profile(P, lambda t: -np.ones_like(t), 1.0),
        r"^vhat: expected finite values >= 0 on \[0, T\]$",
    ),
    ("piecewise_z negative", lambda: piecewise_z([0, 1, 2], [1, -1, 1]), r"^z: expected values >= 0$"),
    (
        "piecewise_z stall",
        lambda: piecewise_z([0, 1, 2], [0, 0, 1]),
        r"^z: expected no two consecutive zeros \(the motion would stall\)$",
    ),
    (
        "piecewise_z grid",
        lambda: piecewise_z([0, 2, 1], [1, 1, 1]),
        r"^grid: expected increasing nodes with one z per node$",
    ),
    ("piecewise_z nan", lambda: piecewise_z([0, 1, 2], [1, NAN, 1]), r"^z: expected finite numbers"),
    (
        "trajectory n",
        lambda: fp.trajectory_from_path(M, P, path_time(P), n=1),
        r"^n: expected an integer >= 2, got 1$",
    ),
    (
        "trajectory t outside",
        lambda: fp.trajectory_from_path(M, P, path_time(P), t=[0.0, 30.0]),
        r"^t: expected times in \[0, 20\]$",
    ),
    # simulation
    (
        "bad hold",
        lambda: InputSignal(np.array([0.0, 1.0]), np.zeros((2, 2)), "cubic"),  # type: ignore[arg-type]
        r"^hold: expected 'linear' or 'zoh', got 'cubic'$",
    ),
    (
        "signal times",
        lambda: InputSignal(np.array([0.0, 0.0]), np.zeros((2, 2))),
        r"^t: expected strictly increasing sample times, one per row of values$",
    ),
    (
        "x0 too short",
        lambda: fp.simulate(M, [0.0, 0.0, 0.0], _push, (0.0, 1.0)),
        r"^x0: expected shape \(4,\) = \(x_s, y_s, theta_s, c\), got \(3,\)$",
    ),
    (
        "x0 two rows",
        lambda: fp.simulate(M, np.zeros((2, 4)), _push, (0.0, 1.0)),
        r"^x0: expected shape \(4,\) = \(x_s, y_s, theta_s, c\), got \(2, 4\)$",
    ),
    (
        "x0 nan",
        lambda: fp.simulate(M, [0.0, 0.0, NAN, 0.0], _push, (0.0, 1.0)),
        r"^x0: expected finite numbers, got non-finite values$",
    ),
    (
        "pusher x0 shape",
        lambda: fp.simulate_pusher(M, np.zeros(5), 0.0, _push, (0.0, 1.0)),
        r"^x0: expected shape \(4,\) = \(x_s, y_s, theta_s, c\), got \(5,\)$",
    ),
    (
        "pusher x0 nan",
        lambda: fp.simulate_pusher(M, [NAN, 0.0, 0.0, 0.0], 0.0, _push, (0.0, 1.0)),
        r"^x0: expected finite numbers, got non-finite values$",
    ),
    (
        "pusher theta_p0",
        lambda: fp.simulate_pusher(M, np.zeros(4), [0.0, 1.0], _push, (0.0, 1.0)),  # type: ignore[arg-type]
        r"^theta_p0: expected a scalar heading \[rad\]$",
    ),
    (
        "noise sigma",
        lambda: fp.simulate(M, np.zeros(4), _push, (0.0, 1.0), noise_sigma=-1.0),
        rf"^noise_sigma: {NONNEG}, got -1\.0$",
    ),
    (
        "noise intervals",
        lambda: fp.simulate(M, np.zeros(4), _push, (0.0, 1.0), noise_sigma=0.1, noise_intervals=0),
        r"^noise_intervals: expected an integer >= 1, got 0$",
    ),
    (
        "t_span reversed",
        lambda: fp.simulate(M, np.zeros(4), _push, (1.0, 0.0)),
        r"^t_span: expected finite \(t0, t1\) with t1 > t0, got \(1\.0, 0\.0\)$",
    ),
    (
        "t_span missing",
        lambda: fp.simulate(M, np.zeros(4), _push),
        r"^t_span: expected \(t0, t1\) when inputs is a callable$",
    ),
    (
        "inputs not callable",
        lambda: fp.simulate(M, np.zeros(4), [0.0, 1.0], (0.0, 1.0)),  # type: ignore[arg-type]
        r"^inputs: expected an InputSignal or a callable u\(t\), got \[0\.0, 1\.0\]$",
    ),
    (
        "dynamics state shape",
        lambda: M.dynamics([0.0, 0.0, 0.0], [0.0, 1.0]),
        r"^state: expected an array whose last axis has length 4, got shape \(3,\)$",
    ),
]


@pytest.mark.parametrize(("call", "match"), [pytest.param(c, m, id=i) for i, c, m in CASES])
def test_bad_input_message(call: Callable[[], object], match: str) -> None:
    with pytest.raises(fp.InvalidInputError, match=match):
        call()


def test_messages_name_the_parameter_first() -> None:
    """Every message starts with 'name: expected ...' (what and what was expected)."""
    for name, call, _ in CASES:
        with pytest.raises(fp.InvalidInputError) as info:
            call()
        head = str(info.value).split(":", 1)
        assert len(head) == 2 and head[1].startswith(" expected"), (name, str(info.value))


def test_invalid_input_error_is_a_value_error() -> None:
    assert issubclass(fp.InvalidInputError, ValueError)
    assert issubclass(fp.InvalidInputError, fp.FlatpushError)
    with pytest.raises(ValueError, match=r"^width: expected a finite number > 0"):
        fp.SliderPusher(-1.0, 1.0, 0.2)
    assert not issubclass(fp.SolverError, ValueError)


def test_zero_speed_sample_is_located() -> None:
    """A path that stops in the middle: the message says where."""
    d = P.derivatives(np.linspace(0, 20, 5))
    d[1, 2] = 0.0
    with pytest.raises(fp.InvalidInputError, match=r"got 0 at sample 2$"):
        states_inputs_along_path(M, d, np.ones(5))


def test_valid_edge_values_are_accepted() -> None:
    """The boundaries that are allowed: r = 0, integer sides, numpy scalars, a ramp of 1/2."""
    assert fp.SliderPusher(1, 2, 0).alpha == 1.0
    assert fp.SliderPusher(np.float32(1.0), np.int64(1), np.float64(0.2)).width == 1.0  # type: ignore[arg-type]
    assert trapezoidal_speed(P, 4.0, ramp=0.5).T == 4.0
    assert math.isfinite(beta_limit_surface(1e-6, 1.0))
    # zero speed only at a single, isolated sample is rejected, tiny but nonzero speed is not
    d = P.derivatives(np.array([3.0]))
    d[1] *= 1e-6
    states_inputs_from_flat(M, d)


def test_negative_tau_dot_rejected() -> None:
    with pytest.raises(fp.InvalidInputError, match=r"^tau_dot: expected values >= 0"):
        states_inputs_along_path(M, P.derivatives(np.array([1.0, 2.0])), np.array([1.0, -1.0]))
