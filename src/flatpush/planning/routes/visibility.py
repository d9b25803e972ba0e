"""Candidate routes for the initial guess: shortest paths in a visibility graph.

The obstacles are inflated by the half-width of the slider (plus clearance and a margin for
turning), merged, and the shortest polylines from start to goal among them are found with
Dijkstra's algorithm (scipy) and Yen's k-shortest-paths. Routes that pass the same
obstacles on the same sides are one homotopy class; only the best route of each class is
kept, so the planner's fallbacks explore different ways around the obstacles.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from numpy.typing import NDArray
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import Polygon, box

from .. import clock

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


#: Up to this many nodes every pair is a candidate edge; beyond, each node's nearest
#: :data:`NEIGHBOURS` (the start and the goal: all nodes).
ALL_PAIRS = 400
NEIGHBOURS = 48


def _candidate_pairs(nodes: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Index pairs ``i < j`` of the visibility edges to test."""
    n = nodes.shape[0]
    if n <= ALL_PAIRS:
        return np.triu_indices(n, 1)
    from scipy.spatial import cKDTree

    _, near = cKDTree(nodes).query(nodes, k=min(NEIGHBOURS + 1, n))
    i = np.repeat(np.arange(n), near.shape[1])
    j = near.ravel()
    ends = np.arange(2)  # the start and the goal see every node
    i = np.concatenate([i, np.repeat(ends, n)])
    j = np.concatenate([j, np.tile(np.arange(n), 2)])
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    keep = lo < hi
    code = np.unique(lo[keep].astype(np.int64) * n + hi[keep])
    return (code // n).astype(np.intp), (code % n).astype(np.intp)


def _tangent(
    nodes: NDArray[np.float64],
    prev: NDArray[np.float64],
    nxt: NDArray[np.float64],
    i: NDArray[np.intp],
    j: NDArray[np.intp],
) -> NDArray[np.bool_]:
    """Whether edge ``i -> j`` leaves node ``i`` tangent to its obstacle: both of the
    obstacle's neighbouring vertices on one side of the edge (a shortest path bends only
    around an obstacle, never into it). Nodes without neighbours (NaN) pass."""
    d = nodes[j] - nodes[i]
    a, b = prev[i] - nodes[i], nxt[i] - nodes[i]
    sa = d[:, 0] * a[:, 1] - d[:, 1] * a[:, 0]
    sb = d[:, 0] * b[:, 1] - d[:, 1] * b[:, 0]
    return ~(sa * sb < 0.0)


class _Blockers:
    """The inflated obstacles shrunk by a sliver (edges along their sides pass), for
    vectorised intersection tests: one prepared geometry where they are few (long edges
    cross it fast), an STR-tree of them where they are many (short edges touch few)."""

    MANY = 64

    def __init__(self, parts: NDArray[np.object_], slack: float) -> None:
        shrunk = shapely.buffer(parts, -slack, join_style="mitre")
        self.tree = shapely.STRtree(shrunk) if shrunk.size > self.MANY else None
        self.union = shapely.union_all(shrunk)
        shapely.prepare(self.union)

    def hits(self, geoms: NDArray[np.object_]) -> NDArray[np.bool_]:
        """Which of ``geoms`` intersect a blocker."""
        if self.tree is None:
            return np.asarray(shapely.intersects(self.union, geoms), dtype=bool).reshape(-1)
        out = np.zeros(np.size(geoms), dtype=bool)
        if out.size:
            out[np.unique(self.tree.query(geoms, predicate="intersects")[0])] = True
        return out


def _visibility(
    nodes: NDArray[np.float64],
    prev: NDArray[np.float64],
    nxt: NDArray[np.float64],
    blockers: _Blockers,
    thin: _Blockers,
    inner: object,
    inner_thin: object,
    near: float,
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]]:
    """The visibility edges (i, j, length) among the nodes (start 0, goal 1).

    An edge is kept when it leaves both ends tangent to their obstacles, stays inside the
    workspace region ``inner`` (a box: both ends inside it) and crosses no blocker
    (:class:`_Blockers`). Edges at the start and goal may use the thinner inflation
    (``thin``, ``inner_thin``) within ``near`` of that end point only.
    """
    i, j = _candidate_pairs(nodes)
    keep = _tangent(nodes, prev, nxt, i, j) & _tangent(nodes, prev, nxt, j, i)
    i, j = i[keep], j[keep]
    segs = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
    ok = np.zeros(i.size, dtype=bool)
    inside = np.asarray(shapely.covers(inner, shapely.points(nodes)))
    mid = np.flatnonzero((i >= 2) & (j >= 2))
    ok[mid] = inside[i[mid]] & inside[j[mid]] & ~blockers.hits(segs[mid])
    ends = np.flatnonzero((i < 2) | (j < 2))
    if ends.size:
        end_segs = segs[ends]
        good = np.asarray(shapely.covers(inner_thin, end_segs)) & ~thin.hits(end_segs)
        # beyond ``near`` of its end point (start or goal) the edge needs the full inflation
        rest = shapely.difference(end_segs, shapely.buffer(shapely.points(nodes[i[ends]]), near))
        far = np.flatnonzero(~np.asarray(shapely.is_empty(rest)))
        good[far] &= np.asarray(shapely.covers(inner, rest[far])) & ~blockers.hits(rest[far])
        ok[ends] = good
    i, j = i[ok], j[ok]
    return i, j, np.linalg.norm(nodes[i] - nodes[j], axis=1)


