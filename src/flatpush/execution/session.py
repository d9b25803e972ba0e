"""An execution as ``flatpush execute`` runs it: the plan open loop and with a controller.

:func:`execute_plan` runs a plan (of one push, or switching faces) in fresh simulators,
open loop first (unless the controller is open loop itself), then with the chosen
controller under the same input noise, and judges the controlled run against the
scenario's goal. The command line and ``flatpush batch`` both run it, so their
``execution.json`` files hold the same entries.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ..model import SliderPusher
from .base import ModelSimulator, PushSimulator
from .execute import Execution, execute
from .reference import Reference
from .registry import DEFAULT_CONTROLLER
from .verdict import GoalTolerance, Verdict, judge

if TYPE_CHECKING:
    from ..planning.result import Plan
    from ..scenario import Scenario
    from .mujoco_sim import MujocoSimulator

__all__ = ["SIMULATOR_NAMES", "ExecutionSession", "ExecutionSettings", "execute_plan"]

#: The simulators an execution can run in.
SIMULATOR_NAMES = ("model", "mujoco")


@dataclass(frozen=True)
class ExecutionSettings:
    """What to run: the controller, the simulator and the run's conditions.

    The defaults are those of ``flatpush execute``.

    Attributes
    ----------
    controller : str
        One of :data:`~flatpush.execution.CONTROLLER_NAMES`.
    simulator : str
        ``'model'`` (the quasi-static model) or ``'mujoco'`` (the physics engine).
    rate : float
        Measurement and control rate [Hz].
    input_noise : float
        Standard deviation of the noise on ``v_p`` and ``omega_p`` per control period.
    seed : int or None
        Seed of the noise.
    time_scale : float
        Factor in (0, 1] by which the plan runs slower.
    tolerance : GoalTolerance
        What counts as reaching the goal.
    true_beta : str, float or None
        Geometric factor of the simulated slider (model simulator only); None for the plan's.
    true_friction : float
        Friction coefficient mu of the simulated pusher-slider contact, in either simulator;
        0 for the frictionless contact that plans assume.
    """

    controller: str = DEFAULT_CONTROLLER
    simulator: str = "model"
    rate: float = 50.0
    input_noise: float = 0.0
    seed: int | None = None
    time_scale: float = 1.0
    tolerance: GoalTolerance = field(default_factory=GoalTolerance)
    true_beta: str | float | None = None
    true_friction: float = 0.0


@dataclass(frozen=True, eq=False)
class ExecutionSession:
    """The runs of :func:`execute_plan` and what ``execution.json`` says of them.

    Attributes
    ----------
    runs : tuple of Execution
        The open-loop run first where it was made for comparison, the controlled run last.
    verdict : Verdict
        The controlled run against the goal.
    record : dict
        The entries of ``execution.json`` beyond the run's own summary: the verdict, the
        settings, the open-loop metrics and MuJoCo's obstacle contact count where they apply.
    settings : ExecutionSettings
        What ran.
    simulator : MujocoSimulator or None
        The MuJoCo simulator of the controlled run (for its rendering), None for the model's.
    """

    runs: tuple[Execution, ...]
    verdict: Verdict
    record: dict[str, Any]
    settings: ExecutionSettings
    simulator: MujocoSimulator | None = None

    @property
    def main(self) -> Execution:
        """The controlled run."""
        return self.runs[-1]


def _with_beta(scenario: Scenario, beta: str | float) -> SliderPusher:
    """The scenario's slider in its body frame, with another geometric factor."""
    body = scenario.body_model()
    if not scenario.slider.is_polygon:
        return SliderPusher(body.width, body.length, body.pusher_radius, beta)
    value, kind = scenario.slider.shape.beta(beta)
    return SliderPusher.from_outline(
        body.vertices, body.contact_range, body.pusher_radius, value, kind, body.parts
    )


def execute_plan(plan: Plan | Reference, scenario: Scenario, settings: ExecutionSettings) -> ExecutionSession:
    """Run ``plan`` open loop and with ``settings.controller``, each in a fresh simulator.

    Parameters
    ----------
    plan : Plan or Reference
        The plan to follow, of one push or switching faces; or the reference of one push
        on face 0 (:meth:`~flatpush.execution.Reference.from_plan`).
    scenario : Scenario
        The plan's scenario: its obstacles for MuJoCo's world, its goal for the verdict.
    settings : ExecutionSettings

    Returns
    -------
    ExecutionSession

    Raises
    ------
    ImportError
        With ``simulator='mujoco'`` when MuJoCo is not installed.
    """
    made: list[MujocoSimulator] = []
    simulator: Callable[[], PushSimulator]
    body = scenario.body_model()
    true_model = body
    if settings.simulator == "mujoco":
        from .mujoco_sim import MujocoSimulator

        def simulator() -> PushSimulator:
            made.append(MujocoSimulator(scenario, contact_friction=settings.true_friction))
            return made[-1]
    else:
        if settings.true_beta is not None:
            true_model = _with_beta(scenario, settings.true_beta)

        def simulator() -> PushSimulator:
            return ModelSimulator(true_model, friction=settings.true_friction)

    common: dict[str, Any] = {
        "rate": settings.rate,
        "input_noise": settings.input_noise,
        "seed": settings.seed,
        "time_scale": settings.time_scale,
        "tolerance": settings.tolerance,
    }
    runs = []
    if settings.controller != "open_loop":
        runs.append(execute(plan, "open_loop", simulator(), **common))
    runs.append(execute(plan, settings.controller, simulator(), **common))
    verdict = judge(runs[-1], scenario.goal, body.width, body.length, settings.tolerance)
    record: dict[str, Any] = {
        **verdict.to_dict(),
        "settings": {
            "simulator": settings.simulator,
            "rate": settings.rate,
            "input_noise": settings.input_noise,
            "seed": settings.seed,
            "time_scale": settings.time_scale,
            "plan_T": plan.T,
            "margins": {"contact": scenario.margins.contact, "limits": scenario.margins.limits},
            "beta_plan": body.beta,
            "beta_true": None if settings.simulator != "model" else true_model.beta,
            "friction_true": settings.true_friction,
        },
    }
    if len(runs) == 2:
        record["open_loop"] = runs[0].metrics.to_dict()
    if made:  # MuJoCo's own count: physics substeps with a slider or pusher contact on an obstacle
        record["mujoco_obstacle_contact_steps"] = made[-1].obstacle_contacts()
    return ExecutionSession(tuple(runs), verdict, record, settings, made[-1] if made else None)
