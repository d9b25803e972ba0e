"""What a plan for execution leaves to feedback: margins, and the simulator's speed range.

A time-optimal plan rides its limits: it uses nearly all of ``|c| <= a/2`` on its turns and
all of the pusher's speed and turn rate. Executed on a slider that turns otherwise than
modelled (eq. (dk) with a constant beta is a model), the controller then has no authority
left. :func:`execution_scenario` plans with :data:`DEFAULT_MARGINS` unless the scenario
(or the caller) gives its own: the contact share covers a slider whose ``beta^2`` is up to
``1 / (1 - contact)`` times the planned one (beta up to 35 % larger), the limits share
leaves the feedback a fifth of every input.

A margin on the contact range widens the slider's tightest turn, and a tight place (a
pocket to turn around in) can admit no plan with it. :func:`plan_for_execution` then
plans again with the smaller contact shares of :data:`FALLBACK_CONTACT_MARGINS`, and says
so; margins a user gives are kept as given.

In MuJoCo the push is quasi-static only below a speed (:func:`quasi_static_speed`); a plan
for MuJoCo is capped there.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ..scenario import Margins, PusherSpec, Scenario

if TYPE_CHECKING:
    from ..planning.options import PlannerOptions
    from ..planning.result import Plan

__all__ = [
    "DEFAULT_MARGINS",
    "FALLBACK_CONTACT_MARGINS",
    "QUASI_STATIC_SPEED",
    "execution_scenario",
    "plan_for_execution",
    "quasi_static_speed",
    "quasi_static_time_scale",
]

#: The margins of a plan made for execution where the scenario gives none.
DEFAULT_MARGINS = Margins(contact=0.45, limits=0.2)

#: The smaller contact shares :func:`plan_for_execution` tries, in turn, where no plan
#: keeps :data:`DEFAULT_MARGINS`' share; the limits share stays.
FALLBACK_CONTACT_MARGINS = (0.2, 0.1)

#: Plan statuses that a smaller contact margin can change: the search found no motion, or
#: ran out of time looking for one (a margin that admits no motion makes step 1 long).
_MARGIN_BOUND = frozenset(
    {"geometric_failed", "timing_failed", "no_sequence", "verification_failed", "time_limit"}
)

#: Pusher speed [m/s] below which MuJoCo's slider follows the exact quasi-static motion of
#: its supports within 2% of the path length, for the default world and a 1 m slider
#: (``bench/mujoco_study.py`` measures it); faster pushes are dynamic.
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
    if max_speed is not None and max_speed < p.limits.max_speed:
        out = out.with_pusher(PusherSpec(p.radius, replace(p.limits, max_speed=max_speed)))
    return out


def plan_for_execution(
    scenario: Scenario,
    margins: Margins | None = None,
    max_speed: float | None = None,
    options: PlannerOptions | None = None,
    refine: bool = False,
    say: Callable[[str], None] = lambda _: None,
) -> Plan:
    """A plan of ``scenario`` made for execution (:func:`execution_scenario`).

    Where neither the caller nor the scenario gives margins and no plan keeps
    :data:`DEFAULT_MARGINS`, the contact shares of :data:`FALLBACK_CONTACT_MARGINS` are
    tried in turn, each with the planner's whole ``options.time_limit``; ``say`` is told
    of each try.

    Parameters
    ----------
    scenario : Scenario
    margins : Margins, optional
        As for :func:`execution_scenario`; given (or in the scenario), they are kept.
    max_speed : float, optional
        A cap on the pusher's speed [m/s], as for :func:`execution_scenario`.
    options : PlannerOptions, optional
        The planner's options.
    refine : bool, optional
        Refine each plan (:func:`~flatpush.planning.planner.plan`'s ``refine``).
    say : callable, optional
        Receives one line per planning attempt.

    Returns
    -------
    Plan
        The first successful plan, or the last failure; its scenario holds the margins kept.
    """
    from ..planning.planner import plan

    planned = execution_scenario(scenario, margins, max_speed)
    fixed = margins is not None or scenario.margins.any
    shares = (planned.margins.contact,) if fixed else (DEFAULT_MARGINS.contact, *FALLBACK_CONTACT_MARGINS)
    result: Plan | None = None
    for share in shares:
        kept = replace(planned.margins, contact=share)
        if result is not None:
            say(f"no plan with that contact margin ({result.status}): planning again with {100 * share:g}%")
        say(
            f"planning for execution: margins of {100 * kept.contact:g}% of |c| <= a/2 and "
            f"{100 * kept.limits:g}% of every pusher limit kept for feedback"
        )
        result = plan(planned.with_margins(kept), options, refine=refine)
        if result.success or result.status not in _MARGIN_BOUND:
            break
    assert result is not None
    return result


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
