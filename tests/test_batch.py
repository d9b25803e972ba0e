"""``flatpush batch`` and :func:`flatpush.batch`: every input once, resumable, nothing lost.

One local cluster of two worker processes (on the loopback interface) serves the module.
The main batch has 20 inputs: random fields, a scenario that plans, three invalid files and
three infeasible scenarios. The plans it writes are checked by ``bench.peers.check``, which
shares nothing with the planner's own verification. Then: a second run does nothing, a
worker killed mid-run loses nothing, Ctrl-C exits 130 and the next run resumes, and bad
command lines exit 2 and write nothing.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from bench.peers.check import check_plan

import flatpush
import flatpush.batching.inputs
from flatpush.batching import COLUMNS, EXECUTION_COLUMNS, EXTRA_MESSAGE, BatchRow, resolve_inputs, run_batch
from flatpush.batching.runner import local_cluster
from flatpush.cli import main
from flatpush.planning.result import Plan
from flatpush.scenario import load_scenario

distributed = pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "scenarios"
#: The random fields of the main batch: two obstacles each, quick to plan.
FIELDS = "random:2:0-11"


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _write_yaml(path: Path, data: dict[str, Any]) -> Path:
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def _scenarios(folder: Path) -> dict[str, tuple[int, str]]:
    """Scenario files of every kind in ``folder``; each file's name -> (exit code, status)."""
    folder.mkdir()
    shutil.copy(EXAMPLES / "two-blocks.yaml", folder)
    shutil.copy(EXAMPLES / "goal-in-obstacle.yaml", folder)
    shutil.copy(EXAMPLES / "bad-width.yaml", folder)  # slider.width: -1
    (folder / "broken.yaml").write_text("slider: {width: 1.0\n", encoding="utf-8")
    (folder / "empty.json").write_text("{}\n", encoding="utf-8")
    base = yaml.safe_load((EXAMPLES / "two-blocks.yaml").read_text(encoding="utf-8"))
    wall = dict(base, start={"x": 0.0, "y": 0.0}, goal={"x": 0.0, "y": 10.0})
    wall["workspace"] = {"xmin": -4.0, "xmax": 4.0, "ymin": -2.0, "ymax": 12.0}
    wall["obstacles"] = [[[-4, 4], [-0.25, 4], [-0.25, 5], [-4, 5]], [[0.25, 4], [4, 4], [4, 5], [0.25, 5]]]
    _write_yaml(folder / "wall.yaml", wall)
    boxed = dict(base, start={"x": 0.0, "y": 0.0}, goal={"x": 8.0, "y": 8.0})
    boxed["obstacles"] = [[[-1, -1], [1, -1], [1, 1], [-1, 1]]]
    _write_yaml(folder / "start-in-obstacle.yaml", boxed)
    return {
        "two-blocks.yaml": (0, "success"),
        "goal-in-obstacle.yaml": (3, "infeasible_goal"),
        "bad-width.yaml": (2, "invalid_input"),
        "broken.yaml": (2, "invalid_input"),
        "empty.json": (2, "invalid_input"),
        "wall.yaml": (3, "no_route"),
        "start-in-obstacle.yaml": (3, "infeasible_start"),
    }


def _files(folder: Path) -> dict[str, int]:
    """Every file under ``folder`` and its modification time [ns]."""
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    """A local cluster of two worker processes, one thread each, on the loopback interface."""
    from dask.distributed import Client

    cluster = local_cluster(2)
    with Client(cluster) as connected:
        yield connected
    cluster.close()


