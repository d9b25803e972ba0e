"""Shared fixtures of the core test suite: the paper's Example 1 setting and exact inputs.

The paper's examples use a = b = 1, r = 0.2 and T = 20 s. ``exact_inputs`` builds input
callables that evaluate the flat maps at the requested time (no sampling, no hold), which
is what open-loop round trips need: pushing is unstable, so sampled inputs would hide
errors in the maps behind interpolation errors.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import flatpush as fp
from flatpush.flatness import states_inputs_along_path
from flatpush.paths import FlatPath
from flatpush.timing import TimeLaw

WIDTH, LENGTH, RADIUS, T_EXAMPLE = 1.0, 1.0, 0.2, 20.0
BETAS = ("uniform", "limit_surface")


@pytest.fixture(params=BETAS)
def beta_name(request: pytest.FixtureRequest) -> str:
    """Both geometric factors of the paper, by name."""
    return request.param


@pytest.fixture
def square_model(beta_name: str) -> fp.SliderPusher:
    """The slider-pusher of Example 1 (a = b = 1, r = 0.2) under each beta."""
    return fp.SliderPusher(WIDTH, LENGTH, RADIUS, beta=beta_name)


@pytest.fixture
def rng() -> np.random.Generator:
    """A fresh, seeded generator per test (no shared module-level state)."""
    return np.random.default_rng(20240611)


@pytest.fixture
def exact_inputs() -> Callable[..., Callable[[float], NDArray[np.float64]]]:
    """Factory: ``exact_inputs(model, path, law, which)`` returns ``u(t)``.

    ``which='contact'`` gives ``(v_t, v_n)``, ``which='pusher'`` gives ``(v_p, omega_p)``,
    both from :func:`flatpush.flatness.states_inputs_along_path` at ``tau(t)``.
    """

    def make(
        model: fp.SliderPusher, path: FlatPath, law: TimeLaw, which: str = "contact"
    ) -> Callable[[float], NDArray[np.float64]]:
        cols = {"contact": slice(0, 2), "pusher": slice(2, 4)}[which]

        def u(t: float) -> NDArray[np.float64]:
            ts = np.array([t], dtype=np.float64)
            _, inputs = states_inputs_along_path(model, path.derivatives(law.tau(ts)), law.tau_dot(ts))
            return inputs[0, cols]

        return u

    return make


@pytest.fixture(scope="module")
def margined_plan() -> fp.Plan:
    """The built-in scenario planned for execution (the default margins)."""
    from flatpush.execution.setup import execution_scenario
    from flatpush.planning import default_scenario

    return fp.plan(execution_scenario(default_scenario())).raise_if_failed()


@pytest.fixture(scope="module")
def margined_ref(margined_plan: fp.Plan) -> Any:
    """The :class:`~flatpush.execution.Reference` of :func:`margined_plan`."""
    from flatpush.execution import Reference

    return Reference.from_plan(margined_plan)


class StandInClock:
    """A stand-in for the planner's clock (:func:`flatpush.planning.clock.now`): it
    advances by ``step`` seconds at each reading (0: it stands still until a test moves
    ``t``), so that a budget runs out at a chosen point, whatever the machine's load."""

    def __init__(self) -> None:
        self.t, self.step = 0.0, 0.0

    def __call__(self) -> float:
        self.t += self.step
        return self.t


@pytest.fixture
def planner_clock(monkeypatch: pytest.MonkeyPatch) -> StandInClock:
    """The planner's clock replaced, for this test, by a :class:`StandInClock`."""
    from flatpush.planning import clock

    stand_in = StandInClock()
    monkeypatch.setattr(clock, "now", stand_in)
    return stand_in
