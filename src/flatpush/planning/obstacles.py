"""Polygon obstacles: convex pieces for the optimiser, shapely shapes for the checks."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon

__all__ = ["ConvexPiece", "Obstacles", "convex_pieces", "polygon_array"]


def polygon_array(polygons: Sequence[npt.ArrayLike]) -> NDArray[np.object_]:
    """shapely Polygons of vertex arrays (any vertex counts), as a numpy object array for
    shapely's vectorised functions."""
    out = np.empty(len(polygons), dtype=object)
    out[:] = [Polygon(np.asarray(v, dtype=np.float64)) for v in polygons]
    return out


@dataclass(frozen=True, eq=False)
class ConvexPiece:
    """A convex part of obstacle ``owner``, vertices counter-clockwise, shape (m, 2) [m]."""

    owner: int
    vertices: NDArray[np.float64]


def _ccw(vertices: NDArray[np.float64]) -> NDArray[np.float64]:
    x, y = vertices[:, 0], vertices[:, 1]
    area2 = np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    return vertices if area2 > 0 else vertices[::-1]


def _is_convex(poly: Polygon) -> bool:
    return bool(abs(poly.convex_hull.area - poly.area) <= 1e-9 * max(poly.area, 1e-12))


def convex_pieces(vertices: npt.ArrayLike) -> list[NDArray[np.float64]]:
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
class Obstacles:
    """The obstacles of a scenario, as given and as convex pieces.

    Attributes
    ----------
    polygons : tuple of shapely Polygon
        As given (convex or not).
    pieces : tuple of ConvexPiece
        Convex decomposition, each piece knowing its owner polygon.
    """

    polygons: tuple[Polygon, ...]
    pieces: tuple[ConvexPiece, ...]

    @classmethod
    def from_vertices(
        cls, polygons: list[NDArray[np.float64]] | tuple[NDArray[np.float64], ...]
    ) -> Obstacles:
        """Build from vertex arrays, one (m_i, 2) array per obstacle."""
        shapes = tuple(Polygon(np.asarray(v, dtype=np.float64)) for v in polygons)
        pieces = tuple(ConvexPiece(i, piece) for i, v in enumerate(polygons) for piece in convex_pieces(v))
        return cls(shapes, pieces)

    def __len__(self) -> int:
        return len(self.polygons)

    def distances(self, geometry: object) -> NDArray[np.float64]:
        """Distance from a shapely geometry (or an array of them) to every obstacle, shape (..., n)."""
        geoms = np.asarray(geometry, dtype=object)
        if not self.polygons:
            return np.empty((*geoms.shape, 0))
        return np.asarray(
            shapely.distance(geoms[..., None], np.asarray(self.polygons, dtype=object)), dtype=np.float64
        )
