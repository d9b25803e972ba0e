"""Planning collision-free, time-optimal pushes: scenarios, routes and the two-step planner."""

from __future__ import annotations

from .planner import Plan, PlannerOptions, plan
from .scenario import Scenario, default_scenario, load_scenario, parse_scenario

__all__ = [
    "Plan",
    "PlannerOptions",
    "Scenario",
    "default_scenario",
    "load_scenario",
    "parse_scenario",
    "plan",
]
