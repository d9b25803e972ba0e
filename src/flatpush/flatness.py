"""Differential flatness of the slider-pusher in zeta = (x_s, y_s) (paper section 3, app. D).

Every state and input follows from zeta and its first four derivatives:
``theta_s = atan2(-xdot, ydot)`` (correction 1), ``c = beta^2 kappa`` with the signed curvature
``kappa``, ``v_n = (1 + beta^2 kappa^2) |zeta dot|`` (correction 3), ``v_t = cdot + alpha
thetadot``, the pusher pose ``p_s + R(theta_s) (c, -alpha)``,
``theta_p = theta_s + atan2(-v_t, v_n)``, ``v_p = sqrt(v_t^2 + v_n^2)`` and
``omega_p = thetadot_s + d/dt atan2(-v_t, v_n)``.

The system is driftless, so along a geometric path zeta(tau) every state depends on the path
alone (Theorem 2) and every input equals ``tau_dot`` times its value at unit rate
(correction 4). :func:`flat_expressions` is written once for numpy arrays and CasADi symbols.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ._validate import check_array
from .errors import InvalidInputError
from .model import SliderPusher, dk_rates

__all__ = [
    "INPUT_NAMES",
    "STATE_NAMES",
    "SlideMap",
    "flat_expressions",
    "flat_from_states",
    "input_expressions",
    "mean_accelerations",
    "pusher_velocity",
    "states_inputs_along_path",
    "states_inputs_from_flat",
    "tau_derivatives_from_z",
    "time_derivatives_from_path",
]

STATE_NAMES = ("x_s", "y_s", "theta_s", "c", "x_p", "y_p", "theta_p")
"""The states, in the order of every state array: slider position [m] and heading [rad],
contact offset [m], pusher position [m] and heading [rad]."""
INPUT_NAMES = ("v_t", "v_n", "v_p", "omega_p")
"""The inputs, in the order of every input array: the tangential and normal inputs of eq.
(dk) [m/s], the pusher's speed [m/s] and its turn rate [rad/s]."""


def mean_accelerations(t: npt.ArrayLike, v_p: npt.ArrayLike, theta_p: npt.ArrayLike) -> NDArray[np.float64]:
    """The length of the pusher's mean acceleration over each step between samples
    [m/s^2], shape (n - 1,): ``|Delta (xdot_p, ydot_p)| / Delta t`` of :func:`pusher_velocity`,
    0 over steps of no length. It never exceeds the largest acceleration within the step,
    so it checks a bound on the acceleration vector from samples alone.

    Examples
    --------
    >>> mean_accelerations([0.0, 1.0, 1.0, 2.0], [0.0, 1.0, 1.0, 1.0], [0.0, 0.0, 1.0, 1.0]).tolist()
    [1.0, 0.0, 0.0]
    """
    step = np.diff(np.asarray(t, dtype=np.float64))
    change = np.linalg.norm(np.diff(pusher_velocity(v_p, theta_p), axis=0), axis=-1)
    moved = step > 0.0
    return np.asarray(np.where(moved, change / np.where(moved, step, 1.0), 0.0))


@dataclass(frozen=True)
class SlideMap:
    """The flat maps of a push that slides one way along the face, with friction ``mu``.

    The force on the slider is body-fixed: the face's normal tilted by ``phi = sign
    atan(mu)`` towards the slip (``sign`` +1 sliding up, along +x, or -1 down). Under the
    ellipsoidal limit surface the centre's velocity is parallel to it, so the centre stays
    a flat output with the heading ``theta = atan2(-xdot, ydot) + phi``, the offset ``c =
    beta^2 kappa / cos(phi) - sign mu h`` and the centre's body velocity ``|zeta dot| (sin
    phi, cos phi)``. ``mu = 0`` is the frictionless map.

    Attributes
    ----------
    mu : float
        Friction coefficient, >= 0.
    sign : {1, -1}
        The slip's direction along the face.
    h : float
        The face's distance from the centre [m].

    Examples
    --------
    >>> m = SlideMap(0.5, -1, 0.2)
    >>> round(m.tilt, 6), round(m.shift, 6)
    (-0.463648, -0.1)
    """

    mu: float
    sign: int
    h: float

    @property
    def tilt(self) -> float:
        """``phi = sign atan(mu)`` [rad]."""
        return self.sign * math.atan(self.mu)

    @property
    def shift(self) -> float:
        """``sign mu h`` [m]: the offset of the force's line at the centre."""
        return self.sign * self.mu * self.h


