"""Planning collision-free, time-optimal pushes: scenarios, routes and the two-step planner."""

from __future__ import annotations

from .scenario import Scenario, load_scenario, parse_scenario

__all__ = ["Scenario", "load_scenario", "parse_scenario"]