class _Graph:
    """An undirected weighted graph on ``n`` nodes, as one CSR matrix of directed edges
    both ways; banned nodes and edges get infinite weights in a copy of its data."""

    def __init__(self, n: int, i: NDArray[np.intp], j: NDArray[np.intp], w: NDArray[np.float64]) -> None:
        self.n = n
        self.csr = csr_array(
            (np.concatenate([w, w]), (np.concatenate([i, j]), np.concatenate([j, i]))), shape=(n, n)
        )
        self.csr.sort_indices()
        self.rows = np.repeat(np.arange(n), np.diff(self.csr.indptr))

    def shortest(
        self,
        a: int,
        b: int,
        banned_nodes: list[int] | None = None,
        banned_edges: list[tuple[int, int]] | None = None,
    ) -> list[int] | None:
        """The shortest path from ``a`` to ``b`` (Dijkstra, scipy) avoiding some nodes and
        directed edges; None where there is none."""
        graph = self.csr
        if banned_nodes or banned_edges:
            data = graph.data.copy()
            if banned_nodes:
                banned = np.zeros(self.n, dtype=bool)
                banned[banned_nodes] = True
                data[banned[self.rows] | banned[graph.indices]] = np.inf
            for u, v in banned_edges or ():
                lo, hi = graph.indptr[u], graph.indptr[u + 1]
                data[lo + np.searchsorted(graph.indices[lo:hi], v)] = np.inf
            graph = csr_array((data, graph.indices, graph.indptr), shape=graph.shape)
        dist, pred = dijkstra(graph, directed=True, indices=a, return_predecessors=True)
        if not np.isfinite(dist[b]):
            return None
        path = [b]
        while path[-1] != a:
            path.append(int(pred[path[-1]]))
        return path[::-1]


def _yen(graph: _Graph, k: int, length: Callable[[list[int]], float], deadline: float) -> Iterator[list[int]]:
    """The shortest loopless paths from node 0 to node 1 in order (Yen's algorithm), up to
    ``k`` of them, as many as there are before ``deadline`` (a ``clock.now()``
    value); each is found when the caller asks for it."""
    first = graph.shortest(0, 1)
    if first is None:
        return
    found = [first]
    yield first
    pending: list[tuple[float, list[int]]] = []
    while len(found) < k and clock.now() < deadline:
        last = found[-1]
        for s in range(len(last) - 1):
            root = last[: s + 1]
            edges = [(p[s], p[s + 1]) for p in found if p[: s + 1] == root and len(p) > s + 1]
            spur = graph.shortest(root[-1], 1, banned_nodes=root[:-1], banned_edges=edges)
            if spur is None:
                continue
            cand = root[:-1] + spur
            if all(cand != q for _, q in pending) and cand not in found:
                pending.append((length(cand), cand))
        if not pending:
            return
        pending.sort(key=lambda item: item[0])
        found.append(pending.pop(0)[1])
        yield found[-1]


