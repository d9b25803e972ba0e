"""Execution of a plan that switches faces, segment by segment.

A multi-face plan (:func:`flatpush.planning.faces.plan_faces`) is a sequence of pushes,
each a plan in its face's frame, joined by pusher transits. :func:`execute_segments`
runs it in a simulator that models every face, such as MuJoCo's prism
(:class:`~flatpush.execution.mujoco_sim.MujocoSimulator`):

* a **push** runs the chosen controller on the push's own reference. The controller sees
  the slider in the face's frame: its measured heading turned by ``psi_k``, so that the
  pushed face is the model's ``y = -alpha`` face;
* a **transit** is planned again from the measured poses, the slider resting where the
  last push left it (:func:`flatpush.planning.transit.transit_motion`), to where the next
  push starts, and run as a pusher-only motion: its time-optimal speed and turn-rate
  profiles, averaged over each control period. It ends with the pusher touching the face.

The record holds one row per control instant across all segments.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .._json import jsonable
from .._validate import check_nonnegative, check_positive
from ..errors import InvalidInputError
from ..model import wrap_angle
from ..planning.transit import transit_gap, transit_motion
from .base import PushSimulator, body_coordinates
from .controllers import Measurement
from .execute import EXECUTION_CSV_COLUMNS
from .reference import Reference
from .registry import DEFAULT_CONTROLLER, make_controller

if TYPE_CHECKING:
    from ..planning.result import Plan
    from ..planning.scenario import Scenario
    from .verdict import GoalTolerance

__all__ = ["SEGMENT_CSV_COLUMNS", "SegmentExecution", "execute_segments", "write_segment_execution"]

#: Columns of a multi-face run's ``execution.csv``: those of a single push, and the face
#: pushed (-1 in a transit), along which ``c`` is measured.
SEGMENT_CSV_COLUMNS = (*EXECUTION_CSV_COLUMNS, "face")

#: Sub-intervals of a control period over which a transit's rates are averaged.
_AVERAGE_POINTS = 16


@dataclass(frozen=True, eq=False)
class SegmentExecution:
    """A run of a multi-face plan.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Control instants [s].
    slider : ndarray, shape (n, 3)
        True slider poses ``(x_s, y_s, theta_s)``, heading in the body frame.
    pusher : ndarray, shape (n, 3)
        Pusher poses.
    commands : ndarray, shape (n, 2)
        ``(v_p, omega_p)`` held over each period (zero in the last row).
    applied : ndarray, shape (n, 2)
        The commands with the input noise, as the pusher ran them.
    contact : ndarray, shape (n,)
        The contact offset along the pushed face [m], NaN while not touching it.
    face : ndarray of int, shape (n,)
        The face being pushed, -1 during a transit.
    segments : tuple of dict
        For each segment: its kind, face, start and end time [s] and, for a push, the
        controller's report.
    status : str
        ``'completed'``, or ``'transit_blocked'`` where no transit reached the next face.
    """

    t: NDArray[np.float64]
    slider: NDArray[np.float64]
    pusher: NDArray[np.float64]
    commands: NDArray[np.float64]
    applied: NDArray[np.float64]
    contact: NDArray[np.float64]
    face: NDArray[np.int64]
    segments: tuple[dict[str, Any], ...]
    status: str

    def errors(self, goal_x: float, goal_y: float, goal_heading: float | None) -> tuple[float, float]:
        """The final position error [m] and heading error [rad] (0 without a goal heading)."""
        end = self.slider[-1]
        heading = 0.0 if goal_heading is None else abs(float(wrap_angle(end[2] - goal_heading)))
        return float(math.hypot(end[0] - goal_x, end[1] - goal_y)), heading

    def judge(
        self, scenario: Scenario, tolerance: GoalTolerance, obstacle_contacts: int = 0
    ) -> dict[str, Any]:
        """The run against the scenario's goal: ``status`` (``'reached'``, ``'not_reached'``
        or ``'transit_blocked'``), ``reason``, the final errors [m, rad] and the obstacle
        contacts (as the simulator counted them)."""
        goal = scenario.goal
        position, heading = self.errors(goal.x, goal.y, goal.heading)
        allowed = tolerance.position_for(scenario.slider.width, scenario.slider.length)
        if self.status != "completed":
            status = self.status
        else:
            status = "reached" if position <= allowed and heading <= tolerance.heading else "not_reached"
        reason = (
            f"final position error {position:.4g} m (tolerance {allowed:.4g} m), heading error "
            f"{heading:.4g} rad (tolerance {tolerance.heading:.4g} rad), {obstacle_contacts} obstacle contact(s)"
        )
        return {
            "status": status,
            "reason": reason,
            "final_position_error": position,
            "final_heading_error": heading,
            "obstacle_contacts": obstacle_contacts,
        }

    def as_array(self) -> NDArray[np.float64]:
        """All columns of :data:`SEGMENT_CSV_COLUMNS`, shape (n, 16); the measured pose is
        the true one."""
        return np.column_stack(
            [
                self.t,
                self.slider,
                self.commands,
                self.contact,
                self.slider,
                self.pusher,
                self.applied,
                self.face,
            ]
        )


def _transit_commands(motion: Any, t0: float, dt: float) -> NDArray[np.float64]:
    """The transit's ``(v_p, omega_p)`` averaged over ``[t0, t0 + dt]``."""
    s = t0 + dt * (np.arange(_AVERAGE_POINTS) + 0.5) / _AVERAGE_POINTS
    _, rates = motion.sample(np.clip(s, 0.0, motion.T))
    rates[s > motion.T] = 0.0
    return np.asarray(rates.mean(axis=0))


