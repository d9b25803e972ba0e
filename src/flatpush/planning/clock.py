"""The planner's clock: the seconds that its wall-clock budgets and stage timings count.

Every stage of :mod:`flatpush.planning` reads the time through :func:`now`, so that the
user's time limits (``PlannerOptions.time_limit``, ``refine_time_limit``) are all measured
on one clock, and a test can stand in for it to cut a stage at a chosen point, whatever
the machine's speed.
"""

from __future__ import annotations

import time

__all__ = ["now"]


def now() -> float:
    """Seconds on a monotonic clock (:func:`time.perf_counter`)."""
    return time.perf_counter()