def input_expressions(
    derivs: Any, beta: Any, alpha: float, ops: ModuleType | Any = np, slide: SlideMap | None = None
) -> dict[str, Any]:
    """The inputs and the contact offset as functions of zeta's derivatives, for any backend.

    Parameters
    ----------
    derivs : sequence of 4 or 5 pairs
        ``[(x, y), (xdot, ydot), ..., (x, y)]`` as for :func:`flat_expressions`; the
        positions are not used.
    beta, alpha : float
    ops : module
        Provides ``sqrt`` (numpy, casadi or :data:`flatpush._forward.ops`).
    slide : SlideMap, optional
        A push that slides one way with friction; None for the frictionless contact.

    Returns
    -------
    dict
        ``c, v_t, v_n, v_p, omega_p`` and the auxiliary ``speed`` (|zeta dot|), ``kappa``,
        ``thetadot_s``.
    """
    (x1, y1), (x2, y2), (x3, y3), (x4, y4) = derivs[1:5]
    b2 = beta * beta
    q = x1 * x1 + y1 * y1
    s = ops.sqrt(q)
    n0 = x1 * y2 - x2 * y1  # |zeta dot|^3 kappa
    n1 = x1 * y3 - x3 * y1  # d n0 / dt
    n2 = x2 * y3 + x1 * y4 - x4 * y1 - x3 * y2  # d^2 n0 / dt^2
    p0 = x1 * x2 + y1 * y2  # (d q / dt) / 2
    p1 = x2 * x2 + y2 * y2 + x1 * x3 + y1 * y3  # d p0 / dt
    q32 = q * s
    q52 = q32 * q
    q72 = q52 * q
    thetadot = n0 / q
    thetaddot = n1 / q - 2.0 * n0 * p0 / (q * q)
    kappa = n0 / q32
    kappa1 = n1 / q32 - 3.0 * n0 * p0 / q52
    kappa2 = n2 / q32 - 3.0 * (2.0 * n1 * p0 + n0 * p1) / q52 + 15.0 * n0 * p0 * p0 / q72
    if slide is None:
        c = b2 * kappa
        v_n = (1.0 + b2 * kappa * kappa) * s
        v_n_dot = 2.0 * b2 * kappa * kappa1 * s + (1.0 + b2 * kappa * kappa) * p0 / s
        v_t = b2 * kappa1 + alpha * thetadot
        v_t_dot = b2 * kappa2 + alpha * thetaddot
    else:
        # the pusher's centre (c, -alpha) in the body frame: the centre's body velocity
        # s (sin phi, cos phi) plus thetadot (alpha, c) plus (cdot, 0)
        sin_f, cos_f = math.sin(slide.tilt), math.cos(slide.tilt)
        g = b2 / cos_f
        c = g * kappa - slide.shift
        c1, c2 = g * kappa1, g * kappa2
        s1 = p0 / s
        v_t = s * sin_f + alpha * thetadot + c1
        v_t_dot = s1 * sin_f + alpha * thetaddot + c2
        v_n = s * cos_f + c * thetadot
        v_n_dot = s1 * cos_f + c1 * thetadot + c * thetaddot
    speed2 = v_t * v_t + v_n * v_n
    return {
        "c": c,
        "v_t": v_t,
        "v_n": v_n,
        "v_p": ops.sqrt(speed2),
        "omega_p": thetadot + (v_t * v_n_dot - v_n * v_t_dot) / speed2,
        "speed": s,
        "kappa": kappa,
        "thetadot_s": thetadot,
    }