@pytest.fixture(scope="module")
def first(client: Any, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The main batch: 12 random fields and 8 scenario files of every outcome, on the cluster."""
    root = tmp_path_factory.mktemp("batch")
    expected = {f"random:2:{seed}": (0, "success") for seed in range(12)}
    folder = root / "scenarios"
    expected |= {str(folder / name): outcome for name, outcome in _scenarios(folder).items()}
    expected[str(ROOT / "tests" / "scenarios" / "no-obstacles.yaml")] = (0, "success")
    inputs = [FIELDS, str(folder), str(ROOT / "tests" / "scenarios" / "no-obstacles.yaml")]
    seen: list[BatchRow] = []
    report = run_batch(inputs, root / "out", scheduler=client, progress=seen.append)
    return {"report": report, "expected": expected, "inputs": inputs, "out": root / "out", "seen": seen}


# --- every input once, with the right exit code ---------------------------------------------


def test_every_input_has_one_row_with_its_exit_code(first: dict[str, Any]) -> None:
    rows = first["report"].rows
    assert len(first["expected"]) == 20
    assert [r.scenario for r in rows].count(rows[0].scenario) == 1
    assert sorted(r.scenario for r in rows) == sorted(first["expected"])
    for row in rows:
        assert (row.exit_code, row.status) == first["expected"][row.scenario], row
    assert sorted(r.scenario for r in first["seen"]) == sorted(first["expected"])  # each reported once
    assert first["report"].ran == 20 and first["report"].skipped == 0


def test_messages_say_why(first: dict[str, Any]) -> None:
    by_name = {Path(r.scenario).name: r for r in first["report"].rows}
    assert "slider.width: expected a number > 0, got -1.0" in by_name["bad-width.yaml"].message
    assert "invalid YAML" in by_name["broken.yaml"].message
    assert "missing required section" in by_name["empty.json"].message
    assert "goal is inside obstacle 0" in by_name["goal-in-obstacle.yaml"].message
    for row in first["report"].rows:
        if row.exit_code != 0:
            assert row.T is None and row.path_length is None


def test_the_table_files_hold_the_rows(first: dict[str, Any]) -> None:
    out, rows = first["out"], first["report"].rows
    table = pq.read_table(out / "results.parquet")
    assert tuple(table.column_names) == COLUMNS
    assert table.to_pylist() == [{c: r.to_dict()[c] for c in COLUMNS} for r in rows]
    lines = (out / "results.csv").read_text(encoding="utf-8").splitlines()
    assert lines[0] == ",".join(COLUMNS) and len(lines) == 21
    assert first["report"].table().equals(table)


def test_each_input_has_its_folder_and_record(first: dict[str, Any]) -> None:
    out = first["out"]
    for row in first["report"].rows:
        folder = out / row.output_dir
        names = sorted(p.name for p in folder.iterdir())
        if row.exit_code == 0:
            assert names == ["batch.json", "plan.json", "trajectory.csv"], names  # no plots by default
        else:
            assert names == ["batch.json"], names
        record = json.loads((folder / "batch.json").read_text(encoding="utf-8"))
        assert record["row"] == row.to_dict() and record["flatpush_version"] == flatpush.__version__
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary folder left


def test_written_plans_pass_the_independent_check(first: dict[str, Any]) -> None:
    """Each written plan, read back, against its own input's model and obstacles."""
    successes = [r for r in first["report"].rows if r.exit_code == 0]
    assert len(successes) == 14
    for row in successes:
        plan = Plan.load(first["out"] / row.output_dir)
        if row.scenario.startswith("random:"):
            from flatpush.scenario.fields import random_field

            _, n, seed = row.scenario.split(":")
            scenario = random_field(int(n), int(seed))
        else:
            scenario = load_scenario(row.scenario)
        assert plan.scenario == scenario
        report = check_plan(plan)
        assert report.ok, [c for c in report.checks if not c.ok]
        assert plan.T == pytest.approx(row.T, rel=1e-12) and plan.trajectory is not None
        assert plan.trajectory.t[-1] == pytest.approx(row.T, rel=1e-9)


# --- a second run does nothing -------------------------------------------------------------------


def test_a_second_run_does_nothing(first: dict[str, Any]) -> None:
    """Every record is current: no task, no connection (the scheduler's address is a dead
    port), not a file touched."""
    before = _files(first["out"])
    seen: list[BatchRow] = []
    again = run_batch(first["inputs"], first["out"], scheduler="tcp://127.0.0.1:9", progress=seen.append)
    assert seen == [] and again.ran == 0 and again.skipped == 20
    assert again.rows == first["report"].rows
    assert _files(first["out"]) == before


def test_the_cli_reruns_nothing_and_sums_up(first: dict[str, Any]) -> None:
    before = _files(first["out"])
    code, out, err = _run(["batch", *first["inputs"], "-o", str(first["out"])])
    assert code == 0, err
    assert "20 inputs: 0 run, 20 done before; success 14, invalid_input 3, " in out, out
    assert f"wrote {first['out'] / 'results.parquet'}" in out
    assert _files(first["out"]) == before


def test_a_changed_input_or_version_runs_again(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The record's digest covers the input's content and flatpush's version (invalid inputs
    need no worker)."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("slider: 1\n", encoding="utf-8")
    assert run_batch([bad], tmp_path / "out", progress=False).ran == 1
    assert run_batch([bad], tmp_path / "out", progress=False).ran == 0
    bad.write_text("slider: 2\n", encoding="utf-8")
    assert run_batch([bad], tmp_path / "out", progress=False).ran == 1
    monkeypatch.setattr(flatpush.batching.inputs, "__version__", "0.0.0-other")
    assert run_batch([bad], tmp_path / "out", progress=False).ran == 1


# --- nothing lost ---------------------------------------------------------------------------------


def test_a_folder_moves_into_place_whole(tmp_path: Path) -> None:
    """The task's folder replaces the older one; a task whose folder is gone leaves the
    older one as it was."""
    from flatpush.batching.task import _move_into_place

    for text in ("old", "new"):
        folder = tmp_path / f".tmp-{text}"
        folder.mkdir()
        (folder / "plan.json").write_text(text, encoding="utf-8")
        _move_into_place(folder, tmp_path / "a")
    with pytest.raises(FileNotFoundError):
        _move_into_place(tmp_path / ".tmp-gone", tmp_path / "a")
    assert [p.name for p in tmp_path.iterdir()] == ["a"]
    assert (tmp_path / "a" / "plan.json").read_text(encoding="utf-8") == "new"


def test_a_worker_killed_mid_run_loses_nothing(client: Any, tmp_path: Path) -> None:
    """At the first finished input, the worker busy with another is killed (SIGKILL): its
    task runs again elsewhere, and the table still has every input exactly once."""
    killed: dict[str, Any] = {}

    def kill_a_busy_worker(row: BatchRow) -> None:
        if killed:
            return
        busy = {addr: keys for addr, keys in client.processing().items() if keys}
        if not busy:
            return
        addr, keys = sorted(busy.items())[0]
        pid = client.run(os.getpid, workers=[addr])[addr]
        os.kill(pid, signal.SIGKILL)
        killed.update(pid=pid, keys=list(keys))

    report = run_batch("random:3:0-7", tmp_path / "out", scheduler=client, progress=kill_a_busy_worker)
    assert killed, "no worker was busy when the first input finished"
    assert [r.scenario for r in report.rows] == [f"random:3:{s}" for s in range(8)]
    assert all(r.status == "success" for r in report.rows), [r.message for r in report.rows]
    assert any(str(k).startswith("flatpush-batch-random-3-") for k in killed["keys"])
    table = pq.read_table(tmp_path / "out" / "results.parquet")
    assert table.column("scenario").to_pylist() == [r.scenario for r in report.rows]
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".")]


