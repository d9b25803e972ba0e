"""The scenario's value checks: each names the field by its path and returns the cleaned value."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray

from .._validate import _is_real_scalar
from ..errors import InvalidInputError
from ..outline import Outline, outline_from_parts, vertex_turns
from ..polygon import CENTROID_TOLERANCE, ConvexPolygon

__all__ = [
    "BETA_NAMES",
    "SliderGeometry",
    "beta_value",
    "cached_slider_shape",
    "number",
    "optional_positive",
    "section",
    "show_value",
    "simple_polygon",
    "slider_shape",
]

BETA_NAMES = ("uniform", "limit_surface")
"""The named geometric factors accepted for ``slider.beta``."""


def show_value(value: object, limit: int = 60) -> str:
    """A short, one-line rendering of an offending value, in the file's terms."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, Mapping):
        text = f"a mapping {dict(value)!r}"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def number(path: str, value: object, bound: str = "", finite_hint: str = "") -> float:
    """Return ``value`` as a finite float; ``bound`` is ``''``, ``'> 0'`` or ``'>= 0'``."""
    want = f" {bound}" if bound else finite_hint
    if not _is_real_scalar(value):
        raise InvalidInputError(f"{path}: expected a number{want}, got {show_value(value)}")
    out = float(value)  # type: ignore[arg-type]
    if not math.isfinite(out):
        raise InvalidInputError(f"{path}: expected a finite number{want}, got {out!r}")
    if (bound == "> 0" and out <= 0.0) or (bound == ">= 0" and out < 0.0):
        raise InvalidInputError(f"{path}: expected a number{want}, got {out!r}")
    return out


def optional_positive(path: str, value: object) -> float | None:
    return None if value is None else number(path, value, "> 0")


def beta_value(path: str, value: object) -> str | float:
    if isinstance(value, str) and value in BETA_NAMES:
        return value
    if _is_real_scalar(value) and math.isfinite(float(value)) and float(value) > 0.0:  # type: ignore[arg-type]
        return float(value)  # type: ignore[arg-type]
    shown = repr(float(value)) if _is_real_scalar(value) else show_value(value)  # type: ignore[arg-type]
    raise InvalidInputError(f"{path}: expected 'uniform', 'limit_surface' or a number > 0, got {shown}")


def section(path: str, value: object, keys: tuple[tuple[str, ...], tuple[str, ...]]) -> Mapping[str, Any]:
    """Check that ``value`` is a mapping with all required and no unknown keys."""
    required, optional = keys
    allowed = (*required, *optional)
    if not isinstance(value, Mapping):
        raise InvalidInputError(
            f"{path}: expected a mapping with keys {', '.join(allowed)}, got {show_value(value)}"
        )
    for key in value:
        if key not in allowed:
            raise InvalidInputError(f"{path}.{key}: unknown key (expected one of: {', '.join(allowed)})")
    for key in required:
        if key not in value:
            raise InvalidInputError(f"{path}.{key}: missing required key")
    return value


