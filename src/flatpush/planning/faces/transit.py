"""Pusher transits between faces: a collision-free polyline, timed for minimum time.

A transit moves the pusher around a resting slider from one face to the next. Its path is
the shortest collision-free polyline of :func:`plan_transit`
(a visibility graph around the slider and the obstacles, each grown by the pusher's radius
and a gap), followed by the approach leg along the pusher's heading into contact.

A unicycle cannot follow a polyline's corner without stopping, so the time-optimal motion
along it stops at every corner: it turns on the spot to the next leg's heading (driving
the leg forwards or backwards, whichever needs the smaller turn; the approach leg is driven
forwards), then drives the leg from rest to rest. Each turn and each leg is a rest-to-rest
motion of one coordinate under a rate bound and an optional acceleration bound, whose
minimum time is a bang-coast-bang (or bang-bang) profile.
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

from ...limits import Limits
from ...model import SliderPusher, wrap_angle

__all__ = [
    "Move",
    "Transit",
    "TransitMotion",
    "plan_transit",
    "rest_to_rest",
    "slider_polygon",
    "transit_gap",
    "transit_motion",
]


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
    c = float(np.clip(c, *model.contact_range))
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


def transit_gap(clearance: float, smaller_side: float) -> float:
    """The distance [m] a transit keeps from the slider and the obstacles: one and a half
    times the clearance, and at least a twentieth of the slider's smaller side."""
    return max(1.5 * clearance, 0.05 * smaller_side)


def rest_to_rest(distance: float, max_rate: float, max_accel: float | None) -> float:
    """The least time [s] to move one coordinate by ``distance`` from rest to rest.

    Examples
    --------
    >>> rest_to_rest(2.0, 1.0, None), rest_to_rest(2.0, 1.0, 1.0), rest_to_rest(0.25, 1.0, 1.0)
    (2.0, 3.0, 1.0)
    """
    d = abs(float(distance))
    if max_accel is None:
        return d / max_rate
    if d >= max_rate * max_rate / max_accel:
        return d / max_rate + max_rate / max_accel
    return 2.0 * math.sqrt(d / max_accel)


