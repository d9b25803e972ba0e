"""Stand-ins for the planner's clock (:func:`flatpush.planning.clock.now`): budgets that
run out at a chosen point, whatever the machine's speed or load."""

from __future__ import annotations


class TickingClock:
    """A clock that advances by ``step`` seconds at each reading."""

    def __init__(self, step: float) -> None:
        self.t, self.step = 0.0, step

    def __call__(self) -> float:
        self.t += self.step
        return self.t


class StoppedClock:
    """A clock that stands still until a test moves it (``clock.t += ...``)."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t
