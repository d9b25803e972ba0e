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


def _rows_replayed(
    model: fp.SliderPusher, traj: fp.Trajectory, rows: NDArray[np.int64]
) -> tuple[float, float]:
    """The largest position and heading miss of the given rows of a table, each integrated
    by scipy under eq. (dk) to the next row's time, the inputs linear in between."""
    from scipy.integrate import solve_ivp

    from flatpush.model import dk_rates

    worst_xy = worst_theta = 0.0
    for i in rows:
        t0, t1 = float(traj.t[i]), float(traj.t[i + 1])
        u0, u1 = traj.contact_inputs[i], traj.contact_inputs[i + 1]

        def rhs(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
            u = u0 + (u1 - u0) * (t - t0) / (t1 - t0)  # noqa: B023 (called within this round)
            return np.array(dk_rates(x[2], x[3], u[0], u[1], model.beta, model.alpha))

        end = solve_ivp(rhs, (t0, t1), traj.slider_states[i], rtol=1e-11, atol=1e-13).y[:, -1]
        worst_xy = max(worst_xy, float(np.hypot(*(end[:2] - traj.slider_states[i + 1, :2]))))
        worst_theta = max(worst_theta, abs(float(end[2] - traj.theta_s[i + 1])))
    return worst_xy, worst_theta


@pytest.fixture
def rows_replayed() -> Callable[[fp.SliderPusher, fp.Trajectory, NDArray[np.int64]], tuple[float, float]]:
    """Replays rows of a table under eq. (dk) with scipy, apart from :mod:`flatpush.replay`:
    ``rows_replayed(model, trajectory, rows) -> (position miss [m], heading miss [rad])``."""
    return _rows_replayed
