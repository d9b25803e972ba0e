"""Simple polygon sliders, convex or not, and the contact range of a disk on each face.

A slider's outline is a simple polygon, counter-clockwise, given either as its vertices or
as a union of convex parts that share edges. Its body frame is the user's; the centre of
the limit surface (the flat output) is a point of that frame, the area centroid unless
given. Every edge is a face, as for a convex polygon (:class:`flatpush.polygon.Face`), with
the one difference that the centre may lie on the outer side of a face's line, so that
``h_k`` may be negative: the face model does not depend on its sign.

On a non-convex outline a disk of radius ``r`` resting against face k can touch another
part of the slider too. Its contact range is therefore computed from the geometry: the
disk's centre runs along the line ``a + t e + r n`` (``t`` from the edge's start ``a``), and
each other edge rules out the interval of ``t`` over which that line passes within ``r`` of
it (a line meets the capsule around a segment in one interval). What remains of
``[0, |b - a|]`` are the offsets at which the disk touches face k and nothing else; the
face's range is its longest piece.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon

from ._validate import check_array, check_int, check_positive
from .errors import InvalidInputError
from .geometry import body_points_at, rotation_matrix
from .model import BetaModel, SliderPusher
from .polygon import CENTROID_TOLERANCE, Face, fan_quadrature

__all__ = ["Outline", "convex_pieces", "outline_from_parts", "vertex_turns"]

#: Relative tolerance [share of the outline's size] of the geometric tests.
_TOL = 1e-9


def _segment_line_interval(
    origin: NDArray[np.float64],
    direction: NDArray[np.float64],
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    radius: float,
) -> tuple[float, float] | None:
    """The open interval of ``t`` where ``origin + t direction`` lies within ``radius`` of segment ab."""
    pieces: list[tuple[float, float]] = []
    for centre in (a, b):
        w = origin - centre
        half_b = float(w @ direction)
        disc = half_b * half_b - (float(w @ w) - radius * radius)
        if disc > 0.0:
            root = math.sqrt(disc)
            pieces.append((-half_b - root, -half_b + root))
    seg = b - a
    length = float(np.hypot(*seg))
    if length > 0.0:
        u = seg / length
        normal = np.array([-u[1], u[0]])
        # Inside the strip: 0 < (p - a).u < length and |(p - a).normal| < radius, linear in t.
        lo, hi = -math.inf, math.inf
        for offset, rate, low, high in (
            (float((origin - a) @ u), float(direction @ u), 0.0, length),
            (float((origin - a) @ normal), float(direction @ normal), -radius, radius),
        ):
            if abs(rate) < 1e-15:
                if not low < offset < high:
                    lo, hi = 1.0, 0.0
                continue
            t1, t2 = sorted(((low - offset) / rate, (high - offset) / rate))
            lo, hi = max(lo, t1), min(hi, t2)
        if lo < hi:
            pieces.append((lo, hi))
    if not pieces:
        return None
    return min(p[0] for p in pieces), max(p[1] for p in pieces)


def _free_pieces(length: float, blocked: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """``[0, length]`` minus the union of the open intervals ``blocked``."""
    pieces: list[tuple[float, float]] = []
    start = 0.0
    for lo, hi in sorted(blocked):
        if lo > start:
            pieces.append((start, min(lo, length)))
        start = max(start, hi)
        if start >= length:
            break
    if start < length:
        pieces.append((start, length))
    return [(lo, hi) for lo, hi in pieces if hi > lo]


def vertex_turns(vertices: NDArray[np.float64]) -> NDArray[np.float64]:
    """The cross product of the edges into and out of each next vertex, shape (n,): positive
    where a counter-clockwise outline turns left (at vertex k + 1 for edge k)."""
    e = np.roll(vertices, -1, axis=0) - vertices
    f = np.roll(e, -1, axis=0)
    return np.asarray(e[:, 0] * f[:, 1] - e[:, 1] * f[:, 0])


def _check_simple(vertices: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    """Refuse a degenerate or self-intersecting ring; return it counter-clockwise."""
    if len(vertices) < 3:
        raise InvalidInputError(f"{name}: expected at least 3 vertices, got {len(vertices)}")
    size = float(np.max(np.ptp(vertices, axis=0)))
    edges = np.roll(vertices, -1, axis=0) - vertices
    short = np.flatnonzero(np.hypot(edges[:, 0], edges[:, 1]) <= _TOL * max(size, 1.0))
    if short.size:
        k = int(short[0])
        raise InvalidInputError(
            f"{name}: vertices {k} and {(k + 1) % len(vertices)} coincide (a zero-length edge)"
        )
    ring = shapely.LinearRing(vertices)
    if not ring.is_simple:
        raise InvalidInputError(f"{name}: the outline intersects itself; expected a simple polygon")
    polygon = Polygon(vertices)
    if polygon.area <= _TOL * size * size:
        raise InvalidInputError(f"{name}: the outline encloses no area")
    turns = vertex_turns(vertices)
    if np.any(np.abs(turns) <= _TOL * size * size):
        k = int(np.flatnonzero(np.abs(turns) <= _TOL * size * size)[0])
        raise InvalidInputError(
            f"{name}: vertex {(k + 1) % len(vertices)} lies on a straight line with its neighbours"
        )
    if not ring.is_ccw:
        raise InvalidInputError(f"{name}: expected the vertices counter-clockwise")
    return vertices


def _ccw(vertices: NDArray[np.float64]) -> NDArray[np.float64]:
    x, y = vertices[:, 0], vertices[:, 1]
    area2 = np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    return vertices if area2 > 0 else vertices[::-1]


def _is_convex(poly: Polygon) -> bool:
    return bool(abs(poly.convex_hull.area - poly.area) <= 1e-9 * max(poly.area, 1e-12))


def convex_pieces(vertices: Any) -> list[NDArray[np.float64]]:
    """Split a simple polygon into few convex polygons.

    Constrained Delaunay triangles (shapely), greedily merged while the union stays convex.

    Parameters
    ----------
    vertices : array_like, shape (m, 2)

    Returns
    -------
    list of ndarray, shape (k_i, 2)
        Counter-clockwise vertices of each convex piece.
    """
    poly = Polygon(np.asarray(vertices, dtype=np.float64))
    if _is_convex(poly):
        return [_ccw(np.asarray(poly.exterior.coords)[:-1])]
    tris = list(shapely.get_parts(shapely.constrained_delaunay_triangles(poly)))
    pieces: list[Polygon] = [t for t in tris if t.area > 1e-12]
    merged = True
    while merged:
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                shared = pieces[i].intersection(pieces[j])
                if shared.length <= 1e-12:
                    continue
                union = shapely.union(pieces[i], pieces[j]).simplify(1e-12)
                if isinstance(union, Polygon) and _is_convex(union):
                    pieces[i] = union
                    del pieces[j]
                    merged = True
                    break
            if merged:
                break
    return [_ccw(np.asarray(p.exterior.coords)[:-1]) for p in pieces]


@dataclass(frozen=True, eq=False)
class Outline:
    """A simple polygon slider, convex or not, with the centre of its limit surface.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        The outline [m] in the body frame, counter-clockwise, with no three consecutive
        vertices on a line.
    center : array_like, shape (2,), optional
        The centre of the limit surface (the flat output) in the body frame [m]; the area
        centroid when omitted.
    parts : sequence of array_like, optional
        Convex parts [m] whose union is the outline (:func:`outline_from_parts`); split
        from the outline by :func:`convex_pieces` when omitted.

    Raises
    ------
    InvalidInputError
        If the outline is degenerate, intersects itself or runs clockwise.

    Examples
    --------
    >>> tee = Outline([[-2, 0], [2, 0], [2, 1], [0.5, 1], [0.5, 3], [-0.5, 3], [-0.5, 1], [-2, 1]])
    >>> len(tee.parts), round(float(tee.center[1]), 4)
    (2, 1.0)
    """

    vertices: NDArray[np.float64]
    center: NDArray[np.float64]
    parts: tuple[NDArray[np.float64], ...]

    def __init__(self, vertices: Any, center: Any = None, parts: Any = None) -> None:
        v = _check_simple(
            check_array("slider.polygon", vertices, last_dim=2, min_rows=3), "slider.polygon"
        ).copy()
        v.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        if center is None:
            c = np.array(Polygon(v).centroid.coords[0])
        else:
            c = check_array("slider.center", center).copy()
            if c.shape != (2,):
                raise InvalidInputError(f"slider.center: expected [x, y], got shape {c.shape}")
        c.setflags(write=False)
        object.__setattr__(self, "center", c)
        pieces = convex_pieces(v) if parts is None else [np.asarray(q, dtype=np.float64) for q in parts]
        object.__setattr__(self, "parts", tuple(pieces))

    @property
    def size(self) -> float:
        """The largest distance between two vertices [m], as
        :attr:`flatpush.polygon.ConvexPolygon.size`."""
        d = self.vertices[:, None, :] - self.vertices[None, :, :]
        return float(np.sqrt(np.max(np.einsum("ijk,ijk->ij", d, d))))

    @property
    def polygon(self) -> Polygon:
        """The outline as a shapely polygon in the body frame."""
        return Polygon(self.vertices)

    @property
    def n_faces(self) -> int:
        """The number of edges, each a face."""
        return len(self.vertices)

    @property
    def centroid(self) -> NDArray[np.float64]:
        """The area centroid in the body frame [m], shape (2,)."""
        return np.array(self.polygon.centroid.coords[0])

    @property
    def centered(self) -> bool:
        """Whether the centre lies at the area centroid (within
        :data:`flatpush.polygon.CENTROID_TOLERANCE` of the size): where uniform pressure
        puts it."""
        return math.hypot(*(self.centroid - self.center)) <= CENTROID_TOLERANCE * self.size

    def edge(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Face k's end points ``v_k``, ``v_{k+1}`` in the body frame [m]."""
        return self.vertices[k], self.vertices[(k + 1) % self.n_faces]

    def _frame(self, k: int) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        """Face k's length [m], direction ``e_k`` and outward normal ``n_k``."""
        a, b = self.edge(k)
        length = float(np.hypot(*(b - a)))
        e = (b - a) / length
        return length, e, np.array([e[1], -e[0]])

    def contact_pieces(self, k: int, radius: float) -> list[tuple[float, float]]:
        """The ranges of ``t`` [m] from ``v_k`` along face k where a disk touches it alone.

        Parameters
        ----------
        k : int
            The face.
        radius : float
            The disk's radius [m].
        """
        r = check_positive("pusher.radius", radius)
        length, e, n = self._frame(k)
        origin = self.vertices[k] + r * n
        rho = r * (1.0 - _TOL)
        blocked = []
        for j in range(self.n_faces):
            if j == k:
                continue
            hit = _segment_line_interval(origin, e, *self.edge(j), rho)
            if hit is not None:
                blocked.append(hit)
        return _free_pieces(length, blocked)

    def face(self, k: int, radius: float | None = None) -> Face:
        """Face ``k`` about the centre: the whole edge, or with ``radius`` [m] the longest
        piece of :meth:`contact_pieces` (an empty range, ``c_min = c_max``, where the disk
        cannot rest on it alone)."""
        k = check_int("face", k, 0)
        if k >= self.n_faces:
            raise InvalidInputError(f"face: expected an index below {self.n_faces}, got {k}")
        length, e, n = self._frame(k)
        lo, hi = 0.0, length
        if radius is not None:
            pieces = self.contact_pieces(k, radius)
            lo, hi = max(pieces, key=lambda p: p[1] - p[0]) if pieces else (0.0, 0.0)
        a = self.vertices[k] - self.center
        h, start = float(n @ a), float(e @ a)
        e.setflags(write=False)
        n.setflags(write=False)
        return Face(k, e, n, h, math.atan2(n[0], -n[1]), start + lo, start + hi)

    def contact_faces(self, radius: float) -> list[Face]:
        """The faces a disk of ``radius`` [m] can rest on alone, with their contact ranges
        (:meth:`face`)."""
        return [f for f in (self.face(k, radius) for k in range(self.n_faces)) if f.c_max > f.c_min]

    def pushable(self, k: int, pusher_radius: float) -> bool:
        """Whether face ``k``'s contact range for the disk holds its foot, with a tenth of
        the range to spare on either side, and the centre lies inside the face's line: a
        push on it can go straight."""
        f = self.face(k, pusher_radius)
        return f.distance > 0.0 and f.holds_foot

    @property
    def about_center(self) -> NDArray[np.float64]:
        """The vertices relative to the centre [m], shape (n, 2)."""
        return np.asarray(self.vertices - self.center)

    def beta(self, beta: str | float) -> tuple[float, BetaModel]:
        """The geometric factor [m] of a scenario's ``beta`` option about the centre, and
        its model name: ``'uniform'`` (the radius of gyration), ``'limit_surface'`` (the
        mean distance) or a number. The first two assume uniform pressure, so they need the
        centre at the centroid (:attr:`centered`)."""
        if isinstance(beta, str):
            if beta not in ("uniform", "limit_surface"):
                raise InvalidInputError(
                    f"beta: expected 'uniform', 'limit_surface' or a number > 0, got {beta!r}"
                )
            if not self.centered:
                raise InvalidInputError(
                    f"slider.beta: expected a number where slider.center is off the area centroid "
                    f"(uniform pressure puts the centre at the centroid), got {beta!r}"
                )
            q, w = fan_quadrature(self.about_center)
            r2 = np.einsum("ij,ij->i", q, q)
            if beta == "uniform":
                return math.sqrt(float(w @ r2 / w.sum())), "uniform"
            return float(w @ np.sqrt(r2) / w.sum()), "limit_surface"
        return check_positive("beta", beta), "given"

    def pushed_on(self, k: int, pusher_radius: float, beta: str | float = "uniform") -> SliderPusher:
        """The model of pushing face ``k``: eq. (dk) in the face frame, as
        :meth:`flatpush.polygon.ConvexPolygon.pushed_on`, with the contact range of the disk
        (:meth:`face`) and the convex parts turned with the outline.

        Raises
        ------
        InvalidInputError
            Where the face's contact range does not contain its foot.
        """
        face = self.face(k, pusher_radius)
        value, model = self.beta(beta)
        turn = rotation_matrix(-face.psi).T
        outline = np.roll(self.about_center @ turn, -k, axis=0)
        parts = [(p - self.center) @ turn for p in self.parts]
        return SliderPusher.from_outline(
            outline, (face.c_min, face.c_max), pusher_radius, value, model, parts=parts
        )

    def outline(self, x_s: Any, y_s: Any, theta_s: Any) -> NDArray[np.float64]:
        """World coordinates of the vertices at poses of the centre, shape ``(..., n, 2)``."""
        return body_points_at(x_s, y_s, theta_s, self.about_center)