def _profile(
    t: NDArray[np.float64], distance: float, duration: float, max_rate: float, max_accel: float | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Share of ``distance`` covered and the rate at times ``t`` in [0, duration] of the
    minimum-time rest-to-rest profile."""
    sign, d = math.copysign(1.0, distance), abs(distance)
    if duration <= 0.0 or d == 0.0:
        return np.zeros_like(t), np.zeros_like(t)
    if max_accel is None:
        rate = np.full_like(t, d / duration)
        return sign * rate * t, sign * rate
    peak = min(max_rate, math.sqrt(d * max_accel))
    ramp = peak / max_accel
    up, down = np.minimum(t, ramp), np.clip(t - (duration - ramp), 0.0, None)
    pos = 0.5 * max_accel * up**2 + peak * (np.clip(t, ramp, duration - ramp) - ramp)
    pos = pos + peak * down - 0.5 * max_accel * down**2
    rate = np.where(t < ramp, max_accel * t, np.where(t > duration - ramp, max_accel * (duration - t), peak))
    return sign * np.minimum(pos, d), sign * rate


@dataclass(frozen=True)
class Move:
    """One rest-to-rest phase of a transit: a turn on the spot or a straight drive.

    Attributes
    ----------
    kind : {'turn', 'drive'}
    start : ndarray, shape (3,)
        The pusher's ``(x, y, theta)`` at the phase's start [m, m, rad].
    amount : float
        The turn [rad] or the signed distance along the heading [m] (negative backwards).
    duration : float
        [s].
    """

    kind: str
    start: NDArray[np.float64]
    amount: float
    duration: float


@dataclass(frozen=True, eq=False)
class TransitMotion:
    """A timed pusher transit.

    Attributes
    ----------
    waypoints : ndarray, shape (n, 2)
        The pusher's centre at every corner [m], from the start to the contact point.
    moves : tuple of Move
    limits : Limits
    slider_pose : ndarray, shape (3,)
        The resting slider's ``(x_s, y_s, theta_s)``.
    start : ndarray, shape (3,)
        The pusher's ``(x_p, y_p, theta_p)`` where the transit starts.
    """

    waypoints: NDArray[np.float64]
    moves: tuple[Move, ...]
    limits: Limits
    slider_pose: NDArray[np.float64]
    start: NDArray[np.float64]

    @property
    def T(self) -> float:
        """Duration [s]."""
        return float(sum(m.duration for m in self.moves))

    @property
    def length(self) -> float:
        """Length of the pusher's path [m]."""
        return float(np.sum(np.hypot(*np.diff(self.waypoints, axis=0).T)))

    def sample(self, t: npt.ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The pusher's ``(x_p, y_p, theta_p)`` and ``(v_p, omega_p)`` at times ``t`` [s]
        in ``[0, T]``, shapes (m, 3) and (m, 2)."""
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
        pose = np.zeros((tt.size, 3))
        rates = np.zeros((tt.size, 2))
        t0 = 0.0
        lim = self.limits
        pose[:] = self.start  # where no move has begun, and throughout a transit without moves
        for move in self.moves:
            inside = (tt >= t0) & (tt <= t0 + move.duration) if move.duration > 0 else tt == t0
            local = tt[inside] - t0
            if move.kind == "turn":
                done, rate = _profile(
                    local, move.amount, move.duration, lim.max_turn_rate, lim.max_angular_accel
                )
                pose[inside] = move.start + np.column_stack([0 * done, 0 * done, done])
                rates[inside, 1] = rate
            else:
                done, rate = _profile(local, move.amount, move.duration, lim.max_speed, lim.max_accel)
                th = move.start[2]
                step = np.column_stack([-math.sin(th) * done, math.cos(th) * done, 0 * done])
                pose[inside] = move.start + step
                rates[inside, 0] = rate
            after = tt > t0 + move.duration
            end = _end_of(move)
            pose[after] = end
            rates[after] = 0.0
            t0 += move.duration
        return pose, rates


def _end_of(move: Move) -> NDArray[np.float64]:
    x, y, th = move.start
    if move.kind == "turn":
        return np.array([x, y, th + move.amount])
    return np.array([x - math.sin(th) * move.amount, y + math.cos(th) * move.amount, th])


def _moves(
    waypoints: NDArray[np.float64], heading: float, final_heading: float, limits: Limits
) -> tuple[Move, ...]:
    """Turn and drive phases along ``waypoints`` from ``heading``; the last leg forwards,
    then a turn on the spot to ``final_heading``."""
    moves: list[Move] = []
    pose = np.array([*waypoints[0], heading])

    def turn(to: float) -> None:
        nonlocal pose
        amount = float(wrap_angle(to - pose[2]))
        if abs(amount) > 1e-12:
            move = Move(
                "turn",
                pose.copy(),
                amount,
                rest_to_rest(amount, limits.max_turn_rate, limits.max_angular_accel),
            )
            moves.append(move)
            pose = _end_of(move)

    legs = np.diff(waypoints, axis=0)
    for i, (dx, dy) in enumerate(legs):
        dist = math.hypot(dx, dy)
        if dist <= 1e-12:
            continue
        forward = math.atan2(-dx, dy)
        last = i == len(legs) - 1
        backward_better = abs(float(wrap_angle(forward + math.pi - pose[2]))) < abs(
            float(wrap_angle(forward - pose[2]))
        )
        sign = -1.0 if (backward_better and not last) else 1.0
        turn(forward if sign > 0 else forward + math.pi)
        move = Move("drive", pose.copy(), sign * dist, rest_to_rest(dist, limits.max_speed, limits.max_accel))
        moves.append(move)
        pose = _end_of(move)
        pose[:2] = waypoints[i + 1]  # no drift from rounding
    turn(final_heading)
    return tuple(moves)


def transit_motion(
    model: SliderPusher,
    slider_pose: npt.ArrayLike,
    pusher_pose: npt.ArrayLike,
    c: float,
    contact_heading: float,
    limits: Limits,
    obstacles: Sequence[npt.ArrayLike] = (),
    gap: float | None = None,
) -> TransitMotion | None:
    """The time-optimal transit of the pusher along the shortest way into contact.

    Parameters
    ----------
    model : SliderPusher
        The model of the face to reach, in its frame (:meth:`ConvexPolygon.pushed_on`).
    slider_pose : array_like, shape (3,)
        The resting slider, heading in the face frame [m, m, rad].
    pusher_pose : array_like, shape (3,)
        The pusher's ``(x_p, y_p, theta_p)`` where the transit starts.
    c : float
        The contact offset to reach [m].
    contact_heading : float
        The pusher's heading in contact, as the next push starts [rad].
    limits : Limits
    obstacles : sequence of array_like, shape (n_i, 2)
    gap : float, optional
        Distance kept from the slider and the obstacles [m]
        (:func:`plan_transit`).

    Returns
    -------
    TransitMotion or None
        None where no collision-free way reaches the face.
    """
    start = np.asarray(pusher_pose, dtype=np.float64)
    way = plan_transit(model, slider_pose, start[:2], c, obstacles, gap=gap, heading=contact_heading)
    if way is None:
        return None
    points = np.vstack([way.waypoints, way.contact[None, :]])
    keep = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-12])
    points = points[keep]
    moves = _moves(points, float(start[2]), float(contact_heading), limits)
    return TransitMotion(
        points, moves, limits, np.asarray(slider_pose, dtype=np.float64).copy(), start.copy()
    )
