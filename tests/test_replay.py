"""trajectory.csv reproduces its own motion: rows replayed under eq. (dk) land on the next.

The replay error of :mod:`flatpush.replay` is checked against scipy's integration of the
same rows; the planner's default rows keep it within the tolerances on plans with and
without acceleration limits and on plans that switch faces; a user's coarse rows are
written as asked, with the miss reported and warned of.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import flatpush as fp
from flatpush.cli import main
from flatpush.errors import InvalidInputError
from flatpush.replay import HEADING_TOLERANCE, MIN_ROWS, POSITION_TOLERANCE, replay_error
from flatpush.scenario.fields import random_field
from flatpush.trajectory import Sampling

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenarios"


@pytest.fixture(scope="module")
def field_plan() -> fp.Plan:
    """A random field without acceleration limits: the plan starts and stops at full speed."""
    return fp.plan(random_field(6, seed=3))


def test_the_replay_error_is_scipys(field_plan: fp.Plan, rows_replayed: Any) -> None:
    """On 401 coarse rows (misses far above round-off), the vectorised replay agrees with
    scipy's integration of every row to 1%."""
    model = field_plan.scenario.model()
    assert field_plan.path is not None and field_plan.time_law is not None
    traj = fp.trajectory_from_path(model, field_plan.path, field_plan.time_law, n=401)
    ours = replay_error(model, traj.t, traj.states, traj.inputs)
    xy, theta = rows_replayed(model, traj, np.arange(traj.t.size - 1))
    assert ours.position == pytest.approx(xy, rel=1e-2)
    assert ours.heading == pytest.approx(theta, rel=1e-2)
    assert not ours.ok and ours.ratio > 1.0


def test_the_default_rows_replay_within_the_tolerances(field_plan: fp.Plan, rows_replayed: Any) -> None:
    traj = field_plan.trajectory
    assert traj is not None and field_plan.verification is not None
    (entry,) = field_plan.verification.replay
    assert entry.face == 0 and entry.error.ok and entry.error.rows == traj.t.size >= MIN_ROWS
    # uniform in time, but for a row at the end of the start's ramp and one at the stop's
    steps = np.diff(traj.t)
    assert np.sum(~np.isclose(steps, np.median(steps), rtol=1e-6)) <= 4
    model = field_plan.scenario.model()
    every = np.unique(np.r_[0 : traj.t.size - 1 : 7, 0, 1, traj.t.size - 3, traj.t.size - 2])
    xy, theta = rows_replayed(model, traj, every)
    assert xy <= POSITION_TOLERANCE * max(model.width, model.length) and theta <= HEADING_TOLERANCE


@pytest.mark.parametrize("name", ["accel-limits", "pentagon-half-turn"])
def test_every_push_of_a_plan_replays_within_the_tolerances(name: str, rows_replayed: Any) -> None:
    plan = fp.plan(fp.load_scenario(EXAMPLES / f"{name}.yaml"))
    assert plan.success and plan.verification is not None and plan.trajectory is not None
    pushes = [s for s in plan.all_segments if s.kind == "push"]
    replay = plan.verification.replay
    assert [r.face for r in replay] == [s.face for s in pushes]
    assert all(r.error.ok for r in replay)
    # independently: the rows of each push, in its face's frame, replayed by scipy
    shape, traj = plan.scenario.slider.shape, plan.trajectory
    for seg, push in zip(pushes, plan.pushes or (plan,), strict=True):
        rows = np.flatnonzero((traj.faces == seg.face) & (traj.t >= seg.t_start) & (traj.t <= seg.t_end))
        states = traj.states[rows].copy()
        states[:, 2] += shape.face(seg.face).psi
        part = fp.Trajectory(traj.t[rows], states, traj.inputs[rows])
        model = push.scenario.model()
        xy, theta = rows_replayed(model, part, np.arange(0, rows.size - 1, 5))
        assert xy <= POSITION_TOLERANCE * max(model.width, model.length) and theta <= HEADING_TOLERANCE


def test_rows_at_a_rate_or_a_number_as_asked() -> None:
    np.testing.assert_allclose(Sampling(rate=10.0).times(1.05), [*np.arange(11) / 10, 1.05])
    np.testing.assert_allclose(Sampling(rate=20.0).times(1.0), np.arange(21) / 20)
    np.testing.assert_allclose(Sampling(rows=5).times(2.0), [0.0, 0.5, 1.0, 1.5, 2.0])
    with pytest.raises(InvalidInputError, match="not both"):
        Sampling(rate=1.0, rows=5)
    with pytest.raises(InvalidInputError, match=r"PlannerOptions\.n_samples, sample_rate"):
        fp.PlannerOptions(n_samples=5, sample_rate=1.0)
    with pytest.raises(InvalidInputError, match=r"PlannerOptions.n_samples: expected an integer >= 2"):
        fp.PlannerOptions(n_samples=1)


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def test_cli_rate_writes_those_rows_and_warns_by_how_much(tmp_path: Path) -> None:
    out = tmp_path / "coarse"
    code, _, err = _run(
        ["plan", str(EXAMPLES / "two-blocks.yaml"), "-o", str(out), "--no-plots", "--rate", "50"]
    )
    assert code == 0, err
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    doc = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    np.testing.assert_allclose(table[:-1, 0], np.arange(table.shape[0] - 1) / 50, atol=1e-9)
    assert table[-1, 0] == pytest.approx(doc["T"])
    (entry,) = doc["verification"]["replay"]
    assert not entry["ok"] and entry["rows"] == table.shape[0]
    times = entry["position_error"] / entry["position_tolerance"]
    assert err.startswith("warning: trajectory.csv at 50 Hz") and f"{times:.3g}x" in err
    code, _, err = _run(
        [
            "plan",
            str(EXAMPLES / "two-blocks.yaml"),
            "-o",
            str(tmp_path / "n"),
            "--no-plots",
            "--samples",
            "3001",
        ]
    )
    assert (
        code == 0
        and np.loadtxt(tmp_path / "n" / "trajectory.csv", delimiter=",", skiprows=1).shape[0] == 3001
    )


@pytest.mark.parametrize(
    ("flags", "needle"),
    [
        (["--rate", "0"], "argument --rate: expected a finite number of Hz > 0, got '0'"),
        (["--samples", "1"], "argument --samples: expected an integer >= 2, got '1'"),
        (["--rate", "5", "--samples", "9"], "not allowed with argument"),
    ],
)
def test_cli_refuses_bad_rows_and_writes_nothing(tmp_path: Path, flags: list[str], needle: str) -> None:
    out = tmp_path / "x"
    code, stdout, err = _run(["plan", str(EXAMPLES / "two-blocks.yaml"), "-o", str(out), *flags])
    assert code == 2 and needle in err and "Traceback" not in err and not out.exists() and stdout == ""