def simple_polygon(path: str, value: object) -> NDArray[np.float64]:
    """Check one obstacle and return its vertices as a read-only (n, 2) array.

    A closing vertex equal to the first is dropped; the polygon must have at least three
    vertices, no repeated consecutive vertices, non-zero area and no self-intersections.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise InvalidInputError(f"{path}: expected a list of [x, y] vertices, got {show_value(value)}")
    rows: list[tuple[float, float]] = []
    for j, vertex in enumerate(value):
        if isinstance(vertex, np.ndarray):
            vertex = vertex.tolist()
        if (
            isinstance(vertex, (str, bytes))
            or not isinstance(vertex, Sequence)
            or len(vertex) != 2
            or not all(_is_real_scalar(v) and math.isfinite(float(v)) for v in vertex)
        ):
            raise InvalidInputError(
                f"{path}[{j}]: expected a pair [x, y] of finite numbers, got {show_value(vertex)}"
            )
        rows.append((float(vertex[0]), float(vertex[1])))
    closed = len(rows) >= 2 and rows[0] == rows[-1]
    if closed:
        rows.pop()
    n = len(rows)
    if n < 3:
        note = " (after dropping the closing vertex)" if closed else ""
        raise InvalidInputError(f"{path}: expected at least 3 vertices, got {n}{note}")
    verts = np.array(rows, dtype=np.float64)
    for j in range(n):
        k = j + 1 if j + 1 < n else 0
        if rows[j] == rows[k]:
            x, y = rows[j]  # k == 0 only if the input was closed, so [j + 1] is the input index
            raise InvalidInputError(
                f"{path}: vertices [{j}] and [{j + 1}] coincide at ({x:.6g}, {y:.6g}); "
                "expected distinct consecutive vertices"
            )
    centred = verts - verts.mean(axis=0)
    sing = np.linalg.svd(centred, compute_uv=False)
    if sing[1] <= 1e-9 * sing[0]:
        raise InvalidInputError(
            f"{path}: degenerate polygon: all {n} vertices are collinear (zero area); "
            "expected a polygon with non-zero area"
        )
    reason = shapely.is_valid_reason(shapely.Polygon(verts))
    if reason != "Valid Geometry":
        match = re.match(r"^(?:Ring )?Self-intersection\[(\S+) (\S+)\]", reason)
        if match:
            x, y = float(match.group(1)), float(match.group(2))
            raise InvalidInputError(f"{path}: polygon is self-intersecting at ({x:.6g}, {y:.6g})")
        raise InvalidInputError(f"{path}: invalid polygon ({reason}); expected a simple polygon")
    verts.setflags(write=False)
    return verts


@dataclass(frozen=True, eq=False)
class SliderGeometry:
    """A polygon slider as checked.

    Attributes
    ----------
    shape : ConvexPolygon or Outline
        The slider about its centre of the limit surface (the origin of its vertices).
    ring : ndarray, shape (n, 2)
        The outline in the body frame [m], counter-clockwise.
    offset : ndarray, shape (2,)
        The centre in the body frame [m]: zero where the body origin is the centre.
    """

    shape: ConvexPolygon | Outline
    ring: NDArray[np.float64]
    offset: NDArray[np.float64]


def _centred(vertices: NDArray[np.float64]) -> bool:
    """Whether the area centroid lies at the origin, within
    :data:`flatpush.polygon.CENTROID_TOLERANCE` of the largest distance between vertices."""
    size = float(np.max(np.linalg.norm(vertices[:, None] - vertices[None], axis=-1)))
    return bool(np.hypot(*shapely.Polygon(vertices).centroid.coords[0]) <= CENTROID_TOLERANCE * size)


def slider_shape(polygon: object, center: object = None, parts: object = None) -> SliderGeometry:
    """Check a polygon slider: its ``polygon`` (:func:`simple_polygon`), or the convex
    ``parts`` it is the union of (:func:`flatpush.outline.outline_from_parts`), and its
    ``center``.

    Without a centre, a polygon whose centroid lies at the origin (within
    :data:`flatpush.polygon.CENTROID_TOLERANCE` of its size) has its centre there: a convex
    one is then a :class:`~flatpush.polygon.ConvexPolygon` about the origin. Any other is an
    :class:`~flatpush.outline.Outline` moved so that its centre (by default the area
    centroid) is the origin, with ``offset`` the move.
    """
    if parts is not None:
        outline = outline_from_parts(parts, center)
    else:
        verts = simple_polygon("slider.polygon", polygon)
        turns = vertex_turns(verts)
        if center is None and (np.all(turns > 0.0) or np.all(turns < 0.0)) and _centred(verts):
            try:
                shape = ConvexPolygon(np.array(verts))
            except InvalidInputError as exc:
                text = str(exc)
                raise InvalidInputError(
                    text if text.startswith("slider.polygon") else f"slider.polygon: {text}"
                ) from None
            return SliderGeometry(shape, shape.vertices, np.zeros(2))
        outline = Outline(verts, center)
    if center is None and _centred(outline.vertices):
        outline = Outline(outline.vertices, np.zeros(2), outline.parts)
    if center is not None and not outline.polygon.buffer(1e-9 * outline.size).contains(
        shapely.Point(outline.center)
    ):
        raise InvalidInputError(
            f"slider.center: expected a point inside the outline, got {outline.center.tolist()}"
        )
    c = outline.center
    centred = Outline(outline.vertices - c, center=np.zeros(2), parts=[p - c for p in outline.parts])
    return SliderGeometry(centred, outline.vertices, c.copy())


@lru_cache(maxsize=256)
def cached_slider_shape(
    polygon: tuple[tuple[float, float], ...],
    center: tuple[float, float] | None,
    parts: tuple[tuple[tuple[float, float], ...], ...] | None,
) -> SliderGeometry:
    """:func:`slider_shape` of checked, hashable values, computed once."""
    return slider_shape(polygon, center, parts)
