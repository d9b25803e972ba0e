"""The execution loop: measure, command with a zero-order hold, disturb, step, record.

One loop runs every plan, segment by segment: a plan on face 0 is one push; a plan that
switches faces (:func:`flatpush.planning.faces.search.plan_faces`) is pushes joined by transits.

* A **push** on face k runs the controller on the push's own reference, which lives in
  the face's frame: the controller sees the slider's measured heading turned by
  ``psi_k``, so that the pushed face is the model's ``y = -alpha`` face (face 0 of a
  rectangle: no turn at all). At each control instant ``t_k = k / rate`` the loop reads
  the simulator (the slider pose, with optional Gaussian measurement noise, the pusher
  pose from odometry, whether the pusher touches the slider), asks the controller for
  ``(v_p, omega_p)`` (within the limits), adds optional input noise (one Gaussian draw
  per control period and input, the actuator error of the paper's Example 1, which acts
  on the plant and is not part of the command) and holds the result for one period.
* A **transit** is planned again from the measured poses, the slider resting where the
  last push left it (:func:`flatpush.planning.faces.transit.transit_motion`), to where the next
  push starts, and run as a pusher-only motion: at each control period, the constant speed
  and turn rate that take the pusher from its pose to the time-optimal motion's pose at
  the period's end. Where no transit reaches the next face, the run ends with status
  ``'transit_blocked'``.
* A push that ends off its planned end pose has **fallen behind**: by more than the
  goal tolerance in position (and than :data:`SHORTEST_CORRECTION` of the slider's size),
  or in heading. With ``replan`` (closed-loop controllers), the rest of the plan is then
  planned again from the measured poses, the faces searched again
  (:func:`flatpush.planning.planner.plan` with the pusher where it is), and the run goes
  on with the new segments, :data:`MAX_SEGMENT_REPLANS` times at most.

The record holds one row per control instant across all segments, the last one at the end
with a zero command. Noise comes from ``numpy.random.SeedSequence(seed)``: the input noise
and the measurement noise use separate streams, so executions of one plan with different
controllers but the same seed see the same input disturbance period by period.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .._json import jsonable
from .._validate import check_nonnegative, check_output_dir, check_positive
from ..errors import InvalidInputError
from ..model import SliderPusher, wrap_angle
from ..planning.faces.transit import transit_gap, transit_motion
from ..trajectory import TRANSIT_FACE
from .base import ModelSimulator, PushSimulator, body_coordinates
from .controllers import Controller, Measurement
from .metrics import ExecutionMetrics, PlannedMotion, count_contact_losses, execution_metrics
from .reference import Reference
from .registry import CONTROLLER_NAMES, DEFAULT_CONTROLLER, make_controller
from .verdict import GoalTolerance

if TYPE_CHECKING:
    from ..planning.options import PlannerOptions
    from ..planning.result import Plan
    from ..scenario import Scenario

__all__ = [
    "EXECUTION_CSV_COLUMNS",
    "MAX_SEGMENT_REPLANS",
    "SHORTEST_CORRECTION",
    "Execution",
    "execute",
    "write_execution",
]

#: Columns of ``execution.csv``: the face column is the face pushed, -1 in a transit.
EXECUTION_CSV_COLUMNS = (
    "t",
    "x_s_meas",
    "y_s_meas",
    "theta_s_meas",
    "v_p_cmd",
    "omega_p_cmd",
    "c",
    "x_s",
    "y_s",
    "theta_s",
    "x_p",
    "y_p",
    "theta_p",
    "v_p",
    "omega_p",
    "face",
)

#: Replans of the rest of a plan after pushes that fell behind, at most, in one run.
MAX_SEGMENT_REPLANS = 3

#: The shortest correction a replan of the rest makes, as a share of the slider's size:
#: a push that ends closer than this to its end pose has not fallen behind in position.
SHORTEST_CORRECTION = 0.01


#: How far off the pushed face's line and ends, as a share of the slider's size, the
#: pusher's centre still counts as on the face where the simulator does not name the face
#: in contact (MuJoCo's soft contact, a touch just past a corner).
ON_FACE = 0.02

#: The run stops at this many times the planned duration, plus :data:`_HARD_STOP_EXTRA`,
#: whatever the controllers say.
_HARD_STOP_FACTOR = 4.0
_HARD_STOP_EXTRA = 10.0


@dataclass(frozen=True, eq=False)
class Execution:
    """The record of one execution.

    Attributes
    ----------
    controller : str
        The controller's name.
    t : ndarray, shape (n,)
        Control instants and the final time [s].
    measured : ndarray, shape (n, 3)
        Measured slider poses ``(x_s, y_s, theta_s)``, body-frame headings.
    slider : ndarray, shape (n, 3)
        True slider poses.
    pusher : ndarray, shape (n, 3)
        Pusher poses ``(x_p, y_p, theta_p)``.
    contact : ndarray, shape (n,)
        Contact offset ``c`` along the pushed face [m], NaN while detached or in a transit.
    commands : ndarray, shape (n, 2)
        Commanded ``(v_p, omega_p)`` held from each instant to the next (zero on the last row).
    applied : ndarray, shape (n, 2)
        The inputs the pusher received: commands plus input noise.
    face : ndarray of int, shape (n,)
        The face pushed at each instant, -1 during a transit.
    metrics : ExecutionMetrics
    reference : Reference
        The first push's reference.
    planned : PlannedMotion
        The plan's slider poses over all its pushes, which the metrics measure against.
    report : dict
        The controller's own account (:meth:`Controller.report`) of the last push.
    segments : tuple of dict
        Each segment run: its kind, face, start and end time [s], and for a push the
        controller's report; a replan of the rest of the plan is an entry of kind
        ``'replan'`` with its status.
    status : str
        ``'completed'``, or ``'transit_blocked'`` where no transit reached the next face.
    """

    controller: str
    t: NDArray[np.float64]
    measured: NDArray[np.float64]
    slider: NDArray[np.float64]
    pusher: NDArray[np.float64]
    contact: NDArray[np.float64]
    commands: NDArray[np.float64]
    applied: NDArray[np.float64]
    face: NDArray[np.int64]
    metrics: ExecutionMetrics
    reference: Reference
    planned: PlannedMotion
    report: dict[str, Any] = field(default_factory=dict)
    segments: tuple[dict[str, Any], ...] = ()
    status: str = "completed"

    def as_array(self) -> NDArray[np.float64]:
        """All columns of :data:`EXECUTION_CSV_COLUMNS`, shape (n, 16)."""
        return np.column_stack(
            [
                self.t,
                self.measured,
                self.commands,
                self.contact,
                self.slider,
                self.pusher,
                self.applied,
                self.face,
            ]
        )

    def summary(self) -> dict[str, Any]:
        """The JSON document of ``execution.json``: controller, metrics, segments."""
        return {
            "controller": self.controller,
            **self.metrics.to_dict(),
            "controller_report": self.report,
            "run_status": self.status,
            "segments": list(self.segments),
        }


def _controller(controller: str | Controller) -> Controller:
    if isinstance(controller, Controller):
        return controller
    if isinstance(controller, str):
        return make_controller(controller)
    raise InvalidInputError(
        f"controller: expected one of {', '.join(CONTROLLER_NAMES)} or a Controller, got {controller!r}"
    )


@dataclass(frozen=True)
class _Noise:
    """The disturbances of a run: input noise per period, measurement noise per instant."""

    input_sigma: float
    position_sigma: float
    heading_sigma: float
    rng_input: np.random.Generator
    rng_measurement: np.random.Generator


class _Row(NamedTuple):
    """One control instant of the record (the columns of :class:`Execution`)."""

    t: float
    measured: NDArray[np.float64]
    slider: NDArray[np.float64]
    pusher: NDArray[np.float64]
    contact: float
    command: NDArray[np.float64]
    applied: NDArray[np.float64]
    face: int


@dataclass(frozen=True)
class _Face:
    """The pushed face as the loop measures contact on it: its turn from the body frame,
    and where the pusher's centre sits on it in the face's frame (:mod:`flatpush.polygon`)."""

    index: int
    psi: float
    alpha: float
    c_min: float
    c_max: float
    slack: float

    @classmethod
    def of(cls, index: int, psi: float, model: SliderPusher) -> _Face:
        """Face ``index``, turned by ``psi``, pushed as ``model`` (its face frame's model)."""
        lo, hi = model.contact_range
        return cls(index, psi, model.alpha, lo, hi, ON_FACE * max(model.width, model.length))

    def holds(self, pose: NDArray[np.float64], pusher: NDArray[np.float64]) -> bool:
        """Whether the pusher's centre lies on the face's line within its ends (to ``slack``)."""
        q = body_coordinates(pose + np.array([0.0, 0.0, self.psi]), pusher[:2])
        near = abs(q[1] + self.alpha) <= self.slack
        return bool(near and self.c_min - self.slack <= q[0] <= self.c_max + self.slack)


class _Loop:
    """The measuring, commanding, stepping and recording of one run."""

    def __init__(self, simulator: PushSimulator, dt: float, noise: _Noise, t_stop: float) -> None:
        self.sim, self.dt, self.noise, self.t_stop = simulator, dt, noise, t_stop
        self.k = 0
        self.rows: list[_Row] = []
        self.last_measured: NDArray[np.float64] | None = None

    @property
    def t(self) -> float:
        return self.k * self.dt

    @property
    def out_of_time(self) -> bool:
        return self.t >= self.t_stop - 1e-9

    def touching(self, face: _Face | None) -> bool:
        """Whether the pusher touches ``face``: the simulator's own word where it names the
        face in contact (``contact_face()``), else its contact with the pusher's centre on
        the face (a touch elsewhere on the slider is not one of the pushed face)."""
        if face is None or self.sim.contact() is None:
            return False
        which = getattr(self.sim, "contact_face", None)
        if callable(which):
            return bool(which() == face.index)
        return face.holds(np.asarray(self.sim.slider_pose()), np.asarray(self.sim.pusher_pose()))

    def measure(self, face: _Face | None, t_begin: float) -> tuple[Measurement, NDArray[np.float64]]:
        """The measurement in the frame of the pushed ``face`` (None: a transit; the
        segment's clock starting at ``t_begin``), and the measured pose in the body frame."""
        n = self.noise
        pose = np.asarray(self.sim.slider_pose(), dtype=np.float64)
        draw = n.rng_measurement.standard_normal(3) * np.array([n.position_sigma] * 2 + [n.heading_sigma])
        measured = pose + draw
        self.last_measured = measured
        turned = measured + np.array([0.0, 0.0, 0.0 if face is None else face.psi])
        return Measurement(self.t - t_begin, turned, self.sim.pusher_pose(), self.touching(face)), measured

    def apply(self, measured: NDArray[np.float64], cmd: NDArray[np.float64], face: _Face | None) -> None:
        """Record the instant and step the simulator with the (disturbed) command."""
        n = self.noise
        applied = cmd + n.input_sigma * n.rng_input.standard_normal(2) if n.input_sigma > 0 else cmd.copy()
        self._record(measured, cmd, applied, face)
        self.sim.step(float(applied[0]), float(applied[1]), self.dt)
        self.k += 1

    def observed(self) -> NDArray[np.float64]:
        """The slider's pose as last measured (the true one before any measurement)."""
        if self.last_measured is None:
            return np.asarray(self.sim.slider_pose(), dtype=np.float64)
        return self.last_measured

    def finish(self, face: _Face | None) -> None:
        """The last row: the final state, with a zero command."""
        zero = np.zeros(2)
        self._record(self.observed(), zero, zero, face)

    def _record(
        self,
        measured: NDArray[np.float64],
        cmd: NDArray[np.float64],
        applied: NDArray[np.float64],
        face: _Face | None,
    ) -> None:
        pose = np.asarray(self.sim.slider_pose(), dtype=np.float64)
        pusher = np.asarray(self.sim.pusher_pose(), dtype=np.float64)
        c = np.nan
        if face is not None and self.touching(face):  # along the pushed face, from the poses
            c = float(body_coordinates(pose + np.array([0.0, 0.0, face.psi]), pusher[:2])[0])
        index = TRANSIT_FACE if face is None else face.index
        self.rows.append(_Row(self.t, measured.copy(), pose, pusher, c, cmd.copy(), applied, index))


def _transit_commands(motion: Any, t0: float, dt: float, pusher: NDArray[np.float64]) -> NDArray[np.float64]:
    """The constant ``(v_p, omega_p)`` over ``[t0, t0 + dt]`` that take the pusher from
    its pose ``pusher`` to the transit's pose at ``t0 + dt``: the turn to its heading, and
    the speed of the arc whose chord meets the target along its own direction. Aimed at
    the planned pose at every period, the pusher does not drift from the planned way (a
    mean of the rates over a period that joins a turn and a drive would not end there)."""
    poses, _ = motion.sample(np.array([min(t0 + dt, motion.T)]))
    target = poses[0]
    turn = float(wrap_angle(target[2] - pusher[2]))
    mid = pusher[2] + 0.5 * turn
    # a unicycle's chord over a period is v dt sinc(turn / 2) along its mean heading
    chord = float(np.dot(target[:2] - pusher[:2], [-math.sin(mid), math.cos(mid)]))
    return np.array([chord / (dt * float(np.sinc(0.5 * turn / math.pi))), turn / dt])


@dataclass(frozen=True, eq=False)
class _Step:
    """One segment to run: a push on ``face`` (its plan in the face frame, or its reference
    alone), or a transit to the push on ``face``."""

    kind: str
    face: _Face
    push: Plan | None = None
    reference: Reference | None = None


def _steps(plan: Plan) -> list[_Step]:
    """The segments of a plan, each push with its own plan (the plan itself on face 0)."""
    if not plan.segments:
        return [_Step("push", _Face.of(0, 0.0, plan.scenario.model()), plan)]
    shape = plan.scenario.slider.shape
    pushes = iter(plan.pushes)
    out: list[_Step] = []
    transits = 0
    for seg in plan.segments:
        if seg.kind != "push":
            transits += 1
            continue
        push = next(pushes)
        face = _Face.of(seg.face, shape.face(seg.face).psi, push.scenario.model())
        out += [_Step("transit", face, push)] * transits  # a transit leads to the next push
        out.append(_Step("push", face, push))
        transits = 0
    return out


@dataclass
class _Run:
    """What one run of a plan needs beyond the loop."""

    loop: _Loop
    controller: Controller
    scenario: Scenario | None
    time_scale: float
    tolerance: GoalTolerance
    replan: bool
    options: PlannerOptions | None = None
    segments: list[dict[str, Any]] = field(default_factory=list)
    first: Reference | None = None
    last_face: _Face | None = None
    status: str = "completed"
    replans: int = 0

    def push(self, step: _Step) -> None:
        """Run the controller on one push, in its face's frame."""
        loop, face = self.loop, step.face
        if step.reference is not None:
            reference = step.reference
        else:
            assert step.push is not None
            reference = Reference.from_plan(step.push).retimed(self.time_scale)
        self.first = self.first or reference
        self.last_face = face
        ctrl = self.controller
        ctrl.start(reference, loop.dt)
        t_begin = loop.t
        stop = t_begin + _HARD_STOP_FACTOR * reference.T + _HARD_STOP_EXTRA
        while True:
            meas, measured = loop.measure(face, t_begin)
            if loop.out_of_time or loop.t >= stop - 1e-9 or ctrl.finished(meas):
                break
            loop.apply(measured, np.asarray(ctrl.command(meas), dtype=np.float64), face)
        self.segments.append(
            {
                "kind": "push",
                "face": face.index,
                "t_start": t_begin,
                "t_end": loop.t,
                "controller": ctrl.report(),
            }
        )

    def transit(self, step: _Step) -> bool:
        """Drive the pusher to where the next push starts, at the limits the plan's
        transits keep; False where no way is free."""
        loop, push, scenario = self.loop, step.push, self.scenario
        assert push is not None and push.trajectory is not None and scenario is not None
        t_begin = loop.t
        self.last_face = None
        pose = loop.observed()
        gap = transit_gap(scenario.clearance, min(scenario.slider.width, scenario.slider.length))
        motion = transit_motion(
            push.scenario.model(),
            [pose[0], pose[1], pose[2] + step.face.psi],
            loop.sim.pusher_pose(),
            float(push.trajectory.c[0]),
            float(push.trajectory.theta_p[0]),
            scenario.for_planning().pusher.limits,
            scenario.obstacles,
            gap,
        )
        entry = {"kind": "transit", "face": TRANSIT_FACE, "to_face": step.face.index, "t_start": t_begin}
        if motion is None:
            self.segments.append({**entry, "t_end": t_begin})
            return False
        for j in range(max(1, math.ceil(motion.T / loop.dt - 1e-9))):
            if loop.out_of_time:
                break
            _, measured = loop.measure(None, t_begin)
            pusher = np.asarray(loop.sim.pusher_pose(), dtype=np.float64)
            loop.apply(measured, _transit_commands(motion, j * loop.dt, loop.dt, pusher), None)
        self.segments.append({**entry, "t_end": loop.t})
        return True

    def behind(self, step: _Step) -> bool:
        """Whether the push ended off its planned end pose: by more than the position
        tolerance and :data:`SHORTEST_CORRECTION` of the slider's size (a shorter push is no
        correction a pusher makes), or by more than the heading tolerance."""
        if step.push is None or self.scenario is None:
            return False
        goal = step.push.scenario.goal
        pose = self.loop.observed()
        spec = self.scenario.slider
        allowed = max(
            self.tolerance.position_for(spec.width, spec.length),
            SHORTEST_CORRECTION * max(spec.width, spec.length),
        )
        off = math.hypot(pose[0] - goal.x, pose[1] - goal.y) > allowed
        if goal.heading is not None:
            off |= abs(float(wrap_angle(pose[2] + step.face.psi - goal.heading))) > self.tolerance.heading
        return off

    def replanned(self) -> list[_Step] | None:
        """The rest of the plan, planned again from the measured poses, or None."""
        from ..planning.planner import plan
        from ..scenario import Pose, PusherStart

        if not self.replan or self.scenario is None or self.replans >= MAX_SEGMENT_REPLANS:
            return None
        self.replans += 1
        pose, pusher = self.loop.observed(), self.loop.sim.pusher_pose()
        scenario = replace(
            self.scenario,
            start=Pose(float(pose[0]), float(pose[1]), float(pose[2])),
            pusher_start=PusherStart(float(pusher[0]), float(pusher[1]), float(pusher[2])),
            raw={},
        )
        try:
            fresh = plan(scenario, self.options)
        except InvalidInputError as exc:  # e.g. a pose the scenario refuses
            self.segments.append(
                {"kind": "replan", "t": self.loop.t, "status": "invalid", "message": str(exc)}
            )
            return None
        self.segments.append(
            {"kind": "replan", "t": self.loop.t, "status": fresh.status, "message": fresh.message}
        )
        return _steps(fresh) if fresh.success else None

    def run(self, steps: list[_Step]) -> None:
        """Every segment in turn, the rest planned again after a push that fell behind."""
        queue = list(steps)
        while queue and not self.loop.out_of_time:
            step = queue.pop(0)
            if step.kind == "transit":
                if not self.transit(step):
                    self.status = "transit_blocked"
                    return
                continue
            self.push(step)
            if self.behind(step):
                fresh = self.replanned()
                if fresh is not None:
                    queue = fresh


def execute(
    plan: Plan | Reference,
    controller: str | Controller = DEFAULT_CONTROLLER,
    simulator: PushSimulator | None = None,
    *,
    true_model: SliderPusher | None = None,
    rate: float = 50.0,
    input_noise: float = 0.0,
    measurement_noise: Sequence[float] = (0.0, 0.0),
    seed: int | None = None,
    time_scale: float = 1.0,
    max_duration: float | None = None,
    replan: bool | None = None,
    tolerance: GoalTolerance | None = None,
    options: PlannerOptions | None = None,
) -> Execution:
    """Execute a plan in a simulator under a controller, segment by segment.

    Parameters
    ----------
    plan : Plan or Reference
        A successful plan (:func:`flatpush.planning.planner.plan`), of one push or with
        face switches; or the :class:`Reference` of one push on face 0.
    controller : str or Controller
        A name of :data:`~flatpush.execution.controllers.CONTROLLER_NAMES` or an instance;
        it runs every push.
    simulator : PushSimulator, optional
        By default a :class:`~flatpush.execution.base.ModelSimulator` of ``true_model``,
        which pushes any face of the slider.
    true_model : SliderPusher, optional
        The simulated slider in its body frame when it differs from the plan's (model
        mismatch); only used without ``simulator``.
    rate : float
        Measurement and control rate [Hz].
    input_noise : float
        Standard deviation of the Gaussian noise added to ``v_p`` [m/s] and ``omega_p``
        [rad/s], drawn once per control period (0 for none).
    measurement_noise : (float, float)
        Standard deviations of the measured slider position [m] and heading [rad].
    seed : int, optional
        Seed of the noise.
    time_scale : float
        Run every push slower by this factor in (0, 1] (:meth:`Reference.retimed`): the
        same path with every input scaled by it, which leaves feedback a margin of
        ``1 - scale`` on the velocity limits and about ``1 - scale^2`` on the acceleration
        limits. Applies to every controller, open loop included. 1 (the default) runs the
        plan as planned: a plan made with margins
        (:func:`~flatpush.execution.setup.execution_scenario`) already leaves feedback its
        share of every limit.
    max_duration : float, optional
        Stop after this time [s] at the latest; by default the controllers decide, within
        ``4 T + 10 s`` of each push.
    replan : bool, optional
        Plan the rest again after a push that fell behind (see the module notes); by
        default for every controller but open loop. Ignored for a :class:`Reference`,
        which has no plan to replan.
    tolerance : GoalTolerance, optional
        How far off its end pose a push counts as behind (also ignored for a
        :class:`Reference`).
    options : PlannerOptions, optional
        The planner's options of those replans (its defaults if not given).

    Returns
    -------
    Execution

    Examples
    --------
    >>> from flatpush.paths import example_path
    >>> from flatpush.limits import Limits
    >>> from flatpush.timing import trapezoidal_speed
    >>> p = example_path(1)
    >>> m = SliderPusher(1.0, 1.0, 0.2)
    >>> ref = Reference(m, p, trapezoidal_speed(p, 20.0), Limits(2.0, 2.0), n_table=401)
    >>> run = execute(ref, "tvlqr", rate=10.0, input_noise=0.05, seed=1)
    >>> run.metrics.final_position_error < 0.01
    True
    """
    from ..planning.result import Plan

    if isinstance(plan, Reference):
        reference, whole = plan, None
    elif isinstance(plan, Plan):
        if not plan.success or plan.trajectory is None:
            raise InvalidInputError(f"plan: expected a successful plan, got status '{plan.status}'")
        if plan.scenario.pusher.limits.is_holonomic:
            raise InvalidInputError(
                "pusher.drive: expected 'unicycle' for execution (the controllers command a "
                "unicycle's speed and turn rate), got 'holonomic'"
            )
        reference, whole = None, plan
    else:
        raise InvalidInputError(f"plan: expected a Plan or a Reference, got {plan!r}")
    ctrl = _controller(controller)
    hz = check_positive("rate", rate)
    noise = _noise(input_noise, measurement_noise, seed)
    t_stop = float("inf") if max_duration is None else check_positive("max_duration", max_duration)
    if true_model is not None and not isinstance(true_model, SliderPusher):
        raise InvalidInputError(f"true_model: expected a SliderPusher, got {true_model!r}")
    if simulator is not None and not isinstance(simulator, PushSimulator):
        raise InvalidInputError(f"simulator: expected a PushSimulator, got {simulator!r}")
    dt = 1.0 / hz
    if reference is not None:  # one push on face 0: the reference alone
        reference = reference.retimed(time_scale)
        sim = simulator or ModelSimulator(true_model if true_model is not None else reference.model)
        start = reference.states[0]
        sim.reset(start[:4], start[[4, 5, 6]])
        run = _Run(_Loop(sim, dt, noise, t_stop), ctrl, None, time_scale, GoalTolerance(), False)
        run.run([_Step("push", _Face.of(0, 0.0, reference.model), reference=reference)])
        run.loop.finish(run.last_face)
        return _execution_of(run, reference, PlannedMotion.of_reference(reference), one_push=True)
    assert whole is not None and whole.trajectory is not None
    scenario = whole.scenario
    sim = simulator or ModelSimulator(true_model if true_model is not None else scenario.body_model())
    first = whole.trajectory.states[0]
    sim.reset(np.nan_to_num(first[:4]), first[4:7])  # c is NaN where a transit starts
    run = _Run(
        _Loop(sim, dt, noise, t_stop),
        ctrl,
        scenario,
        time_scale,
        tolerance or GoalTolerance(),
        ctrl.name != "open_loop" if replan is None else bool(replan),
        options,
    )
    run.run(_steps(whole))
    run.loop.finish(run.last_face)
    reference = run.first or Reference.from_plan(whole.pushes[0] if whole.pushes else whole)
    one_push = not whole.segments and run.replans == 0
    planned = PlannedMotion.of_reference(reference) if one_push else PlannedMotion.of_plan(whole, time_scale)
    return _execution_of(run, reference, planned, one_push)


def _noise(input_noise: float, measurement_noise: Sequence[float], seed: int | None) -> _Noise:
    sigma = check_nonnegative("input_noise", input_noise)
    noise_m = tuple(measurement_noise)
    if len(noise_m) != 2:
        raise InvalidInputError(
            f"measurement_noise: expected (position sigma, heading sigma), got {measurement_noise!r}"
        )
    sig_pos = check_nonnegative("measurement_noise[0]", noise_m[0])
    sig_head = check_nonnegative("measurement_noise[1]", noise_m[1])
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise InvalidInputError(f"seed: expected an integer >= 0, got {seed!r}")
    rng_input, rng_meas = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    return _Noise(sigma, sig_pos, sig_head, rng_input, rng_meas)


def _execution_of(run: _Run, reference: Reference, planned: PlannedMotion, one_push: bool) -> Execution:
    """The run's arrays, metrics and reports; ``one_push``: a run of one push on face 0,
    measured along its reference's own path coordinate and with the simulator's count of
    detachments."""
    loop, ctrl = run.loop, run.controller
    rows = loop.rows
    col = {name: np.array(values) for name, values in zip(_Row._fields, zip(*rows, strict=True), strict=True)}
    t_arr, measured, slider, pusher_arr = col["t"], col["measured"], col["slider"], col["pusher"]
    contact, commands, applied_arr = col["contact"], col["command"], col["applied"]
    faces = col["face"].astype(np.int64)
    slider[:, 2] = np.unwrap(slider[:, 2])
    measured[:, 2] = slider[:, 2] + wrap_angle(measured[:, 2] - slider[:, 2])
    pusher_arr[:, 2] = np.unwrap(pusher_arr[:, 2])
    losses = getattr(loop.sim, "contact_losses", None)
    if isinstance(losses, (int, np.integer)) and one_push:
        n_losses = int(losses)
    else:  # detachments within pushes, from the record (a push may begin before its touch)
        n_losses = count_contact_losses(contact, within=faces >= 0)
    limits = planned.limits
    in_contact = ~np.isnan(contact[:-1])
    violations = limits.violations(commands[:-1], loop.dt, in_contact) if len(rows) > 1 else 0
    metrics = execution_metrics(
        reference if one_push else planned,
        t_arr,
        slider,
        contact_losses=n_losses,
        limit_violations=violations,
        pusher_positions=pusher_arr[:, :2],
    )
    return Execution(
        ctrl.name,
        t_arr,
        measured,
        slider,
        pusher_arr,
        contact,
        commands,
        applied_arr,
        faces,
        metrics,
        reference,
        planned,
        ctrl.report(),
        tuple(run.segments),
        run.status,
    )


def write_execution(
    execution: Execution, directory: str | os.PathLike[str], extra: dict[str, Any] | None = None
) -> list[Path]:
    """Write ``execution.csv`` and ``execution.json`` into ``directory`` (created if missing).

    Parameters
    ----------
    execution : Execution
    directory : str or path
    extra : dict, optional
        More entries for ``execution.json`` (settings, the open-loop comparison).

    Returns
    -------
    list of Path
        The files written.
    """
    out = check_output_dir("directory", directory)
    out.mkdir(parents=True, exist_ok=True)
    csv, js = out / "execution.csv", out / "execution.json"
    np.savetxt(
        csv,
        execution.as_array(),
        delimiter=",",
        header=",".join(EXECUTION_CSV_COLUMNS),
        comments="",
        fmt="%.10g",
    )
    doc = jsonable({**execution.summary(), **(extra or {})})
    with open(js, "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=2, allow_nan=False)
        fh.write("\n")
    return [csv, js]
