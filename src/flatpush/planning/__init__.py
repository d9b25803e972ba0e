"""Planning collision-free, time-optimal pushes: scenarios, routes, the planner and replanning.

Names load their modules on first use (reading a scenario needs no solver).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_package

if TYPE_CHECKING:
    from .guesses import InitialGuess, initial_guesses
    from .options import PlannerOptions
    from .planner import Plan, plan
    from .replan import replan
    from .scenario import Scenario, default_scenario, load_scenario, parse_scenario

_LAZY = {
    "InitialGuess": ".guesses",
    "Plan": ".planner",
    "PlannerOptions": ".options",
    "Scenario": ".scenario",
    "default_scenario": ".scenario",
    "initial_guesses": ".guesses",
    "load_scenario": ".scenario",
    "parse_scenario": ".scenario",
    "plan": ".planner",
    "replan": ".replan",
}

lazy_package(__name__, _LAZY)

__all__ = [
    "InitialGuess",
    "Plan",
    "PlannerOptions",
    "Scenario",
    "default_scenario",
    "initial_guesses",
    "load_scenario",
    "parse_scenario",
    "plan",
    "replan",
]
