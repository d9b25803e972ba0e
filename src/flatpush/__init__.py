"""flatpush: planning and executing pushing manipulation with differential flatness.

A disk-shaped pusher, driven as a unicycle, pushes a rectangular slider across the plane
through a frictionless contact; the quasi-static model (Lefebvre et al., eq. (dk)) is
differentially flat in the slider position, which flatpush uses to plan fast,
collision-free pushes.

Names load their modules on first use, so ``import flatpush`` is quick.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ._lazy import lazy_package
from ._version import __version__
from .errors import FlatpushError, InfeasibleError, InvalidInputError, SolverError

if TYPE_CHECKING:
    from .batching import batch
    from .flatness import (
        INPUT_NAMES,
        STATE_NAMES,
        flat_from_states,
        states_inputs_along_path,
        states_inputs_from_flat,
    )
    from .geometry import beta_limit_surface, beta_uniform
    from .limits import Limits
    from .model import SliderPusher
    from .paths import BSplinePath, FlatPath, TrigonometricPath, example_path, figure_eight_path
    from .planning import Plan, PlannerOptions, Scenario, load_scenario, plan, replan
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


_LAZY = {
    "BSplinePath": ".paths",
    "FlatPath": ".paths",
    "INPUT_NAMES": ".flatness",
    "InputSignal": ".simulate",
    "Limits": ".limits",
    "Plan": ".planning",
    "PlannerOptions": ".planning",
    "STATE_NAMES": ".flatness",
    "Scenario": ".planning",
    "SimulationResult": ".simulate",
    "SliderPusher": ".model",
    "TimeLaw": ".timing",
    "Trajectory": ".trajectory",
    "TrigonometricPath": ".paths",
    "batch": ".batching",
    "beta_from_points": ".pressure",
    "beta_from_pressure": ".pressure",
    "beta_limit_surface": ".geometry",
    "beta_uniform": ".geometry",
    "constant_speed": ".timing",
    "curvature_speed": ".timing",
    "example_path": ".paths",
    "figure_eight_path": ".paths",
    "flat_from_states": ".flatness",
    "load_scenario": ".planning",
    "maxent_pressure": ".pressure",
    "path_time": ".timing",
    "piecewise_z": ".timing",
    "plan": ".planning",
    "replan": ".planning",
    "simulate": ".simulate",
    "simulate_pusher": ".simulate",
    "speed_profile": ".timing",
    "states_inputs_along_path": ".flatness",
    "states_inputs_from_flat": ".flatness",
    "trajectory_from_path": ".trajectory",
    "trapezoidal_speed": ".timing",
}

lazy_package(__name__, _LAZY)

__all__ = [
    "INPUT_NAMES",
    "STATE_NAMES",
    "BSplinePath",
    "FlatPath",
    "FlatpushError",
    "InfeasibleError",
    "InputSignal",
    "InvalidInputError",
    "Limits",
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
    "batch",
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
    "replan",
    "simulate",
    "simulate_pusher",
    "speed_profile",
    "states_inputs_along_path",
    "states_inputs_from_flat",
    "trajectory_from_path",
    "trapezoidal_speed",
]