def test_ctrl_c_exits_130_and_the_next_run_resumes(client: Any, tmp_path: Path) -> None:
    """A real process on its own cluster, interrupted as a terminal does (SIGINT to its
    whole process group) once an input is done."""
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "flatpush.cli", "batch", "random:2:0-15", "-o", str(out), "--workers", "1"]
    proc = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    try:
        deadline = time.monotonic() + 90
        while not list(out.glob("*/batch.json")) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "interrupted: " in err and "run the same command again to resume" in err
    assert "Traceback" not in err, err
    done = len(list(out.glob("*/batch.json")))
    assert 1 <= done < 16
    report = run_batch("random:2:0-15", out, scheduler=client, progress=False)
    assert report.skipped == done and report.ran == 16 - done
    assert [r.scenario for r in report.rows] == [f"random:2:{s}" for s in range(16)]


# --- execution --------------------------------------------------------------------------------------


def test_execute_and_plots_add_their_files_and_columns(client: Any, tmp_path: Path) -> None:
    inputs = ["random:2:0", str(EXAMPLES / "goal-in-obstacle.yaml"), str(EXAMPLES / "box-into-slot.yaml")]
    report = run_batch(inputs, tmp_path / "out", scheduler=client, execute=True, plots=True, progress=False)
    table = pq.read_table(tmp_path / "out" / "results.parquet")
    assert tuple(table.column_names) == COLUMNS + EXECUTION_COLUMNS
    done, infeasible, switching = report.rows
    # a plan that switches faces runs too, and its path is the slider's over its pushes
    folder = tmp_path / "out" / switching.output_dir
    planned = np.loadtxt(folder / "trajectory.csv", delimiter=",", skiprows=1)
    travel = float(np.sum(np.hypot(*np.diff(planned[:, 1:3], axis=0).T)))
    assert switching.exec_status == "reached" and switching.path_length == pytest.approx(travel, rel=1e-3)
    run = np.loadtxt(folder / "execution.csv", delimiter=",", skiprows=1)
    assert set(np.unique(run[:, -1]).tolist()) == {-1.0, 3.0}
    doc = json.loads((tmp_path / "out" / done.output_dir / "execution.json").read_text(encoding="utf-8"))
    assert done.exec_status == doc["status"] == "reached"
    assert done.exec_final_position_error == doc["final_position_error"]
    assert done.exec_final_heading_error == doc["final_heading_error"]
    assert done.exec_duration == doc["duration"]
    written = sorted(p.name for p in (tmp_path / "out" / done.output_dir).iterdir())
    plan_files = ["plan.json", "plan.png", "profiles.png", "trajectory.csv"]
    assert written == sorted(["batch.json", "execution.csv", "execution.json", "execution.png", *plan_files])
    assert infeasible.exit_code == 3 and infeasible.exec_status is None


