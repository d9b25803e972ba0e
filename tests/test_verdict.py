"""The verdict of an execution: each status from the record it describes, the tolerances,
and the command line's status line and exit code 4."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from flatpush.cli import main
from flatpush.errors import InvalidInputError
from flatpush.execution import STATUSES, Execution, GoalTolerance, Reference, RunStatus, execute, judge
from flatpush.planning import Plan, default_scenario, plan
from flatpush.planning.result import PlanStatus
from flatpush.scenario import Pose

SCENARIO = str(Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "two-blocks.yaml")


@pytest.fixture(scope="module")
def default_plan() -> Plan:
    return plan(default_scenario()).raise_if_failed()


@pytest.fixture(scope="module")
def run(default_plan: Plan) -> Execution:
    return execute(Reference.from_plan(default_plan), "hybrid")


def _judge(run: Execution, plan: Plan, **kwargs: object) -> str:
    s = plan.scenario
    return judge(run, s.goal, s.slider.width, s.slider.length, **kwargs).status  # type: ignore[arg-type]


def test_the_default_run_reaches_its_goal(run: Execution, default_plan: Plan) -> None:
    s = default_plan.scenario
    verdict = judge(run, s.goal, s.slider.width, s.slider.length)
    final = run.slider[-1]
    assert verdict.status == "reached" and verdict.reached
    assert verdict.position_error == pytest.approx(np.hypot(final[0] - s.goal.x, final[1] - s.goal.y))
    assert verdict.position_tolerance == pytest.approx(0.05 * min(s.slider.width, s.slider.length))
    assert "m from the goal" in verdict.reason


def test_a_tighter_tolerance_or_a_goal_heading_can_refuse_it(run: Execution, default_plan: Plan) -> None:
    s = default_plan.scenario
    verdict = judge(run, s.goal, s.slider.width, s.slider.length)
    tight = GoalTolerance(position=0.5 * verdict.position_error)
    assert _judge(run, default_plan, tolerance=tight) != "reached"
    turned = Pose(s.goal.x, s.goal.y, heading=float(run.slider[-1, 2]) + 0.5)
    assert judge(run, turned, s.slider.width, s.slider.length).status != "reached"
    kept = Pose(s.goal.x, s.goal.y, heading=float(run.slider[-1, 2]) + 0.01)
    assert judge(run, kept, s.slider.width, s.slider.length).status == "reached"


def _far(run: Execution, moving: bool) -> Execution:
    """The run's record moved 3 m away from the goal: as it was (still moving at the end),
    or with the slider held where it was a second before the end (at rest)."""
    slider = run.slider.copy()
    slider[:, 0] -= 3.0
    if not moving:
        last = run.t > run.t[-1] - 1.0
        slider[last] = slider[np.argmax(last)]
    return replace(run, slider=slider)


def test_stalled_timeout_contact_lost_and_collided(run: Execution, default_plan: Plan) -> None:
    assert _judge(_far(run, moving=False), default_plan) == "stalled"
    assert _judge(_far(run, moving=True), default_plan) == "timeout"
    contact = run.contact.copy()
    contact[-5:] = np.nan
    assert _judge(replace(_far(run, moving=False), contact=contact), default_plan) == "contact_lost"
    touched = replace(run, metrics=replace(run.metrics, obstacle_contacts=3))
    assert _judge(touched, default_plan) == "collided"


def test_statuses_are_run_statuses_and_an_unknown_one_is_refused(run: Execution, default_plan: Plan) -> None:
    s = default_plan.scenario
    verdict = judge(run, s.goal, s.slider.width, s.slider.length)
    assert verdict.status is RunStatus.REACHED and verdict.to_dict()["status"] == "reached"
    assert json.loads(json.dumps(verdict.to_dict()))["status"] == "reached"
    assert tuple(RunStatus) == tuple(map(RunStatus, STATUSES)) and "transit_blocked" in STATUSES
    assert replace(verdict, status="stalled").status is RunStatus.STALLED  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"^status: expected one of reached, .*got 'lost'"):
        replace(verdict, status="lost")  # type: ignore[arg-type]


def test_a_plan_s_status_is_a_plan_status_and_an_unknown_one_is_refused(
    default_plan: Plan, tmp_path: Path
) -> None:
    assert default_plan.status is PlanStatus.SUCCESS
    default_plan.save(tmp_path / "plan")
    assert json.loads((tmp_path / "plan" / "plan.json").read_text(encoding="utf-8"))["status"] == "success"
    assert Plan.load(tmp_path / "plan").status is PlanStatus.SUCCESS
    assert Plan(False, "no_route", "", float("inf"), default_plan.scenario).status is PlanStatus.NO_ROUTE  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"^status: expected one of success, .*got 'done'"):
        Plan(True, "done", "", 1.0, default_plan.scenario)  # type: ignore[arg-type]


def test_bad_tolerances_are_refused() -> None:
    with pytest.raises(InvalidInputError, match="goal tolerance: expected a finite number > 0"):
        GoalTolerance(position=0.0)
    with pytest.raises(InvalidInputError, match="heading tolerance: expected a finite number > 0"):
        GoalTolerance(heading=-1.0)


def test_cli_reports_the_status_and_exits_4_short_of_the_goal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["execute", SCENARIO, "-o", str(out)]) == 0
    doc = json.loads((out / "execution.json").read_text())
    assert doc["status"] == "reached" and doc["goal_position_error"] <= doc["goal_tolerance"]
    assert "status: reached" in capsys.readouterr().err
    short = tmp_path / "short"
    tolerance = 0.5 * doc["goal_position_error"]
    assert main(["execute", SCENARIO, "-o", str(short), "--goal-tolerance", str(tolerance)]) == 4
    err = capsys.readouterr().err
    doc = json.loads((short / "execution.json").read_text())
    assert doc["status"] != "reached" and f"status: {doc['status']}: " in err
    assert main(["execute", SCENARIO, "-o", str(tmp_path / "x"), "--goal-tolerance", "-1"]) == 2
    assert not (tmp_path / "x").exists()
