"""The quasi-static slider-pusher with frictionless contact (paper eq. (dk)).

State ``(x_s, y_s, theta_s, c)``: slider centroid [m], slider heading [rad] and contact
offset along the pushed face [m]. Inputs ``(v_t, v_n)``: the pusher's velocity in the
slider's body frame, tangential and normal to the face [m/s]. The heading is the angle of
the body y-axis (the direction of pushing) measured like the paper: a slider at heading
``theta`` moves along ``(-sin theta, cos theta)``. The conventional x-axis heading is
``theta + pi/2`` (:func:`heading_to_x_axis`).

The pusher is a disk of radius r driven as a unicycle along its own body y-axis:
``(xdot_p, ydot_p) = v_p (-sin theta_p, cos theta_p)``, ``thetadot_p = omega_p``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ._validate import check_array, check_nonnegative, check_positive
from .errors import InvalidInputError
from .geometry import beta_limit_surface, beta_uniform, body_points_at

__all__ = ["BetaModel", "SliderPusher", "dk_rates", "heading_from_x_axis", "heading_to_x_axis", "wrap_angle"]

BetaModel = Literal["uniform", "limit_surface", "given"]


def dk_rates(
    theta: Any,
    c: Any,
    v_t: Any,
    v_n: Any,
    beta: Any,
    alpha: float,
    sin: Callable[[Any], Any] = np.sin,
    cos: Callable[[Any], Any] = np.cos,
) -> tuple[Any, Any, Any, Any]:
    """Right-hand side of eq. (dk), component-wise, for numpy arrays or CasADi symbols.

    Parameters
    ----------
    theta, c, v_t, v_n : array_like or casadi symbol
        Slider heading [rad], contact offset [m], tangential and normal input [m/s].
    beta : float or casadi symbol
        Geometric factor [m].
    alpha : float
        ``b/2 + r`` [m].
    sin, cos : callable
        The backend's functions (``numpy.sin`` or ``casadi.sin``).

    Returns
    -------
    tuple
        ``(xdot_s, ydot_s, thetadot_s, cdot)``.
    """
    b2 = beta * beta
    k = v_n / (b2 + c * c)
    return (-b2 * k * sin(theta), b2 * k * cos(theta), c * k, v_t - alpha * c * k)


def wrap_angle(angle: npt.ArrayLike) -> NDArray[np.float64]:
    """Angles wrapped to ``[-pi, pi)`` [rad]: differences of headings modulo 2 pi.

    Examples
    --------
    >>> float(wrap_angle(3 * np.pi / 2)) == -np.pi / 2
    True
    """
    a = np.asarray(angle, dtype=np.float64)
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi, dtype=np.float64)


def heading_to_x_axis(theta: npt.ArrayLike) -> NDArray[np.float64]:
    """Convert a flatpush heading (body y-axis) to the conventional body x-axis heading."""
    return np.asarray(theta, dtype=np.float64) + 0.5 * np.pi


def heading_from_x_axis(heading: npt.ArrayLike) -> NDArray[np.float64]:
    """Convert a conventional body x-axis heading to a flatpush heading (body y-axis)."""
    return np.asarray(heading, dtype=np.float64) - 0.5 * np.pi


@dataclass(frozen=True, init=False)
class SliderPusher:
    """Parameters of a slider pushed by a disk on one face, and the model's maps.

    The slider is a rectangle pushed on its face ``y = -b/2``, or, built by
    :meth:`from_outline` (:meth:`flatpush.polygon.ConvexPolygon.pushed_on`), any convex
    polygon pushed on one of its faces. Its frame is then the face frame: the pushed face
    lies on ``y = -face_distance`` with the contact offset c along x, measured from the
    foot of the perpendicular dropped from the centre of mass.

    Parameters
    ----------
    width : float
        Slider width a [m]: the length of the pushed face; contact needs ``|c| <= a/2``.
    length : float
        Slider length b [m], along the direction of pushing.
    pusher_radius : float
        Radius r of the pusher disk [m], >= 0.
    beta : {'uniform', 'limit_surface'} or float
        Geometric factor: ``'uniform'`` is beta_1 (least work, uniform pressure),
        ``'limit_surface'`` is beta_2 (ellipsoidal limit surface, uniform pressure), and a
        positive number is used as given (e.g. from
        :func:`flatpush.pressure.beta_from_pressure`).

    Attributes
    ----------
    beta : float
        The geometric factor [m].
    beta_model : str
        ``'uniform'``, ``'limit_surface'`` or ``'given'``.
    outline : tuple of (x, y)
        The slider's vertices in its frame [m], counter-clockwise.
    parts : tuple of tuple of (x, y)
        Convex parts whose union is the outline, in the same frame [m]: the outline itself
        where it is convex.
    contact_range : tuple of 2 floats
        The contact offsets ``(c_min, c_max)`` that keep contact [m]: ``(-a/2, a/2)``.
    face_distance : float
        Distance from the centre of mass to the pushed face's line, b/2 [m].

    Examples
    --------
    >>> m = SliderPusher(1.0, 1.0, 0.2, beta="uniform")
    >>> round(m.alpha, 3), round(m.beta, 4)
    (0.7, 0.4082)
    """

    width: float
    length: float
    pusher_radius: float
    beta: float
    beta_model: BetaModel
    outline: tuple[tuple[float, float], ...]
    parts: tuple[tuple[tuple[float, float], ...], ...]
    contact_range: tuple[float, float]
    face_distance: float

    def __init__(
        self, width: float, length: float, pusher_radius: float, beta: str | float = "uniform"
    ) -> None:
        a = check_positive("width", width)
        b = check_positive("length", length)
        r = check_nonnegative("pusher_radius", pusher_radius)
        model: BetaModel
        if isinstance(beta, str):
            if beta == "uniform":
                value, model = beta_uniform(a, b), "uniform"
            elif beta == "limit_surface":
                value, model = beta_limit_surface(a, b), "limit_surface"
            else:
                raise InvalidInputError(
                    f"beta: expected 'uniform', 'limit_surface' or a number > 0, got {beta!r}"
                )
        else:
            value, model = check_positive("beta", beta), "given"
        object.__setattr__(self, "width", a)
        object.__setattr__(self, "length", b)
        object.__setattr__(self, "pusher_radius", r)
        object.__setattr__(self, "beta", value)
        object.__setattr__(self, "beta_model", model)
        object.__setattr__(
            self, "outline", ((-a / 2, -b / 2), (a / 2, -b / 2), (a / 2, b / 2), (-a / 2, b / 2))
        )
        object.__setattr__(self, "parts", (self.outline,))
        object.__setattr__(self, "contact_range", (-a / 2, a / 2))
        object.__setattr__(self, "face_distance", b / 2)

    @classmethod
    def from_outline(
        cls,
        outline: npt.ArrayLike,
        contact_range: tuple[float, float],
        pusher_radius: float,
        beta: float,
        beta_model: BetaModel = "given",
        parts: Sequence[npt.ArrayLike] | None = None,
    ) -> SliderPusher:
        """A polygon slider pushed on the face ``y = -h`` of its frame.

        Parameters
        ----------
        outline : array_like, shape (n, 2)
            Vertices in the face frame [m], counter-clockwise, the centre of mass at the
            origin; the pushed face is the edge on the lowest line ``y = -h``.
        contact_range : (float, float)
            ``(c_min, c_max)`` [m], the pushed face's ends, with ``c_min < 0 < c_max``.
        pusher_radius : float
            r [m].
        beta : float
            The geometric factor [m], computed for the polygon.
        beta_model : str
            How beta was computed, for the records.
        parts : sequence of array_like, optional
            Convex parts of a non-convex outline, in the same frame [m]; the outline itself
            by default.

        Notes
        -----
        ``width`` and ``length`` are the outline's extents along x and y, the scales the
        planner's tolerances use; ``alpha`` is ``h + r``.
        """
        q = np.asarray(outline, dtype=np.float64)
        lo, hi = (float(v) for v in contact_range)
        if not lo < 0.0 < hi:
            raise InvalidInputError(f"contact_range: expected c_min < 0 < c_max, got ({lo:g}, {hi:g})")
        out = cls(float(np.ptp(q[:, 0])), float(np.ptp(q[:, 1])), pusher_radius, check_positive("beta", beta))
        object.__setattr__(out, "beta_model", beta_model)
        object.__setattr__(out, "outline", tuple((float(x), float(y)) for x, y in q))
        pieces = [q] if parts is None else [np.asarray(p, dtype=np.float64) for p in parts]
        object.__setattr__(out, "parts", tuple(tuple((float(x), float(y)) for x, y in p) for p in pieces))
        object.__setattr__(out, "contact_range", (lo, hi))
        object.__setattr__(out, "face_distance", float(-q[:, 1].min()))
        return out

    @property
    def vertices(self) -> NDArray[np.float64]:
        """:attr:`outline` as an array, shape (n, 2) [m]."""
        return np.array(self.outline, dtype=np.float64)

    def outline_at(self, x: npt.ArrayLike, y: npt.ArrayLike, theta: npt.ArrayLike) -> NDArray[np.float64]:
        """World coordinates of the outline's vertices at poses ``(x, y, theta)`` of the
        slider's frame, shape ``(..., n, 2)`` [m]."""
        return body_points_at(x, y, theta, self.vertices)

    @property
    def box_corners(self) -> NDArray[np.float64]:
        """The corners of the outline's bounding box in the slider's frame, shape (4, 2)
        [m], counter-clockwise from ``(x_min, y_min)``: the rectangle itself for a
        rectangle, and a conservative stand-in for any other polygon in the planner's
        collision rows."""
        q = self.vertices
        (x0, y0), (x1, y1) = q.min(axis=0), q.max(axis=0)
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])

    @property
    def circumradius(self) -> float:
        """The largest distance from the centre of mass to a vertex [m]."""
        return float(np.max(np.hypot(*self.vertices.T)))

    def contact_bounds(self, margin: float = 0.0) -> tuple[float, float]:
        """``(c_min, c_max)`` each shrunk towards the foot by the share ``margin`` [m]."""
        lo, hi = self.contact_range
        return lo * (1.0 - margin), hi * (1.0 - margin)

    @property
    def alpha(self) -> float:
        """Distance from the centroid to the pusher's centre along the body y-axis, b/2 + r [m]."""
        return self.face_distance + self.pusher_radius

    @property
    def contact_scale(self) -> float:
        """Half the length of the contact range, ``(c_max - c_min) / 2`` (a/2 for a
        rectangle) [m]: the scale of ``c`` in weights and tolerances, never a bound (the
        bounds are :attr:`contact_range`)."""
        lo, hi = self.contact_range
        return 0.5 * (hi - lo)

    def on_face(self, c: npt.ArrayLike, share: float = 1.0, reach: float = 0.0) -> NDArray[np.bool_]:
        """Whether offsets ``c`` [m] lie in the contact range shrunk towards the foot to the
        share ``share`` of each end and widened by ``reach`` [m] at both."""
        lo, hi = self.contact_range
        c = np.asarray(c, dtype=np.float64)
        return np.asarray((share * lo - reach <= c) & (c <= share * hi + reach))

    @property
    def max_curvature(self) -> float:
        """Largest curvature magnitude of the slider path that keeps ``c`` in the contact
        range, ``max(-c_min, c_max) / beta^2`` (a / (2 beta^2) for a rectangle) [1/m]."""
        lo, hi = self.contact_range
        return max(-lo, hi) / self.beta**2

    def dynamics(self, state: npt.ArrayLike, inputs: npt.ArrayLike) -> NDArray[np.float64]:
        """Eq. (dk): the state rate for given states and inputs.

        Parameters
        ----------
        state : array_like, shape (..., 4)
            ``(x_s, y_s, theta_s, c)`` [m, m, rad, m].
        inputs : array_like, shape (..., 2)
            ``(v_t, v_n)`` [m/s].

        Returns
        -------
        ndarray, shape (..., 4)
            ``(xdot_s, ydot_s, thetadot_s, cdot)``.

        Examples
        --------
        >>> m = SliderPusher(1.0, 1.0, 0.2)
        >>> m.dynamics([0, 0, 0, 0], [0, 1]).tolist()
        [-0.0, 1.0, 0.0, 0.0]
        """
        x = check_array("state", state, last_dim=4)
        u = check_array("inputs", inputs, last_dim=2)
        rates = dk_rates(x[..., 2], x[..., 3], u[..., 0], u[..., 1], self.beta, self.alpha)
        return np.stack(np.broadcast_arrays(*rates), axis=-1)

    def pusher_position(self, state: npt.ArrayLike) -> NDArray[np.float64]:
        """Pusher centre ``p_s + R(theta_s) (c, -alpha)`` for states of shape (..., >=4) [m]."""
        x = np.asarray(state, dtype=np.float64)
        th, c = x[..., 2], x[..., 3]
        xp = x[..., 0] + self.alpha * np.sin(th) + c * np.cos(th)
        yp = x[..., 1] - self.alpha * np.cos(th) + c * np.sin(th)
        return np.stack([xp, yp], axis=-1)

    def pusher_heading(self, state: npt.ArrayLike, inputs: npt.ArrayLike) -> NDArray[np.float64]:
        """Pusher heading ``theta_s + atan2(-v_t, v_n)`` [rad], shape (...)."""
        x = np.asarray(state, dtype=np.float64)
        u = np.asarray(inputs, dtype=np.float64)
        return x[..., 2] + np.arctan2(-u[..., 0], u[..., 1])

    def pusher_inputs(
        self, state: npt.ArrayLike, inputs: npt.ArrayLike, input_rates: npt.ArrayLike
    ) -> NDArray[np.float64]:
        """Unicycle inputs ``(v_p, omega_p)`` of the pusher from ``(v_t, v_n)`` and their rates.

        ``v_p = sqrt(v_t^2 + v_n^2)`` (the pusher moves forward while it pushes, v_n >= 0) and
        ``omega_p = thetadot_s + (v_t vdot_n - v_n vdot_t) / (v_t^2 + v_n^2)``.

        Parameters
        ----------
        state : array_like, shape (..., 4)
        inputs : array_like, shape (..., 2)
            ``(v_t, v_n)`` [m/s].
        input_rates : array_like, shape (..., 2)
            ``(vdot_t, vdot_n)`` [m/s^2].

        Returns
        -------
        ndarray, shape (..., 2)
            ``(v_p, omega_p)`` [m/s, rad/s]; omega_p is 0 where the pusher is at rest.
        """
        x = np.asarray(state, dtype=np.float64)
        u = np.asarray(inputs, dtype=np.float64)
        du = np.asarray(input_rates, dtype=np.float64)
        vt, vn = u[..., 0], u[..., 1]
        speed2 = vt * vt + vn * vn
        thetadot = x[..., 3] * vn / (self.beta**2 + x[..., 3] ** 2)
        with np.errstate(invalid="ignore", divide="ignore"):
            turn = np.where(speed2 > 0, (vt * du[..., 1] - vn * du[..., 0]) / speed2, 0.0)
        return np.stack([np.sqrt(speed2), thetadot + turn], axis=-1)

    def contact_inputs(
        self, state: npt.ArrayLike, pusher_heading: npt.ArrayLike, pusher_speed: npt.ArrayLike
    ) -> NDArray[np.float64]:
        """``(v_t, v_n)`` from the pusher's heading and forward speed: the inverse map.

        ``v_t = -v_p sin(theta_p - theta_s)``, ``v_n = v_p cos(theta_p - theta_s)``.

        Returns
        -------
        ndarray, shape (..., 2)
            ``(v_t, v_n)`` [m/s].
        """
        x = np.asarray(state, dtype=np.float64)
        phi = np.asarray(pusher_heading, dtype=np.float64) - x[..., 2]
        vp = np.asarray(pusher_speed, dtype=np.float64)
        return np.stack([-vp * np.sin(phi), vp * np.cos(phi)], axis=-1)

    def pusher_driven_dynamics(
        self, state: npt.ArrayLike, pusher_inputs: npt.ArrayLike
    ) -> NDArray[np.float64]:
        """Eq. (dk) driven by the pusher's unicycle inputs.

        Parameters
        ----------
        state : array_like, shape (..., 5)
            ``(x_s, y_s, theta_s, c, theta_p)``.
        pusher_inputs : array_like, shape (..., 2)
            ``(v_p, omega_p)`` [m/s, rad/s].

        Returns
        -------
        ndarray, shape (..., 5)
            The state rate.
        """
        x = check_array("state", state, last_dim=5)
        up = check_array("pusher_inputs", pusher_inputs, last_dim=2)
        phi = x[..., 4] - x[..., 2]
        vt, vn = -up[..., 0] * np.sin(phi), up[..., 0] * np.cos(phi)
        rates = dk_rates(x[..., 2], x[..., 3], vt, vn, self.beta, self.alpha)
        return np.stack(np.broadcast_arrays(*rates, up[..., 1]), axis=-1)
