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

from ._validate import check_array, check_positive
from .errors import InvalidInputError
from .polygon import Face

__all__ = ["Outline", "outline_from_parts"]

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
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    if np.any(np.abs(turns) <= _TOL * size * size):
        k = int(np.flatnonzero(np.abs(turns) <= _TOL * size * size)[0])
        raise InvalidInputError(
            f"{name}: vertex {(k + 1) % len(vertices)} lies on a straight line with its neighbours"
        )
    if not ring.is_ccw:
        raise InvalidInputError(f"{name}: expected the vertices counter-clockwise")
    return vertices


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

    Raises
    ------
    InvalidInputError
        If the outline is degenerate, intersects itself or runs clockwise.
    """

    vertices: NDArray[np.float64]
    center: NDArray[np.float64]

    def __init__(self, vertices: Any, center: Any = None) -> None:
        v = _check_simple(check_array("slider.polygon", vertices, last_dim=2, min_rows=3), "slider.polygon")
        object.__setattr__(self, "vertices", v)
        if center is None:
            c = np.array(Polygon(v).centroid.coords[0])
        else:
            c = check_array("slider.center", center, last_dim=2)
            if not Polygon(v).buffer(_TOL * self.size).contains(shapely.Point(c)):
                raise InvalidInputError(
                    f"slider.center: expected a point inside the outline, got {c.tolist()}"
                )
        object.__setattr__(self, "center", c)

    @property
    def size(self) -> float:
        """The outline's extent [m]: the larger side of its bounding box."""
        return float(np.max(np.ptp(self.vertices, axis=0)))

    @property
    def polygon(self) -> Polygon:
        """The outline as a shapely polygon in the body frame."""
        return Polygon(self.vertices)

    @property
    def n_faces(self) -> int:
        """The number of edges, each a face."""
        return len(self.vertices)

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

    def faces(self, radius: float) -> list[Face]:
        """The pushable faces for a disk of ``radius`` [m], with their contact ranges.

        Each :class:`~flatpush.polygon.Face` is in a frame at the centre of the limit
        surface; ``c_min``, ``c_max`` bound the longest piece of :meth:`contact_pieces`.
        Faces on which the disk cannot rest alone are left out.
        """
        out = []
        for k in range(self.n_faces):
            pieces = self.contact_pieces(k, radius)
            if not pieces:
                continue
            lo, hi = max(pieces, key=lambda p: p[1] - p[0])
            _, e, n = self._frame(k)
            a = self.vertices[k] - self.center
            h, start = float(n @ a), float(e @ a)
            out.append(
                Face(
                    index=k,
                    direction=e,
                    normal=n,
                    distance=h,
                    psi=math.atan2(n[0], -n[1]),
                    c_min=start + lo,
                    c_max=start + hi,
                )
            )
        return out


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
    return Outline(ring, center=center)