def pusher_velocity(v_p: npt.ArrayLike, theta_p: npt.ArrayLike) -> NDArray[np.float64]:
    """The pusher's velocity in the world [m/s], shape ``(..., 2)``: its speed ``v_p`` along
    its heading ``theta_p`` (the direction of its y-axis, as for the slider),
    ``v_p (-sin theta_p, cos theta_p)``.

    A unicycle drives along its heading; a holonomic pusher has none, and ``theta_p`` and
    ``omega_p`` of the flat maps are then the direction of its velocity and the rate at which
    that turns. Its acceleration is the rate of this vector, of length
    ``sqrt((d v_p / dt)^2 + (v_p omega_p)^2)``.

    Examples
    --------
    >>> pusher_velocity(2.0, 0.0).tolist()
    [-0.0, 2.0]
    """
    v = np.asarray(v_p, dtype=np.float64)
    th = np.asarray(theta_p, dtype=np.float64)
    return np.stack([-v * np.sin(th), v * np.cos(th)], axis=-1)


def flat_expressions(
    derivs: Any, beta: Any, alpha: float, ops: ModuleType | Any = np, slide: SlideMap | None = None
) -> dict[str, Any]:
    """States and inputs as functions of zeta and its derivatives, for any backend.

    Parameters
    ----------
    derivs : sequence of 5 pairs
        ``[(x, y), (xdot, ydot), ..., (x, y)]``: zeta and its derivatives of orders
        0 to 4 with respect to time (or to the path coordinate, for unit-rate inputs), each
        component an array or a CasADi symbol.
    beta, alpha : float
        The model's geometric factor and ``b/2 + r`` [m]; beta may be a CasADi symbol.
    ops : module
        Provides ``sqrt``, ``arctan2`` or ``atan2``, ``sin`` and ``cos`` (numpy or casadi).
    slide : SlideMap, optional
        A push that slides one way with friction (:class:`SlideMap`); None for the
        frictionless contact.

    Returns
    -------
    dict
        ``x_s, y_s, theta_s, c, x_p, y_p, theta_p, v_t, v_n, v_p, omega_p`` and the auxiliary
        ``speed`` (|zeta dot|), ``kappa``, ``thetadot_s``. ``theta_s`` and ``theta_p`` are not
        unwrapped.
    """
    atan2 = getattr(ops, "arctan2", None) or ops.atan2
    (x, y), (x1, y1) = derivs[:2]
    out = input_expressions(derivs, beta, alpha, ops, slide)
    c = out["c"]
    theta = atan2(-x1, y1)
    if slide is not None:
        theta = theta + slide.tilt
    sin_th, cos_th = ops.sin(theta), ops.cos(theta)
    return {
        "x_s": x,
        "y_s": y,
        "theta_s": theta,
        "c": c,
        "x_p": x + alpha * sin_th + c * cos_th,
        "y_p": y - alpha * cos_th + c * sin_th,
        "theta_p": theta + atan2(-out["v_t"], out["v_n"]),
        **{k: out[k] for k in ("v_t", "v_n", "v_p", "omega_p", "speed", "kappa", "thetadot_s")},
    }


def _check_derivs(name: str, derivs: npt.ArrayLike) -> NDArray[np.float64]:
    d = check_array(name, derivs)
    if d.ndim < 2 or d.shape[0] != 5 or d.shape[-1] != 2:
        raise InvalidInputError(f"{name}: expected shape (5, ..., 2) (orders 0 to 4 of zeta), got {d.shape}")
    return d


