"""Pose-to-pose plans over the T's faces: a beam search over chains of pushes.

A plan is a chain of pushes, each a face, a contact offset and the centre's travel, joined
by transits. Its time is the transits' (an estimate of their length over the transit speed,
plus a time to settle onto the face) and the pushes' (the pusher's path over the push
speed). The search grows chains from the observed pose, push by push, and keeps the
``beam_width`` chains, on different contacts, of least time plus an estimate of the time
still to go from the pose error ``E``: ``E / progress_speed`` and the time of the last
corrections. ``E`` weighs the angle by ``beta``, so one degree weighs about a pixel, as it
does in the coverage. Every push keeps the T inside the walls and the pusher's start inside
the action space.

The chain ends where one of the last pushes into the goal (:meth:`PushPlanner.finals`)
starts, and that push completes the plan, so the goal is reached from a fixed distance.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..model import wrap_angle
from ..outline import Outline
from .pushes import Contacts, arc_poses, body_to_world
from .transit import detour_lengths

__all__ = ["PlannerSettings", "Push", "PushPlan", "PushPlanner", "pose_error"]


@dataclass(frozen=True)
class PlannerSettings:
    """The planner's fixed parameters (pixels and seconds).

    Attributes
    ----------
    push_speed, transit_speed : float
        The pusher's speed while pushing and in transit [px/s].
    settle_time : float
        A transit's time besides its length: the stops and the approach [s].
    progress_speed : float
        The pose error removed per second in the estimate of the time still to go [px/s].
    finish_time, finish_error : float
        The time [s] that the last corrections take, counted in full from a pose error of
        ``finish_error`` [px] up and in proportion below.
    tolerance : float
        The pose error [px] at which a plan's chain is done.
    contact_margin : float
        Kept inside each face's contact range [px].
    wall_margin : float
        Kept between the outline and the walls [px].
    offsets_per_face : int
        Contact offsets spread over each face's range (and 0 where it lies inside).
    beam_width, depth : int
        Chains kept per push, and pushes per chain.
    travels : tuple
        ``(smallest, largest, count)``: the geometric grid of the centre's travel [px].
    children_per_contact : int
        Travels of the grid each contact's push is continued from.
    refine_points : int
        Travels between the grid's neighbours of each contact's best.
    final_travel, final_offset : float
        The last push into the goal: its travel [px], on a contact within this offset [px].
    near_goal : float
        Within this pose error [px] of the goal a chain ends at the goal itself.
    """

    push_speed: float = 60.0
    transit_speed: float = 250.0
    settle_time: float = 0.6
    progress_speed: float = 10.0
    finish_time: float = 2.5
    finish_error: float = 2.0
    tolerance: float = 0.5
    contact_margin: float = 8.0
    wall_margin: float = 2.0
    offsets_per_face: int = 5
    beam_width: int = 12
    depth: int = 3
    travels: tuple[float, float, int] = (0.3, 400.0, 48)
    children_per_contact: int = 6
    refine_points: int = 12
    final_travel: float = 8.0
    final_offset: float = 15.0
    near_goal: float = 4.0


def pose_error(pose: NDArray[np.float64], goal: NDArray[np.float64], beta: float) -> NDArray[np.float64]:
    """``sqrt(dx^2 + dy^2 + (beta dtheta)^2)`` [px], the angle wrapped; shape ``pose.shape[:-1]``."""
    d = np.asarray(pose) - goal
    return np.asarray(np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + (beta * wrap_angle(d[..., 2])) ** 2))


@dataclass(frozen=True)
class Push:
    """One push of a plan.

    Attributes
    ----------
    contact : int
        The row of the planner's :attr:`PushPlanner.contacts`.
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
    final : bool
        Whether it is the plan's last push into the goal.
    """

    contact: int
    face: int
    offset: float
    travel: float
    start: NDArray[np.float64]
    end: NDArray[np.float64]
    time: float
    final: bool = False

    def to_dict(self) -> dict[str, object]:
        """The push as JSON-ready values (a segment of ``episode.json``)."""
        return {
            "face": self.face,
            "offset": self.offset,
            "travel": self.travel,
            "start": self.start.tolist(),
            "end": self.end.tolist(),
            "time": self.time,
            "final": self.final,
        }


@dataclass(frozen=True)
class PushPlan:
    """A chain of pushes from the observed pose; empty when the pose is within tolerance."""

    pushes: tuple[Push, ...]
    error: float
    final_error: float
    time: float


@dataclass(frozen=True)
class _Evaluated:
    """Pushes of every contact for travels ``travel`` (m, k): poses, times and scores."""

    travel: NDArray[np.float64]
    poses: NDArray[np.float64]
    pusher: NDArray[np.float64]
    push_time: NDArray[np.float64]
    score: NDArray[np.float64]


@dataclass
class _Node:
    pose: NDArray[np.float64]
    pusher: NDArray[np.float64]
    time: float
    pushes: tuple[Push, ...] = field(default_factory=tuple)


@dataclass(frozen=True)
class _Start:
    """What every push from one node shares: the transit to each contact, and which are open."""

    transit: NDArray[np.float64]
    open: NDArray[np.bool_]
    wall_now: float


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
        self.contacts = Contacts.on_faces(
            outline.contact_faces(radius), st.offsets_per_face, st.contact_margin, radius, beta
        )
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
            [
                x0 - points[..., 0],
                points[..., 0] - x1,
                y0 - points[..., 1],
                points[..., 1] - y1,
                np.zeros(points.shape[:-1]),
            ]
        )
        return np.asarray(over.max(axis=-1))

    def _start(self, node: _Node, banned: frozenset[int]) -> _Start:
        st, ct = self.settings, self.contacts
        start = body_to_world(node.pose, ct.pusher)
        transit = st.settle_time + (
            detour_lengths(node.pusher, start, node.pose[:2], self.radius_of_gyration) / st.transit_speed
        )
        shut = np.zeros(len(ct), dtype=bool)
        if node.pushes:
            shut |= ct.face == node.pushes[-1].face  # a second push on that face continues the first
        else:
            shut[sorted(banned)] = True
        # A start against a wall (the block can start pressed into it) may not get worse.
        wall_now = float(self._outside(body_to_world(node.pose, self.vertices), self.walls))
        return _Start(transit, ~shut, wall_now)

    def _evaluate(
        self, node: _Node, start: _Start, s: NDArray[np.float64], goals: NDArray[np.float64]
    ) -> _Evaluated:
        """Every contact pushed from ``node`` for the travels ``s`` (m, k), sorted along k."""
        st, ct = self.settings, self.contacts
        poses = arc_poses(node.pose, ct.normal[:, None, :], ct.curvature[:, None], s)  # (m, k, 3)
        corners = body_to_world(poses[:, :, None, :], self.vertices[None, None, :, :])
        pusher = body_to_world(poses, np.broadcast_to(ct.pusher[:, None, :], (*poses.shape[:-1], 2)))
        ok = (self._outside(corners, self.walls) <= start.wall_now + 1e-6) & (
            self._outside(pusher[..., None, :], self.reach) <= 0.0
        )
        ok = np.cumprod(ok, axis=1).astype(bool) & start.open[:, None]
        push_time = s * self.speed_ratio[:, None] / st.push_speed
        time = node.time + start.transit[:, None] + push_time
        errors = pose_error(poses[:, :, None, :], goals, self.beta)  # (m, k, g)
        score = np.where(ok, time + self._to_go(errors.min(axis=-1)), np.inf)
        return _Evaluated(s, poses, pusher, push_time, score)

    def _expand(self, node: _Node, goals: NDArray[np.float64], banned: frozenset[int]) -> list[_Node]:
        st, ct = self.settings, self.contacts
        m, k = len(ct), len(self.travels)
        start = self._start(node, banned)
        coarse = self._evaluate(node, start, np.broadcast_to(self.travels, (m, k)), goals)
        # The best travel of each contact, refined between its neighbours on the grid.
        best = np.argmin(coarse.score, axis=1)
        lo = self.travels[np.maximum(best - 1, 0)]
        hi = self.travels[np.minimum(best + 1, k - 1)]
        fine = self._evaluate(
            node, start, lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, st.refine_points), goals
        )
        stride = max(k // st.children_per_contact, 1)
        children = []
        for j in range(m):
            picks = [(coarse, i) for i in range(stride - 1, k, stride)]
            if np.isfinite(coarse.score[j, best[j]]) and np.isfinite(coarse.score[j, max(best[j] - 1, 0)]):
                picks.append((fine, int(np.argmin(fine.score[j]))))
            else:
                picks.append((coarse, int(best[j])))
            for ev, i in picks:
                if np.isfinite(ev.score[j, i]):
                    children.append(self._child(node, start, ev, j, i))
        return children

    def _child(self, node: _Node, start: _Start, ev: _Evaluated, j: int, i: int) -> _Node:
        ct = self.contacts
        push = Push(
            contact=j,
            face=int(ct.face[j]),
            offset=float(ct.offset[j]),
            travel=float(ev.travel[j, i]),
            start=node.pose,
            end=ev.poses[j, i],
            time=float(start.transit[j] + ev.push_time[j, i]),
        )
        return _Node(ev.poses[j, i], ev.pusher[j, i], node.time + push.time, (*node.pushes, push))

    def _to_go(self, error: NDArray[np.float64]) -> NDArray[np.float64]:
        """The estimate of the time still to go from a pose error [px]."""
        st = self.settings
        return np.asarray(
            error / st.progress_speed + st.finish_time * np.minimum(error / st.finish_error, 1.0)
        )

    def finals(self, goal: NDArray[np.float64]) -> list[Push]:
        """The final pushes into ``goal``: nearly straight pushes of ``final_travel``.

        The chain of a plan ends where one of them starts, so the last push reaches the goal
        from ``final_travel`` away, and the step that reaches the goal's neighbourhood lands
        on the goal itself.
        """
        st, ct = self.settings, self.contacts
        rows = np.flatnonzero(np.abs(ct.offset) <= st.final_offset)
        back = arc_poses(goal, ct.normal[rows], ct.curvature[rows], np.full(len(rows), -st.final_travel))
        speed = self.speed_ratio[rows] * st.final_travel / st.push_speed
        return [
            Push(
                int(j),
                int(ct.face[j]),
                float(ct.offset[j]),
                st.final_travel,
                back[i],
                np.asarray(goal, float),
                float(speed[i]),
                True,
            )
            for i, j in enumerate(rows)
        ]

    def plan(
        self,
        pose: NDArray[np.float64],
        pusher: NDArray[np.float64],
        goal: NDArray[np.float64],
        staged: bool = True,
        banned: frozenset[int] = frozenset(),
    ) -> PushPlan:
        """The best chain of pushes from the centre's ``pose`` to ``goal``.

        When ``staged``, the chain ends at the start of one of :meth:`finals`, whose push
        completes it, unless the pose is within ``near_goal`` of the goal; otherwise it ends
        at the goal itself.

        Parameters
        ----------
        pose, goal : ndarray, shape (3,)
            Centre poses [px, px, rad].
        pusher : ndarray, shape (2,)
            The pusher's centre now [px].
        staged : bool
            Whether to end with one of :meth:`finals`.
        banned : frozenset of int
            Rows of :attr:`contacts` the first push may not use (no transit reaches them).
        """
        st = self.settings
        root = _Node(np.asarray(pose, float), np.asarray(pusher, float), 0.0)
        e_goal = float(pose_error(root.pose, goal, self.beta))
        finals = self.finals(goal) if staged and e_goal > st.near_goal else []
        goals = np.array([f.start for f in finals]) if finals else np.asarray(goal, float)[None, :]

        def error(q: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.asarray(pose_error(q[..., None, :], goals, self.beta).min(axis=-1))

        def closing(node: _Node) -> tuple[Push, ...]:
            if not finals:
                return ()
            return (finals[int(np.argmin(pose_error(node.pose, goals, self.beta)))],)

        e0 = float(error(root.pose))
        if e0 <= st.tolerance:
            return PushPlan(closing(root), e0, e0, 0.0)
        best, best_score = root, np.inf
        beam = [root]
        for _ in range(st.depth):
            children = [c for node in beam for c in self._expand(node, goals, banned)]
            if not children:
                break
            scores = np.array([c.time for c in children]) + self._to_go(
                error(np.array([c.pose for c in children]))
            )
            order = np.argsort(scores, kind="stable")
            if scores[order[0]] < best_score:
                best, best_score = children[int(order[0])], float(scores[order[0]])
            beam = _one_per_contact([children[int(i)] for i in order], st.beam_width)
        final = float(error(best.pose))
        closing_push = closing(best) if final <= st.tolerance else ()
        return PushPlan(best.pushes + closing_push, e0, final, best.time)


def _one_per_contact(ranked: list[_Node], width: int) -> list[_Node]:
    """The first ``width`` of ``ranked`` whose last pushes use different contacts."""
    beam: list[_Node] = []
    taken: set[int] = set()
    for node in ranked:
        if node.pushes[-1].contact not in taken:
            taken.add(node.pushes[-1].contact)
            beam.append(node)
            if len(beam) == width:
                break
    return beam
