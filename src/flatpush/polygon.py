"""Convex polygon sliders, and pushing one on face k as the paper's model in a face frame.

The body frame has its origin at the centre of mass (uniform pressure: the area centroid);
the vertices ``v_0 .. v_{n-1}`` run counter-clockwise and face k is the edge from ``v_k`` to
``v_{k+1}``. With the edge's direction ``e_k``, its outward normal ``n_k = (e_y, -e_x)``
and its distance ``h_k = n_k . v_k > 0`` from the centre of mass, the face frame ``F_k``
has x-axis ``e_k`` and y-axis ``-n_k`` (the direction the pusher pushes): it is the body
frame turned by ``psi_k = atan2(n_x, -n_y)``.

An ellipsoidal limit surface ``diag(1, 1, 1/beta^2)`` about the centre of mass does not
change under that rotation, so pushing face k is eq. (dk) in the face frame, with

* ``alpha_k = h_k + r`` in place of ``b/2 + r``;
* the face frame's heading ``theta_F = theta_s + psi_k`` in place of the slider's;
* the contact offset ``c`` along ``e_k`` from the foot ``f_k = h_k n_k`` of the
  perpendicular from the centre of mass: the contact point is ``f_k + c e_k`` and the
  pusher's centre ``f_k + c e_k + r n_k`` in the body frame; ``c`` ranges over
  ``[c_min, c_max] = [(v_k - f_k) . e_k, (v_{k+1} - f_k) . e_k]``, which need not contain 0.

The flat output is still the centre of mass, so the flat maps of :mod:`flatpush.flatness`
give ``theta_F`` and ``c`` with ``alpha_k``, and ``theta_s = theta_F - psi_k``. Face 0 of the
rectangle ``(-a/2, -b/2), (a/2, -b/2), (a/2, b/2), (-a/2, b/2)`` has ``psi_0 = 0`` and
``h_0 = b/2``: the paper's model itself.

Under uniform pressure the geometric factors follow face by face from the triangle between
the centre of mass and the face, in polar coordinates about the centre of mass
(``q = h sec(u)`` on the face, ``c = h tan(u)``): its area ``h (c_max - c_min) / 2``, its
polar moment ``[h^3 c / 4 + h c^3 / 12]`` and its first moment of distance
``[h (c sqrt(h^2 + c^2) + h^2 asinh(c / h)) / 6]``, each taken from ``c_min`` to ``c_max``.
Then ``beta_1 = sqrt(J / A)`` (least work: the radius of gyration) and ``beta_2 = M / A``
(limit surface: the mean distance from the centre of mass).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ._validate import check_array, check_int, check_positive
from .errors import InvalidInputError
from .geometry import body_points_at, rotation_matrix
from .model import BetaModel, SliderPusher, dk_rates
from .pressure import BetaKind, beta_from_points

__all__ = ["CENTROID_TOLERANCE", "ConvexPolygon", "Face", "FaceModel", "fan_quadrature"]

#: A polygon whose centroid lies farther than this share of its size (the largest distance
#: between two vertices) from the body frame's origin is refused.
CENTROID_TOLERANCE = 1e-3


@dataclass(frozen=True)
class Face:
    """Face k of a convex polygon, in the body frame.

    Attributes
    ----------
    index : int
        k: the edge from vertex k to vertex k+1.
    direction : ndarray, shape (2,)
        ``e_k``, unit vector from ``v_k`` to ``v_{k+1}``.
    normal : ndarray, shape (2,)
        ``n_k``, the outward unit normal.
    distance : float
        ``h_k`` [m], from the centre of mass to the face's line.
    psi : float
        ``psi_k`` [rad], the face frame's rotation from the body frame.
    c_min, c_max : float
        The contact offsets [m] of ``v_k`` and ``v_{k+1}``, along ``e_k`` from the foot
        of the perpendicular.
    """

    index: int
    direction: NDArray[np.float64]
    normal: NDArray[np.float64]
    distance: float
    psi: float
    c_min: float
    c_max: float

    @property
    def foot(self) -> NDArray[np.float64]:
        """``f_k = h_k n_k`` [m], the foot of the perpendicular from the centre of mass."""
        return self.distance * self.normal

    def alpha(self, pusher_radius: float) -> float:
        """``h_k + r`` [m], eq. (dk)'s alpha for this face."""
        return self.distance + check_positive("pusher_radius", pusher_radius)

    def contact_point(self, c: npt.ArrayLike) -> NDArray[np.float64]:
        """The contact point ``f_k + c e_k`` in the body frame [m], shape ``c.shape + (2,)``."""
        cc = np.asarray(c, dtype=np.float64)[..., None]
        return self.foot + cc * self.direction

    def pusher_centre(self, c: npt.ArrayLike, pusher_radius: float) -> NDArray[np.float64]:
        """The pusher's centre ``f_k + c e_k + r n_k`` in the body frame [m]."""
        return self.contact_point(c) + check_positive("pusher_radius", pusher_radius) * self.normal

    @property
    def holds_foot(self) -> bool:
        """Whether the contact range contains the foot, with a tenth of the range to spare
        on either side: a push on the face can go straight."""
        spare = 0.1 * (self.c_max - self.c_min)
        return self.c_min < -spare and self.c_max > spare


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])


