"""Transits: the pusher's shortest way around the slider between two pushes.

The pusher's centre must keep out of the slider's outline grown by the pusher's radius and
a clearance. The way is the shortest path over the grown outline's vertices (a visibility
graph). An end that lies inside the grown outline (the pusher in contact at a push's end,
or the start of a push near an inner corner) is joined to the graph by a straight escape:
from the start, away from the nearest point of the slider; to the goal, along the face's
normal.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import nearest_points

__all__ = ["TransitMap", "detour_lengths"]


class TransitMap:
    """The free space of the pusher's centre around one placement of the slider.

    Parameters
    ----------
    slider : shapely.Polygon
        The slider's outline in the world [px].
    clearance : float
        The pusher's radius plus the clearance kept in transit [px].
    box : tuple of float
        ``(x_min, y_min, x_max, y_max)``: where the pusher's centre can go [px].
    """

    def __init__(self, slider: Polygon, clearance: float, box: tuple[float, float, float, float]) -> None:
        self.slider = slider
        self.grown = slider.buffer(clearance, join_style="mitre", mitre_limit=2.0)
        self._inner = self.grown.buffer(-1e-3 * clearance)
        self.box = box
        nodes = np.asarray(self.grown.exterior.coords)[:-1]
        x0, y0, x1, y1 = box
        inside = (nodes[:, 0] >= x0) & (nodes[:, 0] <= x1) & (nodes[:, 1] >= y0) & (nodes[:, 1] <= y1)
        self.nodes = nodes[inside]

    def blocked(self, point: NDArray[np.float64]) -> bool:
        """Whether the pusher's centre at ``point`` is inside the grown outline."""
        return bool(self._inner.contains(Point(point)))

    def _visible(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
        return not self._inner.intersects(LineString([a, b]))

    def _exit_along(self, point: NDArray[np.float64], direction: NDArray[np.float64]) -> NDArray[np.float64]:
        """The first point outside the grown outline on the ray from ``point`` along ``direction``."""
        reach = 4.0 * math.sqrt(self.grown.area)
        ray = LineString([point, point + reach * direction])
        outside = ray.difference(self._inner)
        if outside.is_empty:
            return point
        parts = getattr(outside, "geoms", [outside])
        starts = [np.asarray(g.coords[0]) for g in parts]
        first = min(starts, key=lambda q: float(np.hypot(*(q - point))))
        return np.asarray(first + 1e-2 * direction)

    def escape_from(self, point: NDArray[np.float64]) -> NDArray[np.float64]:
        """Where the pusher leaves the grown outline from ``point``: away from the slider's nearest point."""
        near = np.asarray(nearest_points(self.slider.exterior, Point(point))[0].coords[0])
        away = point - near
        length = float(np.hypot(*away))
        if self.slider.contains(Point(point)):
            away = -away
        if length < 1e-9:
            c = np.asarray(self.slider.centroid.coords[0])
            away = point - c
            length = float(np.hypot(*away))
        return self._exit_along(point, away / length)

    def path(
        self,
        start: NDArray[np.float64],
        goal: NDArray[np.float64],
        goal_normal: NDArray[np.float64],
        approach: float,
    ) -> tuple[NDArray[np.float64], list[int]] | None:
        """The pusher's way from ``start`` to ``goal``, and where on it to stop; None if there is none.

        The way ends with a straight approach along ``goal_normal`` (the pushed face's
        outward normal), at least ``approach`` [px] long and starting outside the grown
        outline.

        Returns
        -------
        points : ndarray, shape (k, 2)
            The way, its first row ``start`` and its last ``goal``.
        stops : list of int
            The rows where the pusher comes to rest before going on: the end of the escape
            from the start and the start of the approach, so that neither is cut short.
        """
        head = [start]
        a = start
        if self.blocked(start):
            a = self.escape_from(start)
            head.append(a)
        b = goal + approach * goal_normal
        if self.blocked(b):
            b = self._exit_along(b, goal_normal)
        tail = [b, goal]
        if self._visible(a, b):
            middle: list[NDArray[np.float64]] = []
        else:
            points = np.vstack([a, b, self.nodes])
            k = len(points)
            weights = np.zeros((k, k))
            for i in range(k):
                for j in range(i + 1, k):
                    if self._visible(points[i], points[j]):
                        weights[i, j] = weights[j, i] = max(float(np.hypot(*(points[i] - points[j]))), 1e-9)
            dist, previous = dijkstra(weights, indices=0, return_predecessors=True)
            if not math.isfinite(dist[1]):
                return None
            chain = []
            node = int(previous[1])
            while node > 0:
                chain.append(points[node])
                node = int(previous[node])
            middle = chain[::-1]
        points = np.array([*head, *middle, *tail])
        x0, y0, x1, y1 = self.box
        tol = 1e-6
        if np.any(
            (points[1:, 0] < x0 - tol)
            | (points[1:, 0] > x1 + tol)
            | (points[1:, 1] < y0 - tol)
            | (points[1:, 1] > y1 + tol)
        ):
            return None
        stops = {len(head) - 1, len(points) - 2} - {0}
        return points, [*sorted(stops), len(points) - 1]


def detour_lengths(
    start: NDArray[np.float64], goals: NDArray[np.float64], centre: NDArray[np.float64], radius: float
) -> NDArray[np.float64]:
    """Lengths of the shortest ways from ``start`` to each of ``goals`` around a disk.

    The estimate of a transit's length that the planner uses: the slider is taken as the
    disk of ``radius`` about ``centre``, ends inside it as on its rim.

    Parameters
    ----------
    start : ndarray, shape (2,)
    goals : ndarray, shape (m, 2)
    centre : ndarray, shape (2,)
    radius : float

    Returns
    -------
    ndarray, shape (m,)
    """
    a = start - centre
    b = goals - centre
    ra = max(float(np.hypot(*a)), radius)
    rb = np.maximum(np.hypot(b[:, 0], b[:, 1]), radius)
    straight = np.hypot(*(goals - start).T)
    seg = goals - start
    t = np.clip(-(seg @ a) / np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-12), 0.0, 1.0)
    closest = np.hypot(*(a + t[:, None] * seg).T)
    between = np.arccos(np.clip((b @ a) / np.maximum(rb * ra, 1e-12), -1.0, 1.0))
    around = (
        np.sqrt(ra**2 - radius**2)
        + np.sqrt(rb**2 - radius**2)
        + radius * np.maximum(between - math.acos(radius / ra) - np.arccos(radius / rb), 0.0)
    )
    return np.where(closest >= radius, straight, np.maximum(around, straight))
