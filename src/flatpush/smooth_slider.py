"""The generalised smooth slider of the paper's appendix A (no flatness claimed).

The slider's outline is given in polar form ``r(phi)`` about its centroid; the contact
point sits at ``p_c = r(phi) (sin phi, -cos phi)`` in the body frame (``phi = 0`` is the
middle of the face the rectangle model pushes). The inputs ``(v_t, v_n)`` are the pusher's
velocity in the frame tangent and normal to the outline at the contact, and the state is
``(x_s, y_s, theta_s, phi)``. With ``beta_r^2 = (1/A) int r^4/4 dphi`` (correction 9) the model
of appendix A reads, with ``D = beta_r^2 (r^2 + r'^2) + r^2 r'^2`` and ``g = sqrt(r^2 + r'^2)``,

    xdot     = -beta_r^2 g^2 / D sin(theta + phi + gamma) v_n
    ydot     =  beta_r^2 g^2 / D cos(theta + phi + gamma) v_n
    thetadot =  r r' g / D v_n
    phidot   =  v_t / g - r^3 r' / (g D) v_n

where ``tan gamma = -r'/r`` is the angle between the outline's normal and the radius. For
the rectangle's pushed face ``r = b / (2 cos phi)``, ``gamma = -phi`` and
``c = (b/2) tan phi``, and the model collapses onto eq. (dk) with ``r = 0`` (a point pusher),
as :meth:`SmoothSlider.rectangle_face` and the tests check.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.integrate import quad

from ._validate import check_array, check_positive
from .errors import InvalidInputError

__all__ = ["SmoothSlider"]

RadiusFn = Callable[[NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True, eq=False)
class SmoothSlider:
    """A slider with a smooth star-shaped outline ``r(phi)`` about its centroid.

    Parameters
    ----------
    radius : callable
        ``r(phi)`` [m], vectorised, > 0.
    radius_derivative : callable
        ``dr/dphi`` [m/rad], vectorised.
    beta : float
        Geometric factor beta_r [m]; see :meth:`from_outline` to compute it.
    """

    radius: RadiusFn
    radius_derivative: RadiusFn
    beta: float

    def __post_init__(self) -> None:
        if not (callable(self.radius) and callable(self.radius_derivative)):
            raise InvalidInputError("radius: expected callables r(phi) and dr/dphi")
        object.__setattr__(self, "beta", check_positive("beta", self.beta))

    @classmethod
    def from_outline(cls, radius: RadiusFn, radius_derivative: RadiusFn) -> SmoothSlider:
        """Build from a closed outline, with ``beta_r`` under uniform pressure.

        ``beta_r^2 = (1/A) int_0^{2 pi} r^4 / 4 dphi`` and ``A = int r^2 / 2 dphi``. The
        centroid must be at the origin (``int r^3 (cos, sin) dphi = 0``).
        """
        area = quad(lambda p: 0.5 * float(radius(np.array(p))) ** 2, 0.0, 2 * np.pi, limit=200)[0]
        if not area > 0:
            raise InvalidInputError("radius: expected an outline of positive area")
        mx = quad(lambda p: float(radius(np.array(p))) ** 3 * np.cos(p) / 3.0, 0.0, 2 * np.pi, limit=200)[0]
        my = quad(lambda p: float(radius(np.array(p))) ** 3 * np.sin(p) / 3.0, 0.0, 2 * np.pi, limit=200)[0]
        if np.hypot(mx, my) > 1e-8 * area * np.sqrt(area):
            raise InvalidInputError("radius: expected an outline whose centroid is at the origin")
        m4 = quad(lambda p: 0.25 * float(radius(np.array(p))) ** 4, 0.0, 2 * np.pi, limit=200)[0]
        return cls(radius, radius_derivative, float(np.sqrt(m4 / area)))

    @classmethod
    def rectangle_face(cls, length: float, beta: float) -> SmoothSlider:
        """The pushed face of a rectangle of length b, ``r = b / (2 cos phi)``, |phi| < pi/2."""
        b = check_positive("length", length)
        return cls(
            lambda p: 0.5 * b / np.cos(p),
            lambda p: 0.5 * b * np.sin(p) / np.cos(p) ** 2,
            beta,
        )

    def dynamics(self, state: npt.ArrayLike, inputs: npt.ArrayLike) -> NDArray[np.float64]:
        """State rate ``(xdot, ydot, thetadot, phidot)`` for states ``(x, y, theta, phi)``.

        Parameters
        ----------
        state : array_like, shape (..., 4)
        inputs : array_like, shape (..., 2)
            ``(v_t, v_n)`` in the contact frame [m/s].

        Returns
        -------
        ndarray, shape (..., 4)
        """
        x = check_array("state", state, last_dim=4)
        u = check_array("inputs", inputs, last_dim=2)
        th, phi = x[..., 2], x[..., 3]
        r = np.asarray(self.radius(phi), dtype=np.float64)
        dr = np.asarray(self.radius_derivative(phi), dtype=np.float64)
        b2 = self.beta**2
        g2 = r * r + dr * dr
        g = np.sqrt(g2)
        den = b2 * g2 + r * r * dr * dr
        gamma = np.arctan2(-dr, r)
        heading = th + phi + gamma
        vt, vn = u[..., 0], u[..., 1]
        lin = b2 * g2 / den * vn
        return np.stack(
            [
                -lin * np.sin(heading),
                lin * np.cos(heading),
                r * dr * g / den * vn,
                vt / g - r**3 * dr / (g * den) * vn,
            ],
            axis=-1,
        )

    def contact_offset(self, phi: npt.ArrayLike) -> NDArray[np.float64]:
        """Body-frame contact point ``r(phi) (sin phi, -cos phi)``, shape (..., 2) [m]."""
        p = np.asarray(phi, dtype=np.float64)
        r = np.asarray(self.radius(p), dtype=np.float64)
        return np.stack([r * np.sin(p), -r * np.cos(p)], axis=-1)
