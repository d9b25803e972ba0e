"""The run object that carries a plan's deadline, progress, stage timer and statistics."""

from __future__ import annotations

from dataclasses import replace
from unittest import mock

import pytest

from flatpush.planning import clock
from flatpush.planning.options import PlannerOptions
from flatpush.planning.run import PlanRun
from flatpush.scenario import default_scenario


class _Clock:
    """A clock that a test advances by hand."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _run(fake: _Clock, time_limit: float = 10.0) -> PlanRun:
    scenario = default_scenario()
    lines: list[str] = []
    with mock.patch.object(clock, "now", fake):
        return PlanRun(scenario, scenario.model(), PlannerOptions(time_limit=time_limit), lines.append)


def test_a_stage_records_its_wall_time_even_where_it_raises() -> None:
    fake = _Clock()
    run = _run(fake)
    assert run.t_start == 100.0 and run.deadline == 110.0
    with mock.patch.object(clock, "now", fake):
        with run.stage("wall_time_routes"):
            fake.t += 1.5
        record: dict[str, float] = {}
        with pytest.raises(RuntimeError), run.timed_into(record):
            fake.t += 0.25
            raise RuntimeError("step 1 broke")
        assert run.stats == {"wall_time_routes": 1.5} and record == {"wall_time": 0.25}
        assert run.elapsed() == 1.75 and run.elapsed(since=101.0) == 0.75


def test_the_time_limit_and_an_earlier_cutoff_end_the_run() -> None:
    fake = _Clock()
    run = _run(fake, time_limit=10.0)
    with mock.patch.object(clock, "now", fake):
        short = replace(run, cutoff=104.0)
        late = replace(run, cutoff=200.0)  # a cutoff past the time limit does not extend it
        assert (short.deadline, late.deadline) == (104.0, 110.0)
        fake.t = 105.0
        assert short.late() and not run.late() and not late.late()
        fake.t = 110.5
        assert run.late() and late.late()
        with short.stage("wall_time_timing"):
            pass
        assert run.stats is short.stats and "wall_time_timing" in run.stats
