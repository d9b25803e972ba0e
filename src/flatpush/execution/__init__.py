"""Execution of planned pushes: simulators, feedback controllers, the run loop, metrics.

>>> from flatpush.planning import plan, load_scenario  # doctest: +SKIP
>>> from flatpush.execution import execute, execution_scenario  # doctest: +SKIP
>>> scenario = execution_scenario(load_scenario("examples/scenarios/two-blocks.yaml"))  # doctest: +SKIP
>>> planned = plan(scenario)  # with margins for feedback  # doctest: +SKIP
>>> run = execute(planned, input_noise=0.05, seed=1)  # the receding-horizon controller  # doctest: +SKIP
>>> run.metrics.final_position_error  # doctest: +SKIP
"""

from __future__ import annotations

from .adaptation import BetaEstimator
from .base import ModelSimulator, PushSimulator, body_coordinates
from .controllers import (
    Controller,
    FlatnessController,
    FlatnessGains,
    HybridController,
    LQRWeights,
    Measurement,
    OpenLoop,
    TVLQRController,
)
from .execute import EXECUTION_CSV_COLUMNS, Execution, execute, write_execution
from .flat_mpc import FlatMPCController
from .metrics import ExecutionMetrics, PlannedMotion, execution_metrics
from .mpc import MPCController, MPCSettings
from .reference import Reference, ScaledTimeLaw, wrap_angle
from .registry import CONTROLLER_NAMES, DEFAULT_CONTROLLER, make_controller
from .session import SIMULATOR_NAMES, ExecutionSession, ExecutionSettings, execute_plan
from .setup import DEFAULT_MARGINS, execution_scenario, plan_for_execution, quasi_static_speed
from .verdict import STATUSES, GoalTolerance, RunStatus, Verdict, judge

__all__ = [
    "CONTROLLER_NAMES",
    "DEFAULT_CONTROLLER",
    "DEFAULT_MARGINS",
    "EXECUTION_CSV_COLUMNS",
    "SIMULATOR_NAMES",
    "STATUSES",
    "BetaEstimator",
    "Controller",
    "Execution",
    "ExecutionMetrics",
    "ExecutionSession",
    "ExecutionSettings",
    "FlatMPCController",
    "FlatnessController",
    "FlatnessGains",
    "GoalTolerance",
    "HybridController",
    "LQRWeights",
    "MPCController",
    "MPCSettings",
    "Measurement",
    "ModelSimulator",
    "OpenLoop",
    "PlannedMotion",
    "PushSimulator",
    "Reference",
    "RunStatus",
    "ScaledTimeLaw",
    "TVLQRController",
    "Verdict",
    "body_coordinates",
    "execute",
    "execute_plan",
    "execution_metrics",
    "execution_scenario",
    "judge",
    "make_controller",
    "plan_for_execution",
    "quasi_static_speed",
    "wrap_angle",
    "write_execution",
]