def execute_segments(
    plan: Plan,
    simulator: PushSimulator,
    controller: str = DEFAULT_CONTROLLER,
    rate: float = 50.0,
    input_noise: float = 0.0,
    seed: int | None = None,
) -> SegmentExecution:
    """Run a multi-face plan in ``simulator``, each push under ``controller``.

    Parameters
    ----------
    plan : Plan
        A successful plan with :attr:`~flatpush.planning.result.Plan.segments` and
        :attr:`~flatpush.planning.result.Plan.pushes`.
    simulator : PushSimulator
        One that models pushes on every face (MuJoCo).
    controller : str
        The controller of each push, a name of :data:`~flatpush.execution.CONTROLLER_NAMES`.
    rate : float
        Control rate [Hz].
    input_noise : float
        Standard deviation of the Gaussian noise on ``v_p`` [m/s] and ``omega_p`` [rad/s],
        one draw per control period, in pushes and transits alike.
    seed : int, optional
        Seed of the noise.

    Returns
    -------
    SegmentExecution
    """
    if not plan.success or not plan.segments or plan.trajectory is None:
        raise InvalidInputError(f"plan: expected a successful plan with segments, got status {plan.status!r}")
    dt = 1.0 / check_positive("rate", rate)
    sigma = check_nonnegative("input_noise", input_noise)
    rng = np.random.default_rng(seed)
    scenario = plan.scenario
    shape = scenario.slider.shape
    first = plan.trajectory.states[0]
    simulator.reset(np.nan_to_num(first[:4]), first[4:7])  # c is NaN where a transit starts
    gap = transit_gap(scenario.clearance, min(scenario.slider.width, scenario.slider.length))
    rows: list[tuple[Any, ...]] = []
    report: list[dict[str, Any]] = []
    clock = {"t": 0.0}

    def run(cmd: NDArray[np.float64], face: int, psi: float) -> None:
        """Record the state and the command, then step with the noisy command."""
        pose, pusher = simulator.slider_pose().copy(), simulator.pusher_pose().copy()
        c = np.nan
        if face >= 0 and simulator.contact() is not None:
            c = float(body_coordinates(pose + np.array([0.0, 0.0, psi]), pusher[:2])[0])
        applied = cmd + sigma * rng.standard_normal(2) if sigma > 0 else cmd.copy()
        rows.append((clock["t"], pose, pusher, cmd, applied, c, face))
        simulator.step(float(applied[0]), float(applied[1]), dt)
        clock["t"] += dt

    status = "completed"
    pushes = list(plan.pushes)
    for seg in plan.segments:
        t_begin = clock["t"]
        nxt = pushes[0]
        k = nxt.scenario.slider.face
        psi = shape.face(k).psi
        if seg.kind == "transit":
            assert nxt.trajectory is not None
            pose = simulator.slider_pose()
            motion = transit_motion(
                nxt.scenario.model(),
                [pose[0], pose[1], pose[2] + psi],
                simulator.pusher_pose(),
                float(nxt.trajectory.c[0]),
                float(nxt.trajectory.theta_p[0]),
                scenario.pusher.limits,
                scenario.obstacles,
                gap,
            )
            if motion is None:
                status = "transit_blocked"
                report.append({"kind": "transit", "face": -1, "t_start": t_begin, "t_end": t_begin})
                break
            for j in range(max(1, math.ceil(motion.T / dt - 1e-9))):
                run(_transit_commands(motion, j * dt, dt), -1, 0.0)
            report.append({"kind": "transit", "face": -1, "t_start": t_begin, "t_end": clock["t"]})
            continue
        pushes.pop(0)
        reference = Reference.from_plan(nxt)
        ctrl = make_controller(controller)
        ctrl.start(reference, dt)
        stop = t_begin + 4.0 * reference.T + 10.0
        while True:
            pose = simulator.slider_pose()
            touching = simulator.contact() is not None
            meas = Measurement(
                clock["t"] - t_begin, pose + np.array([0.0, 0.0, psi]), simulator.pusher_pose(), touching
            )
            if clock["t"] >= stop - 1e-9 or ctrl.finished(meas):
                break
            run(np.asarray(ctrl.command(meas), dtype=np.float64), k, psi)
        report.append(
            {"kind": "push", "face": k, "t_start": t_begin, "t_end": clock["t"], "controller": ctrl.report()}
        )
    pose, pusher = simulator.slider_pose().copy(), simulator.pusher_pose().copy()
    rows.append((clock["t"], pose, pusher, np.zeros(2), np.zeros(2), np.nan, rows[-1][6] if rows else -1))
    slider = np.array([r[1] for r in rows])
    slider[:, 2] = np.unwrap(slider[:, 2])
    pusher_poses = np.array([r[2] for r in rows])
    pusher_poses[:, 2] = np.unwrap(pusher_poses[:, 2])
    return SegmentExecution(
        np.array([r[0] for r in rows]),
        slider,
        pusher_poses,
        np.array([r[3] for r in rows]),
        np.array([r[4] for r in rows]),
        np.array([r[5] for r in rows]),
        np.array([r[6] for r in rows], dtype=np.int64),
        tuple(report),
        status,
    )


def write_segment_execution(
    run: SegmentExecution, verdict: dict[str, Any], directory: str | os.PathLike[str], extra: dict[str, Any]
) -> list[Path]:
    """Write ``execution.csv`` (:data:`SEGMENT_CSV_COLUMNS`) and ``execution.json`` (the
    verdict, the duration, the segments and ``extra``) into ``directory``."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    csv, js = out / "execution.csv", out / "execution.json"
    header = ",".join(SEGMENT_CSV_COLUMNS)
    np.savetxt(csv, run.as_array(), delimiter=",", header=header, comments="", fmt="%.10g")
    doc = {
        **verdict,
        "simulator": "mujoco",
        "duration": float(run.t[-1]),
        "segments": list(run.segments),
        **extra,
    }
    js.write_text(json.dumps(jsonable(doc), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return [csv, js]