def _polar_moment(h: float, c: float) -> float:
    """``int r^2 dA`` over the triangle from the centre to the face's foot and offset ``c``."""
    return h**3 * c / 4.0 + h * c**3 / 12.0


def _distance_moment(h: float, c: float) -> float:
    """``int r dA`` over the same triangle."""
    return h * (c * math.hypot(h, c) + h * h * math.asinh(c / h)) / 6.0


def fan_quadrature(vertices: npt.ArrayLike, n: int = 24) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Quadrature nodes and weights on a simple polygon, by its fan of triangles from the
    origin: each triangle ``(0, v_k, v_{k+1})`` mapped from the unit square with ``n``
    Gauss-Legendre nodes per axis and collapsed at the origin, so that integrands with a
    kink there (``||q||``) converge. A triangle turning clockwise about the origin (a
    non-convex outline, or an origin outside it) carries negative weights; the signed fan
    still integrates over the polygon exactly as its winding number counts.

    Parameters
    ----------
    vertices : array_like, shape (m, 2)
        Counter-clockwise vertices [m].
    n : int
        Nodes per axis, >= 2.

    Returns
    -------
    points : ndarray, shape (m n^2, 2)
        Coordinates [m].
    weights : ndarray, shape (m n^2,)
        Signed area weights [m^2]; they sum to the area.
    """
    n = check_int("n", n, 2)
    x, w = np.polynomial.legendre.leggauss(n)
    u, wu = 0.5 * (x + 1.0), 0.5 * w
    v = np.asarray(vertices, dtype=np.float64)
    nxt = np.roll(v, -1, axis=0)
    det = _cross(v, nxt)  # twice each triangle's signed area
    along = v[:, None, :] + u[None, :, None] * (nxt - v)[:, None, :]  # (faces, n, 2) on the face
    points = u[None, :, None, None] * along[:, None, :, :]  # (faces, n radial, n along, 2)
    weights = det[:, None, None] * (u * wu)[None, :, None] * wu[None, None, :]
    return points.reshape(-1, 2), weights.ravel()


@dataclass(frozen=True, eq=False)
class ConvexPolygon:
    """A convex polygon slider, vertices counter-clockwise about its centre of mass.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Body-frame vertices [m], counter-clockwise, n >= 3; the area centroid at the origin
        (within :data:`CENTROID_TOLERANCE` of the size), strictly convex (no three
        vertices on a line).

    Raises
    ------
    InvalidInputError
        For fewer than three vertices, repeated vertices, a zero area, a clockwise order,
        a non-convex polygon or one whose centroid is off the origin (the message gives
        the centroid).

    Examples
    --------
    >>> box = ConvexPolygon.rectangle(1.0, 0.5)
    >>> f = box.face(0)
    >>> f.psi, f.distance, f.c_min, f.c_max
    (0.0, 0.25, -0.5, 0.5)
    >>> round(box.face(2).psi, 6), round(box.face(1).psi, 6)
    (3.141593, 1.570796)
    >>> ConvexPolygon([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    Traceback (most recent call last):
    ...
    flatpush.errors.InvalidInputError: slider.polygon: expected the area centroid at the origin (the body frame's origin is the centre of mass), got a centroid at (0.333, 0.333)
    """

    vertices: NDArray[np.float64]
    faces: tuple[Face, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        v = check_array("slider.polygon", self.vertices, last_dim=2)
        if v.ndim != 2 or v.shape[0] < 3:
            raise InvalidInputError(
                f"slider.polygon: expected at least 3 vertices [[x, y], ...], got shape {v.shape}"
            )
        v = v.copy()
        v.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        edges = np.roll(v, -1, axis=0) - v
        lengths = np.hypot(edges[:, 0], edges[:, 1])
        size = self.size
        if np.any(lengths <= 1e-9 * max(size, 1e-300)):
            k = int(np.argmin(lengths))
            raise InvalidInputError(
                f"slider.polygon: expected distinct consecutive vertices, got vertex {(k + 1) % len(v)} "
                f"equal to vertex {k}"
            )
        area = self.area
        if abs(area) <= 1e-9 * size * size:
            raise InvalidInputError(
                f"slider.polygon: expected a polygon with an area, got an area of {area:.3g} m^2"
            )
        if area < 0.0:
            raise InvalidInputError(
                "slider.polygon: expected the vertices counter-clockwise, got them clockwise"
            )
        turns = _cross(edges, np.roll(edges, -1, axis=0)) / (lengths * np.roll(lengths, -1))
        if np.any(turns <= 1e-9):
            k = int(np.argmin(turns))
            kind = "three vertices on a line" if abs(turns[k]) <= 1e-9 else "a reflex angle"
            raise InvalidInputError(
                f"slider.polygon: expected a convex polygon (convex sliders only, for now), got {kind} "
                f"at vertex {(k + 1) % len(v)}"
            )
        centroid = self.centroid
        if math.hypot(*centroid) > CENTROID_TOLERANCE * size:
            raise InvalidInputError(
                "slider.polygon: expected the area centroid at the origin (the body frame's origin is the "
                f"centre of mass), got a centroid at ({centroid[0]:.3g}, {centroid[1]:.3g})"
            )
        object.__setattr__(self, "faces", tuple(self._face(k) for k in range(len(v))))

    @classmethod
    def rectangle(cls, width: float, length: float) -> ConvexPolygon:
        """The rectangle of today's sliders: face 0 is the pushed face ``y = -b/2``."""
        a = 0.5 * check_positive("width", width)
        b = 0.5 * check_positive("length", length)
        return cls(np.array([[-a, -b], [a, -b], [a, b], [-a, b]]))

    @property
    def size(self) -> float:
        """The largest distance between two vertices [m]."""
        v = self.vertices
        d = v[:, None, :] - v[None, :, :]
        return float(np.sqrt(np.max(np.einsum("ijk,ijk->ij", d, d))))

    @property
    def parts(self) -> tuple[NDArray[np.float64], ...]:
        """The convex parts of the slider: the polygon itself (as
        :attr:`flatpush.outline.Outline.parts`)."""
        return (self.vertices,)

    @property
    def area(self) -> float:
        """Signed area [m^2] (positive counter-clockwise), by the shoelace formula."""
        v = self.vertices
        return 0.5 * float(np.sum(_cross(v, np.roll(v, -1, axis=0))))

    @property
    def centroid(self) -> NDArray[np.float64]:
        """The area centroid [m], shape (2,)."""
        v, w = self.vertices, np.roll(self.vertices, -1, axis=0)
        cross = _cross(v, w)
        return np.asarray(((v + w) * cross[:, None]).sum(axis=0) / (6.0 * self.area))

    def _face(self, k: int) -> Face:
        v0, v1 = self.vertices[k], self.vertices[(k + 1) % len(self.vertices)]
        e = (v1 - v0) / math.hypot(*(v1 - v0))
        n = np.array([e[1], -e[0]])
        h = float(n @ v0)
        foot = h * n
        psi = math.atan2(n[0], -n[1])
        e.setflags(write=False)
        n.setflags(write=False)
        return Face(k, e, n, h, psi, float((v0 - foot) @ e), float((v1 - foot) @ e))

    def face(self, k: int, pusher_radius: float | None = None) -> Face:
        """Face ``k`` (0 to n-1). On a convex polygon a disk of any radius rests on the
        whole edge, so ``pusher_radius`` changes nothing (:meth:`flatpush.outline.Outline.face`
        takes it too)."""
        k = check_int("face", k, 0)
        if k >= len(self.faces):
            raise InvalidInputError(f"face: expected an index below {len(self.faces)}, got {k}")
        return self.faces[k]

    def _moments(self) -> tuple[float, float, float]:
        """Area, polar moment and first moment of distance about the origin, face by face."""
        area = polar = first = 0.0
        for f in self.faces:
            area += 0.5 * f.distance * (f.c_max - f.c_min)
            polar += _polar_moment(f.distance, f.c_max) - _polar_moment(f.distance, f.c_min)
            first += _distance_moment(f.distance, f.c_max) - _distance_moment(f.distance, f.c_min)
        return area, polar, first

    def beta_uniform(self) -> float:
        """beta_1 under uniform pressure, ``sqrt(J / A)``: the radius of gyration [m]."""
        area, polar, _ = self._moments()
        return math.sqrt(polar / area)

    def beta_limit_surface(self) -> float:
        """beta_2 under uniform pressure, the mean distance of the area from the centre [m]."""
        area, _, first = self._moments()
        return first / area

    def quadrature(self, n: int = 24) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Quadrature nodes and weights on the polygon: each face's triangle with the centre
        of mass, mapped from the unit square with ``n`` Gauss-Legendre nodes per axis and
        collapsed at the centre, so that integrands with a kink there (``||q||``) converge.

        Returns
        -------
        points : ndarray, shape (n_faces n^2, 2)
            Body-frame coordinates [m].
        weights : ndarray, shape (n_faces n^2,)
            Area weights [m^2]; they sum to the area.
        """
        return fan_quadrature(self.vertices, n)

    def beta_from_pressure(
        self,
        rho: Callable[[NDArray[np.float64], NDArray[np.float64]], npt.ArrayLike],
        kind: BetaKind = "least_work",
        n: int = 24,
    ) -> float:
        """beta [m] of a pressure ``rho(qx, qy)`` over the polygon (see
        :func:`flatpush.pressure.beta_from_points`), by :meth:`quadrature`.

        Examples
        --------
        >>> box = ConvexPolygon.rectangle(1.0, 2.0)
        >>> round(box.beta_from_pressure(lambda x, y: np.ones_like(x), "limit_surface"), 7)
        0.5932334
        """
        if not callable(rho):
            raise InvalidInputError(f"rho: expected a callable rho(qx, qy), got {rho!r}")
        q, area = self.quadrature(n)
        values = np.broadcast_to(np.asarray(rho(q[:, 0], q[:, 1]), dtype=np.float64), area.shape)
        if not np.all(np.isfinite(values)):
            raise InvalidInputError("rho: expected finite values over the polygon")
        return beta_from_points(q, values * area, kind, scale=self.size)

    def beta(self, beta: str | float) -> tuple[float, BetaModel]:
        """The geometric factor [m] of a scenario's ``beta`` option for this polygon, and
        its model name: ``'uniform'`` (beta_1), ``'limit_surface'`` (beta_2) or a number."""
        if beta == "uniform":
            return self.beta_uniform(), "uniform"
        if beta == "limit_surface":
            return self.beta_limit_surface(), "limit_surface"
        if isinstance(beta, str):
            raise InvalidInputError(
                f"beta: expected 'uniform', 'limit_surface' or a number > 0, got {beta!r}"
            )
        return check_positive("beta", beta), "given"

    def pushed_on(self, k: int, pusher_radius: float, beta: str | float = "uniform") -> SliderPusher:
        """The model of pushing face ``k``: eq. (dk) in the face frame ``F_k``.

        Its outline is the polygon turned by ``-psi_k`` (face k on ``y = -h_k``), its
        contact range ``[c_min, c_max]`` and its alpha ``h_k + r``. Headings of its states
        are the face frame's, ``theta_F = theta_s + psi_k``.

        Raises
        ------
        InvalidInputError
            Where the face's contact range does not contain its foot (``c_min < 0 < c_max``
            fails): that face cannot push straight.

        Examples
        --------
        >>> box = ConvexPolygon.rectangle(1.0, 0.5)
        >>> side = box.pushed_on(1, 0.1)
        >>> round(side.width, 9), round(side.length, 9), side.contact_range, round(side.alpha, 9)
        (0.5, 1.0, (-0.25, 0.25), 0.6)
        """
        face = self.face(k)
        value, model = self.beta(beta)
        outline = self.vertices @ rotation_matrix(-face.psi).T
        return SliderPusher.from_outline(
            np.roll(outline, -k, axis=0), (face.c_min, face.c_max), pusher_radius, value, model
        )

    def pushable(self, k: int, pusher_radius: float | None = None) -> bool:
        """Whether face ``k``'s contact range contains its foot, with a tenth of the face to
        spare on either side: a push on it can go straight. On a convex polygon the range is
        the whole edge for any disk, so ``pusher_radius`` is not needed."""
        return self.face(k).holds_foot

    def outline(self, x_s: npt.ArrayLike, y_s: npt.ArrayLike, theta_s: npt.ArrayLike) -> NDArray[np.float64]:
        """World coordinates of the vertices at slider poses, shape ``(..., n, 2)``."""
        return body_points_at(x_s, y_s, theta_s, self.vertices)


@dataclass(frozen=True)
class FaceModel:
    """Eq. (dk) for a polygon pushed on one face: the paper's model in the face frame.

    Parameters
    ----------
    face : Face
    beta : float
        Geometric factor [m].
    pusher_radius : float
        r [m].

    Examples
    --------
    >>> box = ConvexPolygon.rectangle(1.0, 1.0)
    >>> m = FaceModel(box.face(2), 0.4, 0.2)
    >>> m.alpha, round(m.face_heading(0.0), 6)
    (0.7, 3.141593)
    """

    face: Face
    beta: float
    pusher_radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "beta", check_positive("beta", self.beta))
        object.__setattr__(self, "pusher_radius", check_positive("pusher_radius", self.pusher_radius))

    @property
    def alpha(self) -> float:
        """``h_k + r`` [m]."""
        return self.face.alpha(self.pusher_radius)

    def face_heading(self, theta_s: Any) -> Any:
        """``theta_F = theta_s + psi_k`` [rad]."""
        return theta_s + self.face.psi

    def slider_heading(self, theta_f: Any) -> Any:
        """``theta_s = theta_F - psi_k`` [rad]."""
        return theta_f - self.face.psi

    def rates(
        self, theta_s: Any, c: Any, v_t: Any, v_n: Any, sin: Any = np.sin, cos: Any = np.cos
    ) -> tuple[Any, Any, Any, Any]:
        """``(xdot_s, ydot_s, thetadot_s, cdot)`` of eq. (dk) on this face, for numpy arrays
        or CasADi symbols (pass ``casadi.sin``, ``casadi.cos``); ``v_t``, ``v_n`` are the
        pusher's velocity along ``e_k`` and ``-n_k`` [m/s]."""
        return dk_rates(self.face_heading(theta_s), c, v_t, v_n, self.beta, self.alpha, sin=sin, cos=cos)

    def pusher_position(
        self, x_s: npt.ArrayLike, y_s: npt.ArrayLike, theta_s: npt.ArrayLike, c: npt.ArrayLike
    ) -> NDArray[np.float64]:
        """The pusher's centre in the world [m], shape ``(..., 2)``: the slider's pose applied
        to :meth:`Face.pusher_centre`."""
        body = self.face.pusher_centre(c, self.pusher_radius)
        rot = rotation_matrix(theta_s)
        centre = np.stack(np.broadcast_arrays(np.asarray(x_s, float), np.asarray(y_s, float)), -1)
        return np.einsum("...ij,...j->...i", rot, body) + centre
