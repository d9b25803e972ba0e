"""Pose-to-pose plans over the T's faces: a beam search over chains of pushes.

A plan is a chain of pushes, each a face, a contact offset and the centre's travel, joined
by transits. Its time is the transits' (length over the transit speed, plus a fixed time to
settle onto the face) and the pushes' (the pusher's path over the push speed). The search
grows chains from the observed pose, push by push, and keeps the ``beam_width`` chains of
least time plus an estimate of the time still to go, ``E / progress_speed`` and one more
transit while ``E`` exceeds the tolerance; ``E`` is the pose error, its angle weighted by
``beta`` (so one degree weighs about a pixel, as it does in the coverage). Every push keeps
the T inside the walls and the pusher inside the action space. The first push of the best
chain is what runs; the next plan starts from the pose it leaves.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..outline import Outline
from .pushes import Contacts, arc_poses, body_to_world, wrap
from .transit import detour_lengths

__all__ = ["Push", "PushPlan", "PushPlanner", "PlannerSettings", "pose_error"]


@dataclass(frozen=True)
class PlannerSettings:
    """The planner's fixed parameters (pixels and seconds)."""

    push_speed: float = 60.0
    transit_speed: float = 250.0
    settle_time: float = 0.6
    finish_time: float = 2.5
    progress_speed: float = 10.0
    tolerance: float = 0.5
    contact_margin: float = 3.0
    wall_margin: float = 2.0
    offsets_per_face: int = 5
    beam_width: int = 12
    depth: int = 3
    travels: tuple[float, float, int] = (0.3, 400.0, 48)
    children_per_contact: int = 6


def pose_error(pose: NDArray[np.float64], goal: NDArray[np.float64], beta: float) -> NDArray[np.float64]:
    """``sqrt(dx^2 + dy^2 + (beta dtheta)^2)`` [px], the angle wrapped; shape ``pose.shape[:-1]``."""
    d = np.asarray(pose) - goal
    return np.asarray(np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + (beta * wrap(d[..., 2])) ** 2))


@dataclass(frozen=True)
class Push:
    """One push of a plan.

    Attributes
    ----------
    face : int
        The face's index in the outline.
    offset : float
        The contact offset ``c`` [px].
    travel : float
        The centre's travel ``s`` [px].
    start, end : ndarray, shape (3,)
        The centre's pose before and after [px, px, rad].
    time : float
        The planned time of the push and the transit before it [s].
    """

    face: int
    offset: float
    travel: float
    start: NDArray[np.float64]
    end: NDArray[np.float64]
    time: float

    def to_dict(self) -> dict[str, object]:
        return {
            "face": self.face,
            "offset": self.offset,
            "travel": self.travel,
            "start": self.start.tolist(),
            "end": self.end.tolist(),
            "time": self.time,
        }


@dataclass(frozen=True)
class PushPlan:
    """A chain of pushes from the observed pose; empty when the pose is within tolerance."""

    pushes: tuple[Push, ...]
    error: float
    final_error: float
    time: float


@dataclass
class _Node:
    pose: NDArray[np.float64]
    pusher: NDArray[np.float64]
    time: float
    pushes: tuple[Push, ...] = field(default_factory=tuple)
    last: int = -1


