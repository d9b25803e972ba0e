"""The execution loop: measure, command with a zero-order hold, disturb, step, record.

At each control instant ``t_k = k / rate`` the loop reads the simulator (the slider pose,
with optional Gaussian measurement noise, the pusher pose from odometry, whether the
pusher touches the face), asks the controller for ``(v_p, omega_p)`` (within the limits),
adds optional input noise (one Gaussian draw per control period and input, the actuator
error of the paper's Example 1, which acts on the plant and is not part of the command)
and holds the result for one period. The record holds one row per control instant, the
last one at the end with a zero command.

Noise comes from ``numpy.random.SeedSequence(seed)``: the input noise and the
measurement noise use separate streams, so executions of one plan with different
controllers but the same seed see the same input disturbance period by period.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._json import jsonable
from .._validate import check_nonnegative, check_positive
from ..errors import InvalidInputError
from ..model import SliderPusher, wrap_angle
from .base import ModelSimulator, PushSimulator
from .controllers import Controller, Measurement
from .metrics import ExecutionMetrics, count_contact_losses, execution_metrics
from .reference import Reference
from .registry import CONTROLLER_NAMES, DEFAULT_CONTROLLER, make_controller

__all__ = ["EXECUTION_CSV_COLUMNS", "Execution", "execute", "write_execution"]

#: Columns of ``execution.csv``.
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
)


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
        Measured slider poses ``(x_s, y_s, theta_s)``.
    slider : ndarray, shape (n, 3)
        True slider poses.
    pusher : ndarray, shape (n, 3)
        Pusher poses ``(x_p, y_p, theta_p)``.
    contact : ndarray, shape (n,)
        Contact offset ``c`` [m], NaN while detached.
    commands : ndarray, shape (n, 2)
        Commanded ``(v_p, omega_p)`` held from each instant to the next (zero on the last row).
    applied : ndarray, shape (n, 2)
        The inputs the pusher received: commands plus input noise.
    metrics : ExecutionMetrics
    reference : Reference
    report : dict
        The controller's own account (:meth:`Controller.report`): solve times, recoveries.
    """

    controller: str
    t: NDArray[np.float64]
    measured: NDArray[np.float64]
    slider: NDArray[np.float64]
    pusher: NDArray[np.float64]
    contact: NDArray[np.float64]
    commands: NDArray[np.float64]
    applied: NDArray[np.float64]
    metrics: ExecutionMetrics
    reference: Reference
    report: dict[str, Any] = field(default_factory=dict)

    def as_array(self) -> NDArray[np.float64]:
        """All columns of :data:`EXECUTION_CSV_COLUMNS`, shape (n, 15)."""
        return np.column_stack(
            [self.t, self.measured, self.commands, self.contact, self.slider, self.pusher, self.applied]
        )

    def summary(self) -> dict[str, Any]:
        """The JSON document of ``execution.json``: controller, settings and metrics."""
        return {"controller": self.controller, **self.metrics.to_dict(), "controller_report": self.report}


def _controller(controller: str | Controller) -> Controller:
    if isinstance(controller, Controller):
        return controller
    if isinstance(controller, str):
        return make_controller(controller)
    raise InvalidInputError(
        f"controller: expected one of {', '.join(CONTROLLER_NAMES)} or a Controller, got {controller!r}"
    )


def execute(
    reference: Reference,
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
) -> Execution:
    """Execute a planned push in a simulator under a controller.

    Parameters
    ----------
    reference : Reference
        The plan (:meth:`Reference.from_plan`).
    controller : str or Controller
        A name of :data:`~flatpush.execution.controllers.CONTROLLER_NAMES` or an instance.
    simulator : PushSimulator, optional
        By default a :class:`~flatpush.execution.base.ModelSimulator` of ``true_model``.
    true_model : SliderPusher, optional
        The simulated slider when it differs from the plan's (model mismatch); only used
        without ``simulator``.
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
        Run the plan slower by this factor in (0, 1] (:meth:`Reference.retimed`): the same
        path with every input scaled by it, which leaves feedback a margin of ``1 - scale``
        on the velocity limits and about ``1 - scale^2`` on the acceleration limits. Applies
        to every controller, open loop included. 1 (the default) runs the plan as planned:
        a plan made with margins (:func:`~flatpush.execution.setup.execution_scenario`)
        already leaves feedback its share of every limit.
    max_duration : float, optional
        Stop after this time [s] at the latest; by default the controller decides (the
        planned T for open loop and TV-LQR, at most ``2 T + 1 s`` for the re-timing
        flatness controller).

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
    if not isinstance(reference, Reference):
        raise InvalidInputError(f"reference: expected a Reference, got {reference!r}")
    reference = reference.retimed(time_scale)
    ctrl = _controller(controller)
    hz = check_positive("rate", rate)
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
    t_stop = float("inf") if max_duration is None else check_positive("max_duration", max_duration)
    if simulator is None:
        if true_model is not None and not isinstance(true_model, SliderPusher):
            raise InvalidInputError(f"true_model: expected a SliderPusher, got {true_model!r}")
        simulator = ModelSimulator(true_model if true_model is not None else reference.model)
    elif not isinstance(simulator, PushSimulator):
        raise InvalidInputError(f"simulator: expected a PushSimulator, got {simulator!r}")

    dt = 1.0 / hz
    rng_input, rng_meas = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    start = reference.states[0]
    simulator.reset(start[:4], start[[4, 5, 6]])
    ctrl.start(reference, dt)
    hard_stop = 4.0 * reference.T + 10.0  # whatever the controller says
    rows: list[tuple[Any, ...]] = []
    t, k = 0.0, 0
    while True:
        true_pose = np.asarray(simulator.slider_pose(), dtype=np.float64)
        pusher = np.asarray(simulator.pusher_pose(), dtype=np.float64)
        c = simulator.contact()
        noise_pose = rng_meas.standard_normal(3) * np.array([sig_pos, sig_pos, sig_head])
        meas = Measurement(t, true_pose + noise_pose, pusher, c is not None)
        done = t >= min(t_stop, hard_stop) - 1e-9 or ctrl.finished(meas)
        cmd = np.zeros(2) if done else np.asarray(ctrl.command(meas), dtype=np.float64)
        applied = cmd + sigma * rng_input.standard_normal(2) if (sigma > 0 and not done) else cmd.copy()
        rows.append((t, meas.slider_pose, true_pose, pusher, np.nan if c is None else float(c), cmd, applied))
        if done:
            break
        simulator.step(float(applied[0]), float(applied[1]), dt)
        k += 1
        t = k * dt

    t_arr = np.array([r[0] for r in rows])
    measured, slider, pusher_arr = (np.array([r[i] for r in rows]) for i in (1, 2, 3))
    contact = np.array([r[4] for r in rows])
    commands, applied_arr = np.array([r[5] for r in rows]), np.array([r[6] for r in rows])
    slider[:, 2] = np.unwrap(slider[:, 2])
    measured[:, 2] = slider[:, 2] + wrap_angle(measured[:, 2] - slider[:, 2])
    pusher_arr[:, 2] = np.unwrap(pusher_arr[:, 2])
    losses = getattr(simulator, "contact_losses", None)
    n_losses = int(losses) if isinstance(losses, (int, np.integer)) else count_contact_losses(contact)
    limits = reference.limits
    violations = limits.violations(commands[:-1], dt, ~np.isnan(contact[:-1])) if len(rows) > 1 else 0
    metrics = execution_metrics(
        reference,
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
        metrics,
        reference,
        ctrl.report(),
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
    out = Path(directory)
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
