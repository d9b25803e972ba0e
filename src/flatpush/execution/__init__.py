"""Execution of planned pushes: simulators, feedback controllers, the run loop, metrics.

>>> from flatpush.planning import plan, load_scenario  # doctest: +SKIP
>>> from flatpush.execution import Reference, execute  # doctest: +SKIP
>>> ref = Reference.from_plan(plan(load_scenario("examples/scenarios/two-blocks.yaml")))  # doctest: +SKIP
>>> run = execute(ref, "flatness", input_noise=0.05, seed=1)  # doctest: +SKIP
>>> run.metrics.final_position_error  # doctest: +SKIP
"""

from __future__ import annotations

from .base import ModelSimulator, PushSimulator, body_coordinates
from .controllers import (
    CONTROLLER_NAMES,
    Controller,
    FlatnessController,
    FlatnessGains,
    HybridController,
    LQRWeights,
    Measurement,
    OpenLoop,
    TVLQRController,
    make_controller,
)
from .execute import EXECUTION_CSV_COLUMNS, Execution, execute, write_execution
from .metrics import ExecutionMetrics, execution_metrics
from .reference import Reference, ScaledTimeLaw, wrap_angle
from .session import SIMULATOR_NAMES, ExecutionSession, ExecutionSettings, execute_reference
from .verdict import STATUSES, GoalTolerance, Verdict, judge

__all__ = [
    "CONTROLLER_NAMES",
    "EXECUTION_CSV_COLUMNS",
    "SIMULATOR_NAMES",
    "STATUSES",
    "Controller",
    "Execution",
    "ExecutionMetrics",
    "ExecutionSession",
    "ExecutionSettings",
    "FlatnessController",
    "FlatnessGains",
    "GoalTolerance",
    "HybridController",
    "LQRWeights",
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
    "execute_reference",
    "execution_metrics",
    "judge",
    "make_controller",
    "wrap_angle",
    "write_execution",
]