def _check_speed(name: str, speed: NDArray[np.float64]) -> None:
    scale = max(1.0, float(np.max(speed, initial=0.0)))
    bad = np.flatnonzero(np.ravel(speed) <= 1e-10 * scale)
    if bad.size:
        raise InvalidInputError(
            f"{name}: expected a nonzero speed |dzeta| > 0 (the heading is undefined where it is "
            f"zero), got {float(np.ravel(speed)[bad[0]]):.3g} at sample {int(bad[0])}"
        )


def _stack(
    expr: dict[str, Any], tau_dot: NDArray[np.float64] | float = 1.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    states = np.stack(np.broadcast_arrays(*(expr[k] for k in STATE_NAMES)), axis=-1)
    states[..., 6] = np.arctan2(np.sin(states[..., 6]), np.cos(states[..., 6]))
    inputs = np.stack(np.broadcast_arrays(*(expr[k] for k in INPUT_NAMES)), axis=-1)
    inputs = inputs * np.asarray(tau_dot)[..., None]
    return states, inputs


def states_inputs_from_flat(
    model: SliderPusher, zeta_derivs: npt.ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """States and inputs from zeta and its time derivatives.

    Parameters
    ----------
    model : SliderPusher
    zeta_derivs : array_like, shape (5, ..., 2)
        ``zeta, zeta dot, ..., zeta''''`` in [m], [m/s], ... [m/s^4].

    Returns
    -------
    states : ndarray, shape (..., 7)
        ``x_s, y_s, theta_s, c, x_p, y_p, theta_p`` (:data:`STATE_NAMES`); angles in
        (-pi, pi], unwrap them along a trajectory.
    inputs : ndarray, shape (..., 4)
        ``v_t, v_n, v_p, omega_p`` (:data:`INPUT_NAMES`).

    Raises
    ------
    InvalidInputError
        Where zeta dot is zero (the heading is undefined there).

    Examples
    --------
    >>> m = SliderPusher(1.0, 1.0, 0.2)
    >>> d = np.zeros((5, 2)); d[1] = [0.0, 1.0]  # straight up at 1 m/s
    >>> x, u = states_inputs_from_flat(m, d)
    >>> u.round(6).tolist()
    [0.0, 1.0, 1.0, 0.0]
    """
    d = _check_derivs("zeta_derivs", zeta_derivs)
    _check_speed("zeta_derivs", np.hypot(d[1, ..., 0], d[1, ..., 1]))
    expr = flat_expressions([(d[k, ..., 0], d[k, ..., 1]) for k in range(5)], model.beta, model.alpha)
    return _stack(expr)


def states_inputs_along_path(
    model: SliderPusher, path_derivs: npt.ArrayLike, tau_dot: npt.ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """States and inputs along a geometric path zeta(tau) traversed at rate ``tau_dot``.

    The states depend on the path derivatives only; the inputs are ``tau_dot`` times their
    unit-rate values (correction 4), so the pusher may be at rest (``tau_dot = 0``).

    Parameters
    ----------
    model : SliderPusher
    path_derivs : array_like, shape (5, ..., 2)
        ``zeta, zeta', ..., zeta''''`` with respect to the path coordinate tau.
    tau_dot : array_like, shape (...)
        d tau / dt [1/s], >= 0.

    Returns
    -------
    states : ndarray, shape (..., 7)
    inputs : ndarray, shape (..., 4)
    """
    d = _check_derivs("path_derivs", path_derivs)
    rate = check_array("tau_dot", tau_dot)
    if np.any(rate < 0):
        raise InvalidInputError(
            f"tau_dot: expected values >= 0 (the pusher cannot pull), got {float(rate.min())!r}"
        )
    _check_speed("path", np.hypot(d[1, ..., 0], d[1, ..., 1]))
    expr = flat_expressions([(d[k, ..., 0], d[k, ..., 1]) for k in range(5)], model.beta, model.alpha)
    return _stack(expr, rate)


def time_derivatives_from_path(path_derivs: npt.ArrayLike, tau_derivs: npt.ArrayLike) -> NDArray[np.float64]:
    """Time derivatives of zeta(tau(t)) by the chain rule (paper eq. (4), to order 4).

    Parameters
    ----------
    path_derivs : array_like, shape (5, ..., 2)
        zeta and its derivatives with respect to tau.
    tau_derivs : array_like, shape (4, ...)
        ``tau dot, tau ddot, tau dddot, tau ddddot``.

    Returns
    -------
    ndarray, shape (5, ..., 2)
        zeta and its time derivatives.
    """
    d = _check_derivs("path_derivs", path_derivs)
    t1, t2, t3, t4 = (np.asarray(v, dtype=np.float64)[..., None] for v in np.asarray(tau_derivs))
    return np.stack(
        [
            d[0],
            d[1] * t1,
            d[1] * t2 + d[2] * t1**2,
            d[1] * t3 + 3.0 * d[2] * t1 * t2 + d[3] * t1**3,
            d[1] * t4 + d[2] * (4.0 * t1 * t3 + 3.0 * t2**2) + 6.0 * d[3] * t1**2 * t2 + d[4] * t1**4,
        ]
    )


def tau_derivatives_from_z(
    z: npt.ArrayLike, dz: npt.ArrayLike, ddz: npt.ArrayLike, v: npt.ArrayLike
) -> NDArray[np.float64]:
    """Time derivatives of tau from ``z = tau_dot^2`` and its tau-derivatives (correction 5).

    ``tau_dot = sqrt(z)``, ``tau_ddot = z'/2``, ``tau_dddot = sqrt(z) z''/2`` and
    ``tau_ddddot = z v/2 + z' z''/4`` with ``v = z'''``.

    Returns
    -------
    ndarray, shape (4, ...)
    """
    z_, dz_, ddz_, v_ = (np.asarray(a, dtype=np.float64) for a in (z, dz, ddz, v))
    root = np.sqrt(z_)
    return np.stack([root, 0.5 * dz_, 0.5 * root * ddz_, 0.5 * z_ * v_ + 0.25 * dz_ * ddz_])


def flat_from_states(
    model: SliderPusher,
    states: npt.ArrayLike,
    inputs: npt.ArrayLike,
    input_rates: npt.ArrayLike | None = None,
) -> NDArray[np.float64]:
    """The inverse map: zeta and its time derivatives from states and inputs.

    ``zeta = (x_s, y_s)``; ``zeta dot = g v_n e(theta)`` with ``g = beta^2 / (beta^2 + c^2)``
    and ``e = (-sin theta, cos theta)``; with the input rates also ``zeta ddot``.

    Parameters
    ----------
    model : SliderPusher
    states : array_like, shape (..., 4)
        ``(x_s, y_s, theta_s, c)``.
    inputs : array_like, shape (..., 2)
        ``(v_t, v_n)``.
    input_rates : array_like, shape (..., 2), optional
        ``(vdot_t, vdot_n)``.

    Returns
    -------
    ndarray, shape (2 or 3, ..., 2)
        zeta, zeta dot and, given the rates, zeta ddot.
    """
    x = check_array("states", states, last_dim=4)
    u = check_array("inputs", inputs, last_dim=2)
    th, c, v_n = x[..., 2], x[..., 3], u[..., 1]
    b2 = model.beta**2
    g = b2 / (b2 + c * c)
    e = np.stack([-np.sin(th), np.cos(th)], -1)
    out = [x[..., :2], (g * v_n)[..., None] * e]
    if input_rates is not None:
        du = check_array("input_rates", input_rates, last_dim=2)
        _, _, thetadot, cdot = dk_rates(th, c, u[..., 0], v_n, model.beta, model.alpha)
        gdot = -2.0 * b2 * c * cdot / (b2 + c * c) ** 2
        e_dot = -thetadot[..., None] * np.stack([np.cos(th), np.sin(th)], -1)
        out.append((gdot * v_n + g * du[..., 1])[..., None] * e + (g * v_n)[..., None] * e_dot)
    return np.stack(np.broadcast_arrays(*out))
