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
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..limits import Limits
from ..model import wrap_angle
from ..planning.faces.transit import Transit, plan_transit, slider_polygon

__all__ = ["Transit", "TransitFollower", "plan_transit", "slider_polygon"]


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