def outline_from_parts(parts: Any, center: Any = None) -> Outline:
    """The outline of a union of convex parts that share edges.

    Parameters
    ----------
    parts : sequence of array_like, each shape (m, 2)
        Convex polygons [m] in the body frame.
    center : array_like, shape (2,), optional
        As for :class:`Outline`.

    Raises
    ------
    InvalidInputError
        If a part is degenerate or the union is not one simple polygon without holes.
    """
    if not isinstance(parts, (list, tuple)) or not parts:
        raise InvalidInputError("slider.parts: expected a list of polygons, each a list of [x, y] vertices")
    polygons = []
    for i, part in enumerate(parts):
        v = check_array(f"slider.parts[{i}]", part, last_dim=2, min_rows=3)
        if not shapely.LinearRing(v).is_ccw:
            v = v[::-1]
        polygons.append(Polygon(_check_simple(v, f"slider.parts[{i}]")))
    union = shapely.union_all(polygons).simplify(0.0)
    if union.geom_type != "Polygon" or len(union.interiors):
        raise InvalidInputError("slider.parts: expected parts that join into one polygon without holes")
    ring = np.asarray(union.exterior.coords)[:-1]
    if not shapely.LinearRing(ring).is_ccw:
        ring = ring[::-1]
    return Outline(ring, center=center, parts=[np.asarray(p.exterior.coords)[:-1] for p in polygons])
