"""Planning collision-free, time-optimal pushes: scenarios, routes, the planner and replanning.

The public names are those of the stub ``__init__.pyi``; each loads its module on first
use (reading a scenario needs no solver).
"""

from __future__ import annotations

from .._lazy import lazy_package

__all__ = lazy_package(__name__)
