"""Planning collision-free, time-optimal pushes: scenarios, routes and the two-step planner."""

from __future__ import annotations

from .guesses import InitialGuess, initial_guesses
from .options import PlannerOptions
from .planner import Plan, plan
from .scenario import Scenario, default_scenario, load_scenario, parse_scenario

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
]
