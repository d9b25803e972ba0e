"""Recovery of a lost contact: a pusher transit around the resting slider back to its face.

When the pusher has left the pushed face, the slider rests (quasi-static: friction holds
it). :func:`plan_transit` finds the shortest collision-free way for the pusher's disk from
where it is to an approach point in front of the face: a visibility graph over the
vertices of the slider and the obstacles, each grown by the pusher's radius and a gap
(shapely), searched by Dijkstra (scipy). The last leg runs along the face's normal into
contact. :class:`TransitFollower` drives the unicycle along it: it turns on the spot
towards the next waypoint, drives there with its heading corrected on the way, and at the
approach point turns to the slider's heading and pushes forward slowly until the contact
is measured.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from numpy.typing import NDArray
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from ..limits import Limits
from ..model import SliderPusher, wrap_angle

__all__ = ["Transit", "TransitFollower", "plan_transit", "slider_polygon"]


def slider_polygon(model: SliderPusher, slider_pose: npt.ArrayLike) -> shapely.Polygon:
    """The slider's rectangle in the world at ``(x_s, y_s, theta_s)``."""
    x, y, theta = (float(v) for v in np.asarray(slider_pose, dtype=np.float64)[:3])
    return shapely.Polygon(model.outline_at(x, y, theta))


def _to_world(slider_pose: NDArray[np.float64], body: NDArray[np.float64]) -> NDArray[np.float64]:
    ct, st = math.cos(slider_pose[2]), math.sin(slider_pose[2])
    return slider_pose[:2] + np.array([ct * body[0] - st * body[1], st * body[0] + ct * body[1]])


@dataclass(frozen=True, eq=False)
class Transit:
    """A pusher transit back into contact.

    Attributes
    ----------
    waypoints : ndarray, shape (n, 2)
        Pusher centre positions [m], from the current one to the approach point.
    contact : ndarray, shape (2,)
        The pusher centre in contact at the target offset [m].
    slider_pose : ndarray, shape (3,)
        The resting slider's pose the transit was planned for.
    c : float
        The target contact offset [m].
    heading : float
        The pusher's heading on the last leg and in contact [rad].
    length : float
        Length of the way to the approach point [m].
    size : float
        The slider's smaller side [m].
    """

    waypoints: NDArray[np.float64]
    contact: NDArray[np.float64]
    slider_pose: NDArray[np.float64]
    c: float
    heading: float
    length: float
    size: float


def plan_transit(
    model: SliderPusher,
    slider_pose: npt.ArrayLike,
    pusher_position: npt.ArrayLike,
    c: float,
    obstacles: Sequence[npt.ArrayLike] = (),
    gap: float | None = None,
    heading: float | None = None,
) -> Transit | None:
    """The shortest way for the pusher around the slider and the obstacles to the face.

    Parameters
    ----------
    model : SliderPusher
    slider_pose : array_like, shape (3,)
        The resting slider ``(x_s, y_s, theta_s)``.
    pusher_position : array_like, shape (2,)
        The pusher centre [m].
    c : float
        The contact offset to come back to [m], ``|c| <= a/2``.
    obstacles : sequence of array_like, shape (n_i, 2)
        Obstacle polygons [m].
    gap : float, optional
        Distance kept from the slider and the obstacles [m]; by default a tenth of the
        slider's smaller side.
    heading : float, optional
        The pusher's heading in contact [rad] (the plan's, to go on with), within a
        quarter turn of the slider's; by default the slider's (pushing along the normal).
        The last leg runs straight along it into the face.

    Returns
    -------
    Transit or None
        None where the approach point is blocked or no way reaches it.

    Examples
    --------
    >>> m = SliderPusher(1.0, 1.0, 0.2)
    >>> tr = plan_transit(m, [0.0, 0.0, 0.0], [0.0, 1.0], 0.0)  # from behind the slider
    >>> tr.waypoints.round(3).tolist()  # round a corner, to the approach point
    [[0.0, 1.0], [0.8, 0.8], [0.8, -0.8], [0.0, -0.8]]
    >>> tr.contact.round(3).tolist()
    [0.0, -0.7]
    >>> round(tr.heading, 6)
    0.0
    """
    pose = np.asarray(slider_pose, dtype=np.float64)
    start = np.asarray(pusher_position, dtype=np.float64)
    r = model.pusher_radius
    keep = 0.1 * min(model.width, model.length) if gap is None else float(gap)
    c = float(np.clip(c, -model.contact_limit, model.contact_limit))
    theta = float(pose[2]) if heading is None else float(heading)
    phi = float(np.clip(wrap_angle(theta - pose[2]), -1.2, 1.2))  # the approach's slant on the face
    theta = float(pose[2]) + phi
    contact = _to_world(pose, np.array([c, -model.alpha]))
    approach = contact - keep / math.cos(phi) * np.array([-math.sin(theta), math.cos(theta)])
    grown = [slider_polygon(model, pose).buffer(r + 0.999 * keep, join_style="mitre")]
    grown += [shapely.Polygon(p).buffer(r + keep, join_style="mitre") for p in obstacles]
    blocked = shapely.union_all(grown)
    if blocked.contains(shapely.Point(approach)):
        return None
    # vertices of the grown shapes, pushed out a little so that edges along them are free
    outer = shapely.union_all([g.buffer(1e-6 * (1.0 + keep), join_style="mitre") for g in grown])
    rings = [outer] if isinstance(outer, shapely.Polygon) else list(getattr(outer, "geoms", []))
    corners = [np.asarray(g.exterior.coords)[:-1] for g in rings if isinstance(g, shapely.Polygon)]
    nodes = np.vstack([start[None, :], approach[None, :], *corners])
    n = nodes.shape[0]
    i, j = np.triu_indices(n, k=1)
    segments = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
    # the pusher may start inside the grown slider (it has just left the face): its first
    # leg only has to stay clear of the obstacles and off the slider itself
    free = ~shapely.intersects(segments, blocked.buffer(-1e-9))
    from_start = i == 0
    if np.any(from_start):
        loose = shapely.union_all(
            [slider_polygon(model, pose).buffer(r), *[shapely.Polygon(p).buffer(r) for p in obstacles]]
        )
        free[from_start] = ~shapely.intersects(segments[from_start], loose.buffer(-1e-9))
    cost = np.hypot(*(nodes[j] - nodes[i]).T)
    graph = csr_array((cost[free], (i[free], j[free])), shape=(n, n))
    dist, pred = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None
    order = [1]
    while order[-1] != 0:
        order.append(int(pred[order[-1]]))
    waypoints = nodes[order[::-1]]
    return Transit(waypoints, contact, pose.copy(), c, theta, float(dist[1]), min(model.width, model.length))


