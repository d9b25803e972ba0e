"""One Push-T episode in closed loop: plan, transit, push, and plan again from each pose.

:class:`PushTController` turns observations into actions at the environment's 10 Hz. It
plans a chain of pushes from the observed pose (:class:`~flatpush.pusht.planner.PushPlanner`)
and runs its pushes in turn, each in two phases:

* **transit**: the agent follows the shortest way around the grown T to a point just off the
  face (:class:`~flatpush.pusht.transit.TransitMap`), a carrot ``transit_speed`` ahead on it;
* **push**: at every step the target is the pusher's place in contact for the block's pose
  one step further along the push's arc from the pose observed now, so an error in the
  contact offset or in the block's response is corrected at once.

Each target becomes an action through :meth:`AgentModel.action`, which makes up for the PD
lag. A push ends when the block has travelled its planned length; the plan's next push
runs if the block is where the plan put it, and otherwise the controller plans again from
the observed pose. It plans again early when the block strays from the push's arc, or
moves during a transit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from . import tee
from .agent import AgentModel
from .planner import PlannerSettings, Push, PushPlanner, pose_error
from .pushes import arc_poses, body_to_world
from .transit import TransitMap

__all__ = ["ControllerSettings", "PushTController"]


@dataclass(frozen=True)
class ControllerSettings:
    """The controller's fixed parameters (pixels, seconds, steps).

    Attributes
    ----------
    clearance : float
        Kept between the agent's disk and the T in transit [px].
    tight_clearances : tuple of float
        Tried in turn where the walls and the action space leave no way with ``clearance``.
    standoff : float
        How far off the face a transit ends [px].
    approach, approach_speed : float
        The length [px] and speed [px/s] of a transit's last leg, along the face's normal.
    braking : float
        The deceleration [px/s^2] before each stop of a transit.
    arrive : float
        How near a stop [px] the agent counts as there (and ten times as slow, in px/s).
    stray, stray_per_px : float
        A push is given up when the block leaves its arc by more than ``stray`` plus
        ``stray_per_px`` per pixel of travel [px of pose error].
    moved : float
        A transit is given up when the block moves by more than this [px of pose error].
    finish : float
        A push ends this short of its travel [px].
    final_start : float
        The last push into the goal starts only this near its planned start [px].
    staged_steps : int
        Plans end with a push of ``PlannerSettings.final_travel`` into the goal before this step.
    reach : float
        Near the goal a step may travel this many steps' worth to reach the push's best coverage.
    hold_coverage : float
        Near the goal, a step that cannot reach the best coverage stops below this one.
    coverage_watch : float
        The pose error [px] within which the coverage is predicted.
    compensate_lag : bool
        Whether targets become actions through :meth:`AgentModel.action`; when not, the
        target itself is sent (the benchmark's peer).
    planner : PlannerSettings
    """

    clearance: float = 8.0
    standoff: float = 4.0
    arrive: float = 1.5
    stray: float = 3.0
    stray_per_px: float = 0.08
    moved: float = 0.5
    finish: float = 0.25
    tight_clearances: tuple[float, ...] = (3.0, 1.0)
    staged_steps: int = 150
    approach: float = 10.0
    reach: float = 1.5
    hold_coverage: float = 0.94
    coverage_watch: float = 20.0
    approach_speed: float = 80.0
    braking: float = 1500.0
    final_start: float = 1.0
    compensate_lag: bool = True
    planner: PlannerSettings = field(default_factory=PlannerSettings)


@dataclass
class _Running:
    """The push being run: its transit's way, the pushes after it and how far it got."""

    push: Push
    path: NDArray[np.float64]
    stops: list[int]
    rest: tuple[Push, ...] = ()
    phase: Literal["transit", "push", "done"] = "transit"
    progress: float = 0.0
    last_centre: NDArray[np.float64] | None = None
    start_pose: NDArray[np.float64] | None = None


class PushTController:
    """Closed-loop pushing of the T to the goal from the environment's observations.

    Parameters
    ----------
    settings : ControllerSettings, optional
    """

    def __init__(self, settings: ControllerSettings | None = None) -> None:
        self.settings = settings or ControllerSettings()
        self.agent = AgentModel()
        self.outline = tee.tee_outline()
        # Room for the standoff between a push's start and the edge of the action space.
        self.box = _shrunk(tee.ACTION_BOX, 1.0)
        reach = _shrunk(tee.ACTION_BOX, self.settings.standoff + 1.0)
        self.planner = PushPlanner(
            self.outline, tee.BETA, tee.AGENT_RADIUS, tee.WALL_BOX, reach, self.settings.planner
        )
        self.goal = tee.center_pose(np.array(tee.GOAL))
        self.reset()

    def reset(self) -> None:
        """Forget the running push and the records of the last episode."""
        self._running: _Running | None = None
        # contacts that no transit reached from the block's pose, left out until a push starts
        self._banned: set[int] = set()
        self.plans: list[dict[str, Any]] = []
        self.plan_wall = 0.0

    def _plan(self, pose: NDArray[np.float64], agent: NDArray[np.float64], step: int) -> None:
        t0 = time.perf_counter()
        plan = self.planner.plan(
            pose, agent, self.goal, staged=step < self.settings.staged_steps, banned=frozenset(self._banned)
        )
        self.plan_wall += time.perf_counter() - t0
        self.plans.append(
            {
                "step": step,
                "status": "planned"
                if plan.pushes
                else ("at_goal" if plan.error <= self.planner.settings.tolerance else "no_push"),
                "error": plan.error,
                "final_error": plan.final_error,
                "time": plan.time,
                "segments": [p.to_dict() for p in plan.pushes],
            }
        )
        self._running = None
        if plan.pushes:
            row = self._start(plan.pushes, pose, agent)
            if row is not None:
                self._banned.add(row)

    def _start(
        self, pushes: tuple[Push, ...], pose: NDArray[np.float64], agent: NDArray[np.float64]
    ) -> int | None:
        """Start the first of ``pushes``; the contact's row where no transit reaches it."""
        push = pushes[0]
        way = self._transit_path(pose, agent, push.contact)
        if way is None:
            return push.contact
        self._running = _Running(push, *way, pushes[1:])
        return None

    def _next(self, run: _Running, pose: NDArray[np.float64], agent: NDArray[np.float64]) -> None:
        """After a push: go on with the plan if the block is where it planned, else plan again."""
        self._running = None
        if not run.rest:
            return
        allowed = self.settings.final_start if run.rest[0].final else self.settings.stray
        if pose_error(pose, run.push.end, tee.BETA) <= allowed:
            row = self._start(run.rest, pose, agent)
            if row is not None:
                self._banned.add(row)

    def _transit_path(
        self, pose: NDArray[np.float64], agent: NDArray[np.float64], row: int
    ) -> tuple[NDArray[np.float64], list[int]] | None:
        """The way to a push's start, with the clearance, or less where the walls leave no room."""
        ct, st = self.planner.contacts, self.settings
        normal_world = body_to_world(np.array([0.0, 0.0, pose[2]]), ct.normal[row])
        goal = body_to_world(pose, ct.pusher[row]) + st.standoff * normal_world
        world = tee.world_polygon(tee.origin_pose(pose))
        approach = min(st.approach, _room(goal, normal_world, self.box))
        for clearance in (st.clearance, *st.tight_clearances):
            way = TransitMap(world, tee.AGENT_RADIUS + clearance, self.box).path(
                agent, goal, normal_world, approach
            )
            if way is not None:
                return way
        return None

    def act(self, obs: NDArray[np.float64], info: dict[str, Any], step: int) -> NDArray[np.float64]:
        """The action for this step from the observation and the info dict."""
        agent = np.asarray(obs[:2], dtype=np.float64)
        velocity = np.asarray(info.get("vel_agent", np.zeros(2)), dtype=np.float64)
        pose = tee.center_pose(np.asarray(obs[2:5], dtype=np.float64))
        for _ in range(3):
            run = self._running
            if run is None:
                self._plan(pose, agent, step)
                run = self._running
                if run is None:
                    return self._hold(agent, velocity)
            action = self._transit(run, pose, agent, velocity) if run.phase == "transit" else None
            if action is None and run.phase == "push":
                action = self._push(run, pose, agent, velocity)
            if action is not None:
                return _inside(action, tee.ACTION_BOX)
            if run.phase == "done":
                self._next(run, pose, agent)
            else:
                self._running = None
        return self._hold(agent, velocity)

    def _hold(self, agent: NDArray[np.float64], velocity: NDArray[np.float64]) -> NDArray[np.float64]:
        return _inside(self._command(agent, velocity, agent, np.zeros(2)), tee.ACTION_BOX)

    def _command(
        self,
        agent: NDArray[np.float64],
        velocity: NDArray[np.float64],
        target: NDArray[np.float64],
        target_velocity: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """The action that brings the agent to ``target`` at the step's end, PD lag made up for."""
        if not self.settings.compensate_lag:
            return target
        return self.agent.action(agent, velocity, target, target_velocity)

    def _transit(
        self,
        run: _Running,
        pose: NDArray[np.float64],
        agent: NDArray[np.float64],
        velocity: NDArray[np.float64],
    ) -> NDArray[np.float64] | None:
        st = self.settings
        if run.start_pose is None:
            run.start_pose = pose
        if pose_error(pose, run.start_pose, tee.BETA) > st.moved:
            return None
        stop = run.path[run.stops[0]]
        if np.hypot(*(agent - stop)) < st.arrive and np.hypot(*velocity) < 10.0 * st.arrive:
            if len(run.stops) == 1:
                self._banned.clear()
                run.phase = "push"
                run.last_centre = pose[:2].copy()
                run.start_pose = pose
                return None
            run.path = run.path[run.stops[0] :]
            run.stops = [i - run.stops[0] for i in run.stops[1:]]
        leg = _Polyline(run.path[: run.stops[0] + 1])
        top = st.approach_speed if len(run.stops) == 1 else st.planner.transit_speed
        here = leg.project(agent)
        speed = min(top, float(np.sqrt(2.0 * st.braking * (leg.length - here))))
        ahead = here + speed * self.agent.step_time
        carrot, heading = leg.at(ahead)
        target_velocity = np.zeros(2) if ahead >= leg.length else speed * heading
        return self._command(agent, velocity, carrot, target_velocity)

    def _push(
        self,
        run: _Running,
        pose: NDArray[np.float64],
        agent: NDArray[np.float64],
        velocity: NDArray[np.float64],
    ) -> NDArray[np.float64] | None:
        st, ct = self.settings, self.planner.contacts
        j = run.push.contact
        assert run.last_centre is not None and run.start_pose is not None
        run.progress += float(np.hypot(*(pose[:2] - run.last_centre)))
        run.last_centre = pose[:2].copy()
        expected = arc_poses(run.start_pose, ct.normal[j], ct.curvature[j], np.array(run.progress))
        if pose_error(pose, expected, tee.BETA) > st.stray + st.stray_per_px * run.progress:
            return None
        remaining = run.push.travel - run.progress
        if remaining <= st.finish:
            run.phase = "done"
            return None
        speed = st.planner.push_speed / float(self.planner.speed_ratio[j])
        advance = self._advance(pose, j, remaining, speed * self.agent.step_time)
        ahead = arc_poses(pose, ct.normal[j], ct.curvature[j], np.array(advance))
        target = body_to_world(ahead, ct.pusher[j])
        if advance < speed * self.agent.step_time:
            target_velocity = np.zeros(2)
        else:
            further = arc_poses(ahead, ct.normal[j], ct.curvature[j], np.array(advance))
            target_velocity = (body_to_world(further, ct.pusher[j]) - target) / self.agent.step_time
        return self._command(agent, velocity, target, target_velocity)

    def _advance(self, pose: NDArray[np.float64], j: int, remaining: float, step: float) -> float:
        """This step's travel of the centre along the push: ``step``, or another near the goal.

        The environment ends the episode at the first step whose coverage exceeds the
        success threshold, so a push that passes the threshold on its way to a better
        coverage should not end a step just past it. Where the coverage predicted along the
        rest of the push peaks above the threshold, the step goes to the peak if it is
        within ``reach`` steps, and otherwise stops below ``hold_coverage`` from where the
        next step can reach it.
        """
        st, ct = self.settings, self.planner.contacts
        step = min(step, remaining)
        if pose_error(pose, self.goal, tee.BETA) > st.coverage_watch:
            return step
        travels = np.linspace(0.0, min(remaining, (st.reach + 1.0) * step), 41)[1:]
        poses = arc_poses(pose, ct.normal[j], ct.curvature[j], travels)
        covers = np.array([tee.coverage(tee.origin_pose(q)) for q in poses])
        peak = int(np.argmax(covers))
        if covers[peak] <= tee.SUCCESS_COVERAGE:
            return step
        if travels[peak] <= st.reach * step:
            return float(travels[peak])
        hold = np.flatnonzero(
            (covers <= st.hold_coverage) & (travels <= step) & (travels[peak] - travels <= st.reach * step)
        )
        return float(travels[hold[-1]]) if hold.size else step


def _inside(point: NDArray[np.float64], box: tuple[float, float, float, float]) -> NDArray[np.float64]:
    """``point`` clipped into ``box``: an action stays in the action space."""
    return np.clip(point, box[:2], box[2:])


def _shrunk(box: tuple[float, float, float, float], by: float) -> tuple[float, float, float, float]:
    return (box[0] + by, box[1] + by, box[2] - by, box[3] - by)


def _room(
    point: NDArray[np.float64], direction: NDArray[np.float64], box: tuple[float, float, float, float]
) -> float:
    """How far [px] from ``point`` along the unit ``direction`` the box's edge lies."""
    room = np.inf
    for axis in (0, 1):
        if direction[axis] > 1e-12:
            room = min(room, (box[axis + 2] - point[axis]) / direction[axis])
        elif direction[axis] < -1e-12:
            room = min(room, (box[axis] - point[axis]) / direction[axis])
    return float(max(room, 0.0))


class _Polyline:
    """A transit leg: arc lengths along its points, the projection on it and points at a length."""

    def __init__(self, points: NDArray[np.float64]) -> None:
        self.points = points
        self.segments = np.diff(points, axis=0)
        self.lengths = np.hypot(self.segments[:, 0], self.segments[:, 1])
        self.cumulative = np.concatenate([[0.0], np.cumsum(self.lengths)])
        self.length = float(self.cumulative[-1])

    def project(self, point: NDArray[np.float64]) -> float:
        """The arc length [px] of the point of the leg nearest ``point``."""
        if self.length < 1e-12:
            return 0.0
        rel = point - self.points[:-1]
        t = np.clip(np.einsum("ij,ij->i", rel, self.segments) / np.maximum(self.lengths**2, 1e-12), 0.0, 1.0)
        dist = np.hypot(*(self.points[:-1] + t[:, None] * self.segments - point).T)
        i = int(np.argmin(dist))
        return float(self.cumulative[i] + t[i] * self.lengths[i])

    def at(self, length: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The point at arc ``length`` (the end beyond it) and the leg's unit direction there."""
        if self.length < 1e-12:
            return self.points[-1], np.zeros(2)
        k = min(int(np.searchsorted(self.cumulative, length, side="right") - 1), len(self.segments) - 1)
        direction = self.segments[k] / max(self.lengths[k], 1e-12)
        if length >= self.length:
            return self.points[-1], direction
        fraction = (length - self.cumulative[k]) / max(self.lengths[k], 1e-12)
        return self.points[k] + fraction * self.segments[k], direction