# --- the inputs and the command line ------------------------------------------------------------------


def test_inputs_count_once_and_get_distinct_folders(tmp_path: Path) -> None:
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for sub in ("a", "b"):
        shutil.copy(EXAMPLES / "two-blocks.yaml", tmp_path / sub)
    given = str(tmp_path / "a" / "two-blocks.yaml")
    items = resolve_inputs([tmp_path / "a", given, tmp_path / "b", "random:1:3", "random:1:2-3"])
    assert [i.scenario for i in items] == [
        str(tmp_path / "a" / "two-blocks.yaml"),
        str(tmp_path / "b" / "two-blocks.yaml"),
        "random:1:3",
        "random:1:2",
    ]
    names = [i.name for i in items]
    assert len(set(names)) == 4 and names[2:] == ["random-1-3", "random-1-2"]
    assert all(n.startswith("two-blocks-") for n in names[:2])
    assert items[0].content == items[1].content  # the same scenario: the same content hash


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ("random:x:1", "N_OBSTACLES: expected an integer >= 0, got 'x'"),
        ("random:4:9-2", "SEED_FROM-SEED_TO: expected SEED_FROM <= SEED_TO, got 9-2"),
        ("random:4:1-2-3", "SEED_FROM-SEED_TO: expected integers >= 0, got '1-2-3'"),
        ("random:4", "expected a generator spec random:N_OBSTACLES:SEED_FROM-SEED_TO"),
    ],
)
def test_a_bad_generator_spec_exits_2_and_writes_nothing(tmp_path: Path, spec: str, needle: str) -> None:
    out = tmp_path / "out"
    code, _, err = _run(["batch", "random:2:0", spec, "-o", str(out)])
    assert code == 2 and err.startswith(f"error: INPUTS: {spec}: ") and needle in err, err
    assert "random:N_OBSTACLES:SEED_FROM-SEED_TO" in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["no/such/file.yaml"], "INPUTS: no/such/file.yaml: no such file or folder"),
        (["random:2:0", "--sim", "model"], "--sim: only applies with --execute"),
        (["random:2:0", "--workers", "0"], "argument --workers: expected an integer >= 1, got '0'"),
        (["random:2:0", "--workers", "2", "--scheduler", "tcp://127.0.0.1:9"], "--workers: only applies"),
    ],
)
def test_bad_command_lines_exit_2_and_write_nothing(tmp_path: Path, argv: list[str], needle: str) -> None:
    out = tmp_path / "out"
    code, _, err = _run(["batch", *argv, "-o", str(out)])
    assert code == 2 and (err.startswith("error: ") or "\nerror: " in err) and needle in err, err
    assert "Traceback" not in err and not out.exists()


def test_an_empty_folder_exits_2(tmp_path: Path) -> None:
    (tmp_path / "none").mkdir()
    code, _, err = _run(["batch", str(tmp_path / "none"), "-o", str(tmp_path / "out")])
    assert code == 2 and "expected a folder with scenario files (*.yaml, *.yml, *.json), found none" in err
    assert not (tmp_path / "out").exists()


def test_without_the_extra_it_says_what_to_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import dask.distributed fails
    code, _, err = _run(["batch", "random:2:0", "-o", str(tmp_path / "out")])
    assert code == 1 and err == f"error: {EXTRA_MESSAGE}\n"  # as for a missing MuJoCo
    assert "pip install 'flatpush[batch]'" in err  # says what to install
    assert not (tmp_path / "out").exists()


def test_import_flatpush_loads_no_dask() -> None:
    code = (
        "import sys, flatpush, flatpush.cli; f = flatpush.batch; "
        "print(callable(f), any(m.split('.')[0] in ('dask', 'distributed', 'pyarrow') for m in sys.modules))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.split() == ["True", "False"]
