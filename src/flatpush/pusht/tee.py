"""The Push-T environment as shipped (``gym-pusht`` 0.1.8), mapped to the model.

Units are the environment's pixels and seconds. The block's body frame is the
environment's: its origin is the middle of the bar's outer edge, and the observation gives
that origin's position and the block's angle. The limit surface's centre is the block's
centre of gravity, ``(0, 45)`` in that frame, not the area centroid; with mass 1 and moment
3000 px^2 about it, ``beta = sqrt(3000)``. The contact is frictionless and the block moves
only while it is pushed (the space's damping is 0), which is the model's quasi-static,
frictionless contact.

The agent is a kinematic disk driven towards the action by a PD law over 10 substeps of
0.01 s per step; walls of radius 2 at x, y = 5 and 506 stop the block but not the agent.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
from numpy.typing import NDArray
from shapely.affinity import affine_transform
from shapely.geometry import Polygon

from ..outline import Outline, outline_from_parts
from .pushes import body_to_world

__all__ = [
    "ACTION_BOX",
    "AGENT_RADIUS",
    "BETA",
    "CENTER",
    "GOAL",
    "MAX_STEPS",
    "PARTS",
    "SUCCESS_COVERAGE",
    "WALL_BOX",
    "center_pose",
    "coverage",
    "origin_pose",
    "tee_outline",
    "world_polygon",
]

#: The bar and the stem [px], in the block's body frame.
PARTS = (
    ((-60.0, 0.0), (60.0, 0.0), (60.0, 30.0), (-60.0, 30.0)),
    ((-15.0, 30.0), (15.0, 30.0), (15.0, 120.0), (-15.0, 120.0)),
)
#: The centre of gravity [px] in the body frame: the centre of the limit surface.
CENTER = (0.0, 45.0)
#: ``sqrt(moment / mass)`` [px].
BETA = math.sqrt(3000.0)
#: The agent's radius [px].
AGENT_RADIUS = 15.0
#: The goal pose of the body origin (x [px], y [px], angle [rad]).
GOAL = (256.0, 256.0, math.pi / 4.0)
#: Success: the share of the goal T's area that the block covers must exceed this.
SUCCESS_COVERAGE = 0.95
#: The environment ends an episode after this many steps.
MAX_STEPS = 300
#: The action space: the agent's targets [px] (x_min, y_min, x_max, y_max).
ACTION_BOX = (0.0, 0.0, 512.0, 512.0)
#: The region the block's outline stays in [px]: the walls' inner faces (x_min, y_min, x_max, y_max).
WALL_BOX = (7.0, 7.0, 504.0, 504.0)


@cache
def tee_outline() -> Outline:
    """The T as an :class:`~flatpush.outline.Outline`, centred at its centre of gravity."""
    return outline_from_parts([list(p) for p in PARTS], center=CENTER)


def _moved(pose: NDArray[np.float64], by: tuple[float, float]) -> NDArray[np.float64]:
    """The pose of the body point ``by`` (in the body frame) of a body at ``pose``."""
    q = np.asarray(pose, dtype=np.float64)
    return np.concatenate([body_to_world(q, np.array(by)), q[..., 2:3]], axis=-1)


def center_pose(origin: NDArray[np.float64]) -> NDArray[np.float64]:
    """The centre's pose ``(x, y, theta)`` from the body origin's, shape (..., 3)."""
    return _moved(origin, CENTER)


def origin_pose(center: NDArray[np.float64]) -> NDArray[np.float64]:
    """The body origin's pose from the centre's, shape (..., 3): the inverse of :func:`center_pose`."""
    return _moved(center, (-CENTER[0], -CENTER[1]))


def world_polygon(origin: NDArray[np.float64]) -> Polygon:
    """The block's outline in the world at the body origin's pose ``(x, y, theta)``."""
    x, y, th = (float(v) for v in origin)
    c, s = math.cos(th), math.sin(th)
    return affine_transform(tee_outline().polygon, [c, -s, s, c, x, y])


@cache
def _goal_polygon() -> Polygon:
    return world_polygon(np.array(GOAL))


def coverage(origin: NDArray[np.float64]) -> float:
    """The share of the goal T's area covered by the block at the body origin's pose."""
    goal = _goal_polygon()
    return float(goal.intersection(world_polygon(origin)).area / goal.area)
