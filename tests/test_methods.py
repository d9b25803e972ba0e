"""The default planner never plans less than ``method='ipopt'``, nor slower.

A property over 100 random fields: 80 of convex obstacles between start and goal
(:func:`flatpush.scenario.fields.random_field`, one to six obstacles) and 20 goals with a
heading inside a non-convex pocket (:func:`~flatpush.scenario.fields.pocket_field`).
Wherever IPOPT's step 1 leads to a plan, the default (SCP's step 1, then IPOPT's on the
routes where SCP failed) plans too, within 1% of its duration; and its plan is checked
against the obstacles (shapely, on the rows of its table) and against eq. (dk) (each row
integrated by scipy to the next), apart from the planner's own verification.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely

import flatpush as fp
from flatpush.scenario.fields import pocket_field, random_field

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"

FIELDS = [f"random-{1 + seed % 6}-{seed}" for seed in range(80)] + [f"pocket-{seed}" for seed in range(20)]

#: The budget of each plan [s]: far beyond what any of these takes, so that no result
#: depends on the machine's speed.
TIME_LIMIT = 600.0


def _field(name: str) -> fp.Scenario:
    kind, *numbers = name.split("-")
    if kind == "pocket":
        return pocket_field(int(numbers[0]))
    return random_field(int(numbers[0]), seed=int(numbers[1]))


def _check_clear(plan: fp.Plan) -> None:
    """The slider's rectangle and the pusher's disk at every row keep the clearance."""
    assert plan.trajectory is not None
    scenario, x = plan.scenario, plan.trajectory.states
    a, b = 0.5 * scenario.slider.width, 0.5 * scenario.slider.length
    body = np.array([[-a, -b], [a, -b], [a, b], [-a, b]])
    c, s = np.cos(x[:, 2])[:, None], np.sin(x[:, 2])[:, None]
    corners = np.stack(
        [x[:, :1] + c * body[:, 0] - s * body[:, 1], x[:, 1:2] + s * body[:, 0] + c * body[:, 1]], -1
    )
    sliders, centres = shapely.polygons(corners), shapely.points(x[:, 4:6])
    slack = 1e-6 * max(a, b)
    for vertices in scenario.obstacles:
        obstacle = shapely.Polygon(vertices)
        assert not np.any(shapely.intersects(sliders, obstacle))
        assert np.min(shapely.distance(sliders, obstacle)) >= scenario.clearance - slack
        pusher = np.min(shapely.distance(centres, obstacle)) - scenario.pusher.radius
        assert pusher >= scenario.clearance - slack


def _check_rows_replay(plan: fp.Plan, rows_replayed: Any) -> None:
    """Every fifth row, integrated under eq. (dk) to the next with the inputs linear in
    between, lands on it within the replay's tolerances (1e-4 of the size, 1e-3 rad)."""
    assert plan.trajectory is not None
    model, traj = plan.scenario.model(), plan.trajectory
    rows = np.unique(np.r_[0 : traj.t.size - 1 : 5, traj.t.size - 2])
    xy, theta = rows_replayed(model, traj, rows)
    assert xy <= 1e-4 * max(model.width, model.length) and theta <= 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("name", FIELDS)
def test_the_default_plans_wherever_ipopt_does_and_no_slower(name: str, rows_replayed: Any) -> None:
    scenario = _field(name)
    ipopt = fp.plan(scenario, fp.PlannerOptions(method="ipopt", time_limit=TIME_LIMIT))
    if not ipopt.success:
        pytest.skip(f"IPOPT's step 1 plans no push here ({ipopt.status}): nothing to hold the default to")
    default = fp.plan(scenario, fp.PlannerOptions(time_limit=TIME_LIMIT))
    assert default.success, default.message
    assert default.T <= 1.01 * ipopt.T, (default.T, ipopt.T, default.stats.get("method"))
    _check_clear(default)
    _check_rows_replay(default, rows_replayed)


def test_the_pocket_of_the_example_plans_and_verifies(rows_replayed: Any) -> None:
    """Start (-3, 0), goal (2, 0) headed out of a pocket open towards the start; a 0.6 m
    box. SCP's step 1 fails on every route into it: the plan comes from IPOPT's, and says so."""
    scenario = fp.load_scenario(EXAMPLES / "pocket.yaml")
    plan = fp.plan(scenario, fp.PlannerOptions(time_limit=TIME_LIMIT))
    assert plan.success, plan.message
    assert plan.verification is not None and plan.verification.ok
    tried = plan.stats["geometric_candidates"]
    assert all(t["status"] != "converged" for t in tried if t["method"] == "scp")
    assert plan.stats["method"] == "ipopt" and "(step 1 by IPOPT" in plan.message
    _check_clear(plan)
    _check_rows_replay(plan, rows_replayed)


def test_ipopt_takes_over_the_routes_scp_fails_on(monkeypatch: pytest.MonkeyPatch) -> None:
    """SCP's step 1 made to fail on every route of two-blocks: each route is solved again by
    IPOPT, which plans the push; the plan says which method made its path."""
    from flatpush.planning import planner as planner_module

    real = planner_module.solve_shortest

    def failing(*args: Any, **kwargs: Any) -> Any:
        return replace(real(*args, **kwargs), success=False, status="infeasible")

    monkeypatch.setattr(planner_module, "solve_shortest", failing)
    plan = fp.plan(fp.load_scenario(EXAMPLES / "two-blocks.yaml"))
    assert plan.success and plan.stats["method"] == "ipopt" and "(step 1 by IPOPT" in plan.message
    methods = [t["method"] for t in plan.stats["geometric_candidates"]]
    assert "scp" in methods and methods[-1] == "ipopt" and methods.index("ipopt") > methods.index("scp")
    _check_clear(plan)
