"""flatpush: planning and executing pushing manipulation with differential flatness.

A disk-shaped pusher, driven as a unicycle, pushes a rectangular slider across the plane
through a frictionless contact; the quasi-static model (Lefebvre et al., eq. (dk)) is
differentially flat in the slider position, which flatpush uses to plan fast,
collision-free pushes.
"""

from __future__ import annotations

from .errors import FlatpushError, InfeasibleError, InvalidInputError, SolverError
from .flatness import (
    INPUT_NAMES,
    STATE_NAMES,
    flat_from_states,
    states_inputs_along_path,
    states_inputs_from_flat,
)
from .geometry import beta_limit_surface, beta_uniform
from .model import SliderPusher
from .paths import BSplinePath, FlatPath, TrigonometricPath, example_path, figure_eight_path
from .planning import Plan, PlannerOptions, Scenario, load_scenario, plan
from .pressure import beta_from_points, beta_from_pressure, maxent_pressure
from .simulate import InputSignal, SimulationResult, simulate, simulate_pusher
from .timing import (
    TimeLaw,
    constant_speed,
    curvature_speed,
    path_time,
    piecewise_z,
    speed_profile,
    trapezoidal_speed,
)
from .trajectory import Trajectory, trajectory_from_path

__version__ = "0.1.0"

__all__ = [
    "INPUT_NAMES",
    "STATE_NAMES",
    "BSplinePath",
    "FlatPath",
    "FlatpushError",
    "InfeasibleError",
    "InputSignal",
    "InvalidInputError",
    "Plan",
    "PlannerOptions",
    "Scenario",
    "SimulationResult",
    "SliderPusher",
    "SolverError",
    "TimeLaw",
    "Trajectory",
    "TrigonometricPath",
    "__version__",
    "beta_from_points",
    "beta_from_pressure",
    "beta_limit_surface",
    "beta_uniform",
    "constant_speed",
    "curvature_speed",
    "example_path",
    "figure_eight_path",
    "flat_from_states",
    "load_scenario",
    "maxent_pressure",
    "path_time",
    "piecewise_z",
    "plan",
    "simulate",
    "simulate_pusher",
    "speed_profile",
    "states_inputs_along_path",
    "states_inputs_from_flat",
    "trajectory_from_path",
    "trapezoidal_speed",
]
