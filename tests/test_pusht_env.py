"""``flatpush pusht`` in the environment as shipped: episodes succeed and replay to success."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gym_pusht")

from flatpush.cli import main
from flatpush.pusht.runner import RESULT_COLUMNS, read_actions, replay

pytestmark = pytest.mark.pusht


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("pusht")
    assert main(["pusht", "--seeds", "0-2", "-o", str(out), "--gif", "1"]) == 0
    return out


def test_seeds_0_to_2_succeed(run: Path) -> None:
    with (run / "results.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(RESULT_COLUMNS)
    assert [int(r["seed"]) for r in rows] == [0, 1, 2]
    for row in rows:
        assert row["success"] == "1"
        assert float(row["max_coverage"]) > 0.95
        assert 0 < int(row["steps"]) < 300


def test_each_episode_s_actions_replay_to_the_same_outcome(run: Path) -> None:
    with (run / "results.csv").open() as fh:
        rows = {int(r["seed"]): r for r in csv.DictReader(fh)}
    for seed, row in rows.items():
        actions = read_actions(run / f"seed-{seed}" / "actions.csv")
        again = replay(seed, actions)
        assert again.success
        assert again.steps == int(row["steps"])
        assert again.final_coverage == pytest.approx(float(row["final_coverage"]), abs=1e-6)


def test_the_episode_record_holds_the_observations_and_the_plans(run: Path) -> None:
    body = json.loads((run / "seed-0" / "episode.json").read_text())
    observations = np.array(body["observations"])
    assert observations.shape == (body["steps"] + 1, 5)
    assert body["plans"] and all(p["status"] in ("planned", "at_goal", "no_push") for p in body["plans"])
    assert all(
        {"face", "offset", "travel", "start", "end"} <= set(s) for p in body["plans"] for s in p["segments"]
    )
    assert (run / "seed-0" / "episode.gif").stat().st_size > 0
    assert not (run / "seed-1" / "episode.gif").exists()
    summary = (run / "summary.md").read_text()
    assert "3/3" in summary and "Diffusion Policy" in summary


@pytest.mark.parametrize("seeds", ["5-2", "a-b", "1-2-3", "-1"])
def test_bad_seeds_exit_2_and_write_nothing(
    tmp_path: Path, seeds: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["pusht", "--seeds", seeds, "-o", str(out)]) == 2
    assert "--seeds" in capsys.readouterr().err
    assert not out.exists()


def test_the_environment_moves_the_tee_as_the_model_says(run: Path) -> None:
    """The quasi-static model run on the agent's own path predicts each step's block motion."""
    from flatpush.pusht.check import step_errors

    for seed in (0, 1, 2):
        body = json.loads((run / f"seed-{seed}" / "episode.json").read_text())
        errors = step_errors(
            np.array(body["observations"]), read_actions(run / f"seed-{seed}" / "actions.csv")
        )
        assert errors.position.size > 20
        assert np.median(errors.position) < 0.1
        assert np.percentile(errors.position, 90) < 0.5
        assert np.median(errors.angle) < 2e-3
        # against steps that move the block by about 3 px
        assert np.median(errors.motion) > 1.0


def test_episodes_on_worker_processes_send_the_same_actions(run: Path, tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    from flatpush.pusht.runner import run_seeds

    results = run_seeds([2], tmp_path / "workers", workers=1, say=lambda line: None)
    assert results[0].success
    assert np.array_equal(results[0].actions, read_actions(run / "seed-2" / "actions.csv"))