class PushPlanner:
    """Plans chains of pushes for one slider among walls.

    Parameters
    ----------
    outline : Outline
        The slider, with the centre of its limit surface.
    beta : float
        The limit surface's ``beta`` [px].
    radius : float
        The pusher's radius [px].
    walls : tuple of float
        ``(x_min, y_min, x_max, y_max)`` the outline stays in [px].
    reach : tuple of float
        ``(x_min, y_min, x_max, y_max)`` the pusher's centre stays in [px].
    settings : PlannerSettings
    """

    def __init__(
        self,
        outline: Outline,
        beta: float,
        radius: float,
        walls: tuple[float, float, float, float],
        reach: tuple[float, float, float, float],
        settings: PlannerSettings | None = None,
    ) -> None:
        self.settings = settings or PlannerSettings()
        st = self.settings
        self.beta = beta
        self.contacts = Contacts.on_faces(outline.faces(radius), st.offsets_per_face, st.contact_margin, radius, beta)
        self.speed_ratio = self.contacts.pusher_speed_ratio()
        self.vertices = outline.vertices - outline.center
        self.radius_of_gyration = float(np.mean(np.hypot(*self.vertices.T))) + radius
        m = st.wall_margin
        self.walls = (walls[0] + m, walls[1] + m, walls[2] - m, walls[3] - m)
        self.reach = reach
        lo, hi, k = st.travels
        self.travels = np.geomspace(lo, hi, k)

    @staticmethod
    def _outside(points: NDArray[np.float64], box: tuple[float, float, float, float]) -> NDArray[np.float64]:
        """How far [px] the farthest of ``points`` (..., k, 2) lies outside ``box``: shape (...)."""
        x0, y0, x1, y1 = box
        over = np.maximum.reduce(
            [x0 - points[..., 0], points[..., 0] - x1, y0 - points[..., 1], points[..., 1] - y1, np.zeros(points.shape[:-1])]
        )
        return np.asarray(over.max(axis=-1))

    def _expand(self, node: _Node, goal: NDArray[np.float64]) -> list[_Node]:
        st, ct = self.settings, self.contacts
        s = self.travels
        poses = arc_poses(node.pose, ct.normal[:, None, :], ct.curvature[:, None], s[None, :])  # (m, k, 3)
        corners = body_to_world(poses[:, :, None, :], self.vertices[None, None, :, :])
        pusher = body_to_world(poses, np.broadcast_to(ct.pusher[:, None, :], poses.shape[:-1] + (2,)))
        # A start against a wall (the block can start pressed into it) may not get worse.
        now = body_to_world(node.pose, self.vertices)
        ok = (self._outside(corners, self.walls) <= self._outside(now, self.walls) + 1e-6) & (
            self._outside(pusher[..., None, :], self.reach) <= 0.0
        )
        ok = np.cumprod(ok, axis=1).astype(bool)
        start = body_to_world(node.pose, ct.pusher)
        transit = st.settle_time + detour_lengths(
            node.pusher, start, node.pose[:2], self.radius_of_gyration
        ) / st.transit_speed
        push_time = s[None, :] * self.speed_ratio[:, None] / st.push_speed
        time = node.time + transit[:, None] + push_time
        error = pose_error(poses, goal, self.beta)
        score = time + self._to_go(error)
        score = np.where(ok, score, np.inf)
        score[ct.face == node.last, :] = np.inf
        children = []
        stride = max(len(s) // st.children_per_contact, 1)
        for j in range(len(ct)):
            picks = {int(np.argmin(score[j]))} | set(range(stride - 1, len(s), stride))
            for i in sorted(picks):
                if not np.isfinite(score[j, i]):
                    continue
                push = Push(
                    face=int(ct.face[j]),
                    offset=float(ct.offset[j]),
                    travel=float(s[i]),
                    start=node.pose,
                    end=poses[j, i],
                    time=float(transit[j] + push_time[j, i]),
                )
                children.append(
                    _Node(poses[j, i], pusher[j, i], float(time[j, i]), (*node.pushes, push), int(ct.face[j]))
                )
        return children

    def _to_go(self, error: NDArray[np.float64]) -> NDArray[np.float64]:
        st = self.settings
        return np.asarray(error / st.progress_speed + np.where(error > st.tolerance, st.finish_time, 0.0))

    def plan(self, pose: NDArray[np.float64], pusher: NDArray[np.float64], goal: NDArray[np.float64]) -> PushPlan:
        """The best chain of pushes from the centre's ``pose`` to ``goal``.

        Parameters
        ----------
        pose, goal : ndarray, shape (3,)
            Centre poses [px, px, rad].
        pusher : ndarray, shape (2,)
            The pusher's centre now [px].
        """
        st = self.settings
        root = _Node(np.asarray(pose, float), np.asarray(pusher, float), 0.0)
        e0 = float(pose_error(root.pose, goal, self.beta))
        if e0 <= st.tolerance:
            return PushPlan((), e0, e0, 0.0)
        best, best_score = root, np.inf
        beam = [root]
        for _ in range(st.depth):
            children = [c for node in beam for c in self._expand(node, goal)]
            if not children:
                break
            errors = pose_error(np.array([c.pose for c in children]), goal, self.beta)
            scores = np.array([c.time for c in children]) + self._to_go(errors)
            order = np.argsort(scores, kind="stable")
            if scores[order[0]] < best_score:
                best, best_score = children[int(order[0])], float(scores[order[0]])
            beam = []
            taken: set[tuple[int, float]] = set()
            for i in order:
                key = (children[int(i)].pushes[-1].face, children[int(i)].pushes[-1].offset)
                if key not in taken:
                    taken.add(key)
                    beam.append(children[int(i)])
                if len(beam) == st.beam_width:
                    break
        final = float(pose_error(best.pose, goal, self.beta))
        return PushPlan(best.pushes, e0, final, best.time)
