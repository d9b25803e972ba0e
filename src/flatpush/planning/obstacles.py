"""Polygon obstacles: convex pieces for the optimiser, shapely shapes for the checks."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon

from ..outline import convex_pieces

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