def _convex_corners(
    parts: NDArray[np.object_],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The convex vertices of the polygons' outer rings (shortest paths bend only there),
    with each one's neighbours on its ring: arrays (k, 2)."""
    nodes, prev, nxt = [], [], []
    for part in parts:
        ring = np.asarray(part.exterior.coords)[:-1]
        x, y = ring[:, 0], ring[:, 1]
        if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0.0:  # counter-clockwise
            ring = ring[::-1]
        before, after = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
        u, v = ring - before, after - ring
        convex = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0] > 0.0
        nodes.append(ring[convex])
        prev.append(before[convex])
        nxt.append(after[convex])
    if not nodes:
        return np.empty((0, 2)), np.empty((0, 2)), np.empty((0, 2))
    return np.vstack(nodes), np.vstack(prev), np.vstack(nxt)


def visibility_routes(
    start: npt.ArrayLike,
    goal: npt.ArrayLike,
    polygons: tuple[Polygon, ...],
    inflation: float,
    endpoint_inflation: float,
    workspace: tuple[float, float, float, float] | None,
    max_routes: int = 3,
    k_paths: int = 12,
    deadline: float = float("inf"),
) -> list[Route]:
    """Shortest routes from start to goal in distinct homotopy classes.

    The nodes of the visibility graph are the start, the goal, the convex corners of the
    inflated obstacles (merged where they overlap) and the workspace's corners; the edges
    are tested in a few vectorised calls (:func:`_visibility`), among every pair of nodes,
    or beyond :data:`ALL_PAIRS` nodes each node's :data:`NEIGHBOURS` nearest.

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
    deadline : float
        ``clock.now()`` value after which no further path is enumerated.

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
    inner, inner_thin = inner.buffer(slack), inner_thin.buffer(slack)
    grown_parts = np.asarray(shapely.get_parts(grown), dtype=object)
    thin_parts = np.asarray(shapely.get_parts(thin), dtype=object)
    blockers, thin_blockers = _Blockers(grown_parts, slack), _Blockers(thin_parts, slack)
    ends = shapely.points(np.vstack([s, g]))
    if not (np.all(shapely.covers(inner_thin, ends)) and not np.any(thin_blockers.hits(ends))):
        return []
    corners, prev, nxt = _convex_corners(grown_parts[~np.asarray(shapely.is_empty(grown_parts), dtype=bool)])
    if workspace is not None and not inner.is_empty:
        box_corners = np.asarray(inner.exterior.coords)[:-1]
        corners = np.vstack([corners, box_corners])
        prev = np.vstack([prev, np.full_like(box_corners, np.nan)])
        nxt = np.vstack([nxt, np.full_like(box_corners, np.nan)])
    nodes = np.vstack([s, g, corners])
    prev = np.vstack([np.full((2, 2), np.nan), prev])
    nxt = np.vstack([np.full((2, 2), np.nan), nxt])
    points = shapely.points(nodes)
    keep = np.asarray(shapely.covers(inner_thin, points)) & ~thin_blockers.hits(points)
    keep[:2] = True
    nodes, prev, nxt = nodes[keep], prev[keep], nxt[keep]
    i, j, w = _visibility(nodes, prev, nxt, blockers, thin_blockers, inner, inner_thin, 2.0 * inflation)
    graph = _Graph(nodes.shape[0], i, j, w)
    anchors = np.array([np.asarray(p.representative_point().coords)[0] for p in polygons]).reshape(-1, 2)

    def length(path: list[int]) -> float:
        return float(np.sum(np.linalg.norm(np.diff(nodes[path], axis=0), axis=1)))

    routes: list[Route] = []
    seen: set[tuple[int, ...]] = set()
    for path in _yen(graph, k_paths, length, deadline):
        pts = nodes[path]
        sig = homotopy_signature(pts, anchors)
        if sig in seen:
            continue
        seen.add(sig)
        routes.append(Route(pts, length(path), sig, inflation))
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

    from ...paths import clamped_uniform_knots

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