@dataclass(eq=False)
class TransitFollower:
    """Drive the pusher along a :class:`Transit` and into contact.

    Parameters
    ----------
    transit : Transit
    limits : Limits
        The pusher's limits; the transit runs at ``speed_share`` of the speed limit.
    speed_share : float
        Share of the speed limit used on the way.
    touch_speed : float
        Speed of the last leg into contact [m/s]; by default a tenth of the speed limit,
        or of the slider's smaller side per second where that is slower.
    """

    transit: Transit
    limits: Limits
    speed_share: float = 0.5
    touch_speed: float | None = None

    def __post_init__(self) -> None:
        self.index = 1  # the waypoint driven to
        self.touching = False
        given = self.touch_speed
        self.touch = 0.1 * min(self.limits.max_speed, self.transit.size) if given is None else float(given)

    def duration(self) -> float:
        """The time the transit should take [s]: its length at the transit speed, and its
        turns on the spot (at most a half turn at each waypoint and at the face)."""
        lim, tr = self.limits, self.transit
        turns = (tr.waypoints.shape[0] + 1) * math.pi / lim.max_turn_rate
        touch = float(np.hypot(*(tr.contact - tr.waypoints[-1]))) / self.touch
        return tr.length / (self.speed_share * lim.max_speed) + turns + touch

    def command(self, pusher_pose: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """``(v_p, omega_p)`` towards the next waypoint, or into contact at the end."""
        lim, tr = self.limits, self.transit
        turn_gain = min(4.0, 0.7 / dt)
        if self.index >= tr.waypoints.shape[0]:
            self.touching = True
        if self.touching:  # turn to the contact heading, then move into the face
            err = float(wrap_angle(tr.heading - pusher_pose[2]))
            omega = float(np.clip(turn_gain * err, -lim.max_turn_rate, lim.max_turn_rate))
            speed = self.touch if abs(err) < 0.02 else 0.0
            return np.array([speed, omega])
        target = tr.waypoints[self.index]
        gap = target - pusher_pose[:2]
        dist = float(np.hypot(*gap))
        tol = 0.02 * max(float(np.hypot(*(tr.contact - tr.waypoints[-1]))), 1e-3)
        if dist <= max(tol, lim.max_speed * self.speed_share * dt):
            self.index += 1
            return self.command(pusher_pose, dt)
        bearing = math.atan2(-gap[0], gap[1])  # headings are angles of the body y-axis
        err = float(wrap_angle(bearing - pusher_pose[2]))
        omega = float(np.clip(turn_gain * err, -lim.max_turn_rate, lim.max_turn_rate))
        if abs(err) > 0.3:  # turn on the spot first
            return np.array([0.0, omega])
        speed = min(self.speed_share * lim.max_speed, dist / dt) * math.cos(err)
        return np.array([speed, omega])
