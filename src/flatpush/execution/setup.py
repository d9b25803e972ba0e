"""What a plan for execution leaves to feedback: margins, and the simulator's speed range.

A time-optimal plan rides its limits: it uses nearly all of ``|c| <= a/2`` on its turns and
all of the pusher's speed and turn rate. Executed on a slider that turns otherwise than
modelled (eq. (dk) with a constant beta is a model), the controller then has no authority
left. :func:`execution_scenario` plans with :data:`DEFAULT_MARGINS` unless the scenario
(or the caller) gives its own: the contact share covers a slider whose ``beta^2`` is up to
``1 / (1 - contact)`` times the planned one (beta up to 35 % larger), the limits share
leaves the feedback a fifth of every input.

In MuJoCo the push is quasi-static only below a speed (:func:`quasi_static_speed`); a plan
for MuJoCo is capped there.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..planning.scenario import Margins, PusherSpec, Scenario

if TYPE_CHECKING:
    from ..planning.result import Plan

__all__ = [
    "DEFAULT_MARGINS",
    "QUASI_STATIC_SPEED",
    "execution_scenario",
    "quasi_static_speed",
    "quasi_static_time_scale",
]

#: The margins of a plan made for execution where the scenario gives none.
DEFAULT_MARGINS = Margins(contact=0.45, limits=0.2)

#: Pusher speed [m/s] below which MuJoCo's slider follows the exact quasi-static motion of
#: its supports within 2% of the path length, for the default world and a 1 m slider, as
#: ``bench/mujoco_study.py`` measures it (the lowest over the MuJoCo versions tried); faster
#: pushes are dynamic.
QUASI_STATIC_SPEED = 0.26


def quasi_static_speed(size: float) -> float:
    """The pusher speed [m/s] below which MuJoCo's push of a slider of this size is quasi-static.

    What a push at speed ``v`` adds to the quasi-static motion is the slide after each
    change of the pushing force, ``v^2 / (2 mu g)``: kept to the same share of the
    slider's size ``size`` [m], the speed scales with ``sqrt(size)``.

    Examples
    --------
    >>> round(quasi_static_speed(1.0), 3), round(quasi_static_speed(0.09), 3)
    (0.26, 0.078)
    """
    return QUASI_STATIC_SPEED * math.sqrt(size)


def execution_scenario(
    scenario: Scenario, margins: Margins | None = None, max_speed: float | None = None
) -> Scenario:
    """The scenario to plan for execution.

    Parameters
    ----------
    scenario : Scenario
    margins : Margins, optional
        The margins; by default the scenario's, or :data:`DEFAULT_MARGINS` where it has none.
    max_speed : float, optional
        A cap on the pusher's speed [m/s] (a simulator's range), applied where lower than
        the scenario's.

    Returns
    -------
    Scenario
    """
    chosen = (
        margins if margins is not None else (scenario.margins if scenario.margins.any else DEFAULT_MARGINS)
    )
    out = scenario.with_margins(chosen)
    p = out.pusher
    if max_speed is not None and max_speed < p.max_speed:
        out = out.with_pusher(
            PusherSpec(p.radius, max_speed, p.max_turn_rate, p.max_accel, p.max_angular_accel)
        )
    return out


def quasi_static_time_scale(plan: Plan, time_scale: float = 1.0) -> float:
    """``time_scale``, lowered where the pusher would push faster than MuJoCo's
    quasi-static speed for the slider (:func:`quasi_static_speed` of its smaller side),
    so that no push of the plan exceeds it; transits push nothing and do not count."""
    body = plan.scenario.body_model()
    limit = quasi_static_speed(min(body.width, body.length))
    assert plan.trajectory is not None
    pushing = plan.trajectory.faces >= 0
    fastest = time_scale * float(np.max(np.abs(plan.trajectory.v_p[pushing]), initial=0.0))
    return time_scale if fastest <= limit * (1.0 + 1e-9) else time_scale * limit / fastest
