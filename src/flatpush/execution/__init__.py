"""Execution of planned pushes: simulators, feedback controllers, the run loop, metrics.

>>> from flatpush.planning import plan, load_scenario  # doctest: +SKIP
>>> from flatpush.execution import Reference, execute  # doctest: +SKIP
>>> ref = Reference.from_plan(plan(load_scenario("examples/scenarios/two-blocks.yaml")))  # doctest: +SKIP
>>> run = execute(ref, "flatness", input_noise=0.05, seed=1)  # doctest: +SKIP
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
from .metrics import ExecutionMetrics, execution_metrics
from .mpc import MPCController, MPCSettings
from .reference import Reference, ScaledTimeLaw, wrap_angle
from .registry import CONTROLLER_NAMES, DEFAULT_CONTROLLER, make_controller
from .verdict import STATUSES, GoalTolerance, Verdict, judge

__all__ = [
    "CONTROLLER_NAMES",
    "DEFAULT_CONTROLLER",
    "EXECUTION_CSV_COLUMNS",
    "STATUSES",
    "BetaEstimator",
    "Controller",
    "Execution",
    "ExecutionMetrics",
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
    "PushSimulator",
    "Reference",
    "ScaledTimeLaw",
    "TVLQRController",
    "Verdict",
    "body_coordinates",
    "execute",
    "execution_metrics",
    "judge",
    "make_controller",
    "wrap_angle",
    "write_execution",
]
