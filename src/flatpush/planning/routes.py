"""Candidate routes for the initial guess: shortest paths in a visibility graph.

The obstacles are inflated by the half-width of the slider (plus clearance and a margin for
turning), merged, and the shortest polylines from start to goal among them are found with
Dijkstra's algorithm (scipy) and Yen's k-shortest-paths. Routes that pass the same
obstacles on the same sides are one homotopy class; only the best route of each class is
kept, so the planner's fallbacks explore different ways around the obstacles.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from numpy.typing import NDArray
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import LineString, Point, Polygon, box

__all__ = [
    "Route",
    "control_points_from_route",
    "homotopy_signature",
    "knots_from_route",
    "visibility_routes",
]


@dataclass(frozen=True, eq=False)
class Route:
    """A polyline from start to goal, shape (m, 2) [m], with its length and homotopy class."""

    points: NDArray[np.float64]
    length: float
    signature: tuple[int, ...]
    inflation: float


def homotopy_signature(points: npt.ArrayLike, anchors: NDArray[np.float64]) -> tuple[int, ...]:
    """Parity of crossings of the polyline with an upward ray from each anchor point.

    Two routes with the same end points and the same signature pass every obstacle (one
    anchor inside each) on the same side.
    """
    p = np.asarray(points, dtype=np.float64)
    a, b = p[:-1], p[1:]
    out = []
    for ax, ay in anchors:
        lo, hi = np.minimum(a[:, 0], b[:, 0]), np.maximum(a[:, 0], b[:, 0])
        spans = (lo <= ax) & (ax < hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            w = (ax - a[:, 0]) / (b[:, 0] - a[:, 0])
        y = a[:, 1] + w * (b[:, 1] - a[:, 1])
        out.append(int(np.count_nonzero(spans & (y > ay)) % 2))
    return tuple(out)


def _visibility(
    nodes: NDArray[np.float64], free: object, endpoints_free: object, near: float
) -> NDArray[np.float64]:
    n = nodes.shape[0]
    i, j = np.triu_indices(n, 1)
    segs = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
    ok = np.asarray(shapely.covers(free, segs))
    # edges at the start and goal (nodes 0, 1) may use the thinner inflation within ``near``
    # of that end point only; beyond it they need the full one
    at_end = np.flatnonzero((i < 2) | (j < 2))
    if at_end.size:
        ends = shapely.buffer(shapely.points(nodes[i[at_end]]), near)
        rest = shapely.difference(segs[at_end], ends)
        far = np.asarray(shapely.is_empty(rest)) | np.asarray(shapely.covers(free, rest))
        ok[at_end] = np.asarray(shapely.covers(endpoints_free, segs[at_end])) & far
    weight = np.full((n, n), np.inf)
    d = np.linalg.norm(nodes[i] - nodes[j], axis=1)
    weight[i[ok], j[ok]] = d[ok]
    weight[j[ok], i[ok]] = d[ok]
    return weight


def _shortest(weight: NDArray[np.float64], src: int, dst: int) -> list[int] | None:
    i, j = np.nonzero(np.isfinite(weight))  # sparse: a dense graph costs csgraph a masked copy
    graph = csr_array((weight[i, j], (i, j)), shape=weight.shape)
    dist, pred = dijkstra(graph, directed=True, indices=src, return_predecessors=True)
    if not np.isfinite(dist[dst]):
        return None
    path = [dst]
    while path[-1] != src:
        path.append(int(pred[path[-1]]))
    return path[::-1]


def _cost(weight: NDArray[np.float64], path: list[int]) -> float:
    return float(sum(weight[a, b] for a, b in itertools.pairwise(path)))


def _yen(weight: NDArray[np.float64], k: int) -> list[list[int]]:
    first = _shortest(weight, 0, 1)
    if first is None:
        return []
    found = [first]
    pending: list[tuple[float, list[int]]] = []
    while len(found) < k:
        last = found[-1]
        for s in range(len(last) - 1):
            root = last[: s + 1]
            w = weight.copy()
            for p in found:
                if p[: s + 1] == root and len(p) > s + 1:
                    w[p[s], p[s + 1]] = np.inf
            for node in root[:-1]:
                w[node, :] = np.inf
                w[:, node] = np.inf
            spur = _shortest(w, root[-1], 1)
            if spur is None:
                continue
            cand = root[:-1] + spur
            if all(cand != q for _, q in pending) and cand not in found:
                pending.append((_cost(weight, cand), cand))
        if not pending:
            break
        pending.sort(key=lambda item: item[0])
        found.append(pending.pop(0)[1])
    return found


def visibility_routes(
    start: npt.ArrayLike,
    goal: npt.ArrayLike,
    polygons: tuple[Polygon, ...],
    inflation: float,
    endpoint_inflation: float,
    workspace: tuple[float, float, float, float] | None,
    max_routes: int = 3,
    k_paths: int = 12,
) -> list[Route]:
    """Shortest routes from start to goal in distinct homotopy classes.

    Parameters
    ----------
    start, goal : array_like, shape (2,)
        End points [m].
    polygons : tuple of Polygon
        The obstacles as given.
    inflation : float
        Distance by which the obstacles are grown (and the workspace shrunk) [m].
    endpoint_inflation : float
        Thinner inflation used for the edges that leave the start or reach the goal, so that
        a start close to an obstacle still connects [m].
    workspace : (xmin, xmax, ymin, ymax) or None
    max_routes : int
        Number of homotopy classes to return at most.
    k_paths : int
        Number of shortest paths enumerated to find them.

    Returns
    -------
    list of Route
        Sorted by length; empty when no route exists at this inflation.
    """
    s = np.asarray(start, dtype=np.float64)
    g = np.asarray(goal, dtype=np.float64)
    grown = shapely.union_all([p.buffer(inflation, join_style="mitre", mitre_limit=1.5) for p in polygons])
    thin = shapely.union_all(
        [p.buffer(endpoint_inflation, join_style="mitre", mitre_limit=1.5) for p in polygons]
    )
    if workspace is None:
        pts = np.vstack([s, g] + [np.asarray(p.exterior.coords) for p in polygons])
        lo, hi = pts.min(0), pts.max(0)
        span = float(np.max(hi - lo)) + 4.0 * inflation + 1.0
        region: Polygon = box(lo[0] - span, lo[1] - span, hi[0] + span, hi[1] + span)
        inner, inner_thin = region, region
    else:
        region = box(workspace[0], workspace[2], workspace[1], workspace[3])
        inner = region.buffer(-inflation, join_style="mitre")
        inner_thin = region.buffer(-endpoint_inflation, join_style="mitre")
    # a sliver of slack for segments along the free set's edges; GEOS returns an empty
    # buffer for distances below ~1e-16 of the coordinates, hence the relative floor
    slack = max(1e-9, 1e-14 * float(np.max(np.abs(region.bounds))))
    free = inner.difference(grown).buffer(slack)
    free_thin = inner_thin.difference(thin).buffer(slack)
    shapely.prepare(free)
    shapely.prepare(free_thin)
    if not (free_thin.covers(Point(s)) and free_thin.covers(Point(g))):
        return []
    corners = []
    for part in shapely.get_parts(grown):
        ring = np.asarray(part.exterior.coords)[:-1]
        corners.append(ring)
    if workspace is not None and not inner.is_empty:
        for part in shapely.get_parts(inner):
            corners.append(np.asarray(part.exterior.coords)[:-1])
    nodes = np.vstack([s, g, *corners]) if corners else np.vstack([s, g])
    keep = np.asarray(shapely.covers(free_thin, shapely.points(nodes)))
    keep[:2] = True
    nodes = nodes[keep]
    weight = _visibility(nodes, free, free_thin, 2.0 * inflation)
    anchors = np.array([np.asarray(p.representative_point().coords)[0] for p in polygons]).reshape(-1, 2)
    routes: list[Route] = []
    seen: set[tuple[int, ...]] = set()
    for path in _yen(weight, k_paths):
        pts = nodes[path]
        sig = homotopy_signature(pts, anchors)
        if sig in seen:
            continue
        seen.add(sig)
        routes.append(Route(pts, float(LineString(pts).length), sig, inflation))
        if len(routes) >= max_routes:
            break
    return routes


def knots_from_route(
    points: npt.ArrayLike, spans: int, dense: npt.ArrayLike | None = None, degree: int = 5
) -> NDArray[np.float64]:
    """A clamped knot vector on [0, 1] for a spline that follows a route.

    ``spans`` uniform knot spans, plus a knot at the arc-length fraction of every vertex
    marked ``dense`` (the points of a tight turn-around, which uniform knots would smooth
    away). Knots closer than 1e-3 are merged.

    Parameters
    ----------
    points : array_like, shape (m, 2)
        Route vertices [m].
    spans : int
        Number of uniform knot spans.
    dense : array_like of bool, shape (m,), optional
        Vertices that get a knot of their own.
    degree : int

    Returns
    -------
    ndarray, shape (n_control + degree + 1,)
    """
    p = np.asarray(points, dtype=np.float64)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(seg)]) / max(float(np.sum(seg)), 1e-300)
    inner = list(np.linspace(0.0, 1.0, spans + 1)[1:-1])
    if dense is not None:
        inner += list(u[np.asarray(dense, dtype=bool)])
    merged: list[float] = []
    for knot in sorted(inner):
        if 1e-3 < knot < 1.0 - 1e-3 and (not merged or knot - merged[-1] > 1e-3):
            merged.append(float(knot))
    return np.concatenate([np.zeros(degree + 1), merged, np.ones(degree + 1)])


def control_points_from_route(
    points: npt.ArrayLike, n_control: int, degree: int = 5, knots: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """Control points of a clamped B-spline on [0, 1] fitted to a polyline by least squares.

    The polyline is resampled by arc length, so tau is close to a normalised arc length; the
    fit rounds the corners. The end control points are the polyline's end points.

    Parameters
    ----------
    points : array_like, shape (m, 2)
    n_control : int
    degree : int
    knots : ndarray, optional
        The knot vector (``n_control + degree + 1`` knots); clamped uniform by default.

    Returns
    -------
    ndarray, shape (n_control, 2)
    """
    from scipy.interpolate import make_lsq_spline

    from ..paths import clamped_uniform_knots

    p = np.asarray(points, dtype=np.float64)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-12])
    p = p[keep]
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if knots is None:
        knots = clamped_uniform_knots(n_control, degree)
    spans = np.unique(knots)
    u = np.union1d(
        np.linspace(0.0, 1.0, 20 * n_control),
        (spans[:-1, None] + np.diff(spans)[:, None] * np.linspace(0, 1, 9)[None, :]).ravel(),
    )
    samples = np.column_stack([np.interp(u * cum[-1], cum, p[:, k]) for k in range(2)])
    ctrl = np.asarray(make_lsq_spline(u, samples, knots, k=degree).c, dtype=np.float64)
    ctrl[0], ctrl[-1] = p[0], p[-1]
    return ctrl
