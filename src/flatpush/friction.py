"""Friction at the pusher-slider contact: the motion cone, the three modes and their rates.

The slider's frame is that of eq. (dk): the pushed face on ``y = -h``, pushed towards +y,
the contact point ``p = (c, -h)`` and the pusher's centre ``(c, -alpha)`` with ``alpha =
h + r``. Under the ellipsoidal limit surface ``diag(1, 1, 1 / beta^2)`` about the centre,
the slider's body twist is parallel to ``(f_x, f_y, m / beta^2)`` for the force ``f`` on it
at ``p`` and its moment ``m = h f_x + c f_y``, so the slider's material point at ``p`` moves
with ``u = M f``, ``M = I + q q^T / beta^2``, ``q = (h, c)``.

The force lies in the friction cone ``|f_x| <= mu f_y``. Its two edges ``f = (+-mu, 1)``
move the contact point along the motion-cone edges (Hogan and Rodriguez, "Feedback control
of the pusher-slider system", WAFR 2016, in this frame ``p_x = -h``, ``p_y = c``)::

    gamma_t = (mu beta^2 + h c + mu h^2) / (beta^2 + c^2 + mu h c)
    gamma_b = (-mu beta^2 + h c - mu h^2) / (beta^2 + c^2 - mu h c)

The pusher's material point at the contact moves with ``(w_t, v_n)``, ``w_t = v_t - r
omega_p``: ``(v_t, v_n)`` is its centre's velocity in the slider's axes, as in eq. (dk), and
``omega_p`` the disk's own spin (a unicycle's turn rate; 0 for a holonomic disk). The
contact **sticks** where ``gamma_b v_n <= w_t <= gamma_t v_n``: the slider's point moves with
the pusher's, ``f = M^-1 (w_t, v_n)``. Beyond, it **slides up** (``w_t > gamma_t v_n``) or
**down**: the force sits on the cone's edge ``(+-mu, 1)``, scaled so that the normal
velocities agree. In every mode the offset changes as the pusher's centre moves along the
face in the slider's frame, ``cdot = v_t - v_x - alpha omega``. At ``mu = 0`` the cone is the
normal alone and the rates are eq. (dk)'s (:func:`flatpush.model.dk_rates`, which
:func:`friction_rates` then calls).
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np

from .model import dk_rates

__all__ = [
    "MODES",
    "SCALAR_OPS",
    "SLIDE_DOWN",
    "SLIDE_UP",
    "STICK",
    "cone_edges",
    "contact_mode",
    "friction_rates",
]

#: The contact modes, by their codes.
STICK, SLIDE_UP, SLIDE_DOWN = 0, 1, 2
MODES = ("stick", "slide_up", "slide_down")

#: :func:`friction_rates`' operations on Python floats (an integrator's right-hand side).
SCALAR_OPS = SimpleNamespace(sin=math.sin, cos=math.cos, where=lambda cond, a, b: a if cond else b)


def cone_edges(c: Any, h: Any, beta: Any, mu: Any) -> tuple[Any, Any]:
    """The motion-cone edges ``(gamma_t, gamma_b)``: the ratios ``u_t / u_n`` of the
    slider's contact-point velocity under a force on either edge of the friction cone, for
    any backend.

    Parameters
    ----------
    c : array_like or symbol
        Contact offset along the face [m].
    h : float or symbol
        The face's distance from the centre [m].
    beta : float or symbol
        Geometric factor [m].
    mu : float
        Friction coefficient, >= 0.

    Examples
    --------
    >>> cone_edges(0.0, 0.5, 0.5, 0.0)
    (0.0, 0.0)
    >>> [round(g, 6) for g in cone_edges(0.0, 0.5, 0.5, 0.3)]
    [0.6, -0.6]
    """
    b2 = beta * beta
    top = (mu * b2 + h * c + mu * h * h) / (b2 + c * c + mu * h * c)
    bottom = (-mu * b2 + h * c - mu * h * h) / (b2 + c * c - mu * h * c)
    return top, bottom


def contact_mode(w_t: Any, v_n: Any, gamma_t: Any, gamma_b: Any) -> Any:
    """The mode codes (:data:`MODES`) of the pusher's contact-point velocity ``(w_t, v_n)``
    against the motion cone, ``v_n > 0`` (numpy)."""
    w = np.asarray(w_t, dtype=np.float64)
    n = np.asarray(v_n, dtype=np.float64)
    return np.where(w > gamma_t * n, SLIDE_UP, np.where(w < gamma_b * n, SLIDE_DOWN, STICK))


def friction_rates(
    theta: Any,
    c: Any,
    v_t: Any,
    v_n: Any,
    omega_p: Any,
    beta: Any,
    h: float,
    r: float,
    mu: float,
    ops: Any = np,
) -> tuple[Any, Any, Any, Any]:
    """``(xdot_s, ydot_s, thetadot_s, cdot)`` with friction ``mu`` at the contact, for numpy
    arrays or CasADi symbols.

    Parameters
    ----------
    theta, c, v_t, v_n : array_like or symbol
        Slider heading [rad], contact offset [m], the pusher centre's velocity along the face
        and its normal [m/s] (eq. (dk)'s inputs).
    omega_p : array_like or symbol
        The disk's spin [rad/s]: a unicycle's turn rate, 0 for a holonomic disk.
    beta : float or symbol
        Geometric factor [m].
    h, r : float
        The face's distance from the centre and the disk's radius [m].
    mu : float
        Friction coefficient, >= 0; at 0, :func:`flatpush.model.dk_rates` itself.
    ops : module
        Provides ``sin``, ``cos`` and ``where`` (numpy; for CasADi a namespace with
        ``casadi.sin``, ``casadi.cos`` and ``casadi.if_else``).
    """
    alpha = h + r
    if mu == 0.0:
        return dk_rates(theta, c, v_t, v_n, beta, alpha, sin=ops.sin, cos=ops.cos)
    b2 = beta * beta
    w_t = v_t - r * omega_p
    top, bottom = cone_edges(c, h, beta, mu)
    # sticking: f = M^-1 (w_t, v_n), M^-1 = I - q q^T / (beta^2 + |q|^2)
    qu = (h * w_t + c * v_n) / (b2 + h * h + c * c)
    stick_x, stick_y = w_t - h * qu, v_n - c * qu
    # sliding on an edge (s mu, 1): the normal velocities agree, f_y (1 + c m / beta^2) = v_n
    up_y = v_n / (1.0 + c * (h * mu + c) / b2)
    down_y = v_n / (1.0 + c * (c - h * mu) / b2)
    sliding_up, sliding_down = w_t > top * v_n, w_t < bottom * v_n
    f_x = ops.where(sliding_up, mu * up_y, ops.where(sliding_down, -mu * down_y, stick_x))
    f_y = ops.where(sliding_up, up_y, ops.where(sliding_down, down_y, stick_y))
    omega = (h * f_x + c * f_y) / b2
    sin_t, cos_t = ops.sin(theta), ops.cos(theta)
    return (
        cos_t * f_x - sin_t * f_y,
        sin_t * f_x + cos_t * f_y,
        omega,
        v_t - f_x - alpha * omega,
    )
