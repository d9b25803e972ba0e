"""One input of a batch, as a worker runs it: plan, execute, write its folder atomically.

:func:`run_task` is what a batch submits, with the input's data (never a solver: CasADi's
objects do not pickle, and each worker builds its own). It writes the input's files into a
fresh temporary folder inside the batch's folder, its ``batch.json`` last, and only then
renames the folder into place: a worker killed mid-task leaves a temporary folder, which
the next run removes, and never a folder that looks done.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time
import uuid
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..errors import InvalidInputError
from .inputs import BatchInput
from .options import BatchOptions
from .rows import RECORD_FILE, BatchRow, exit_code_for, record_document

__all__ = ["LEFTOVER_PREFIXES", "remove_leftovers", "run_task"]

#: Prefixes of the temporary folders of tasks in a batch's folder.
LEFTOVER_PREFIXES = (".tmp-", ".old-")


def _row(
    item: BatchInput,
    status: str,
    message: str,
    T: float | None = None,
    path_length: float | None = None,
    **execution: Any,
) -> BatchRow:
    """The row of ``item``; its wall time is set when the task is done."""
    return BatchRow(
        item.scenario, status, exit_code_for(status), message, T, path_length, 0.0, item.name, **execution
    )


def _failure(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _outcome(item: BatchInput, options: BatchOptions, folder: Path) -> BatchRow:
    """Plan ``item`` (and execute the plan), writing its files into ``folder``."""
    if item.error is not None or item.data is None:
        return _row(item, "invalid_input", item.error or "no scenario")
    from ..io import write_plan_outputs
    from ..planning.planner import plan
    from ..scenario import parse_scenario

    try:
        scenario = parse_scenario(item.data, source=item.scenario)
    except InvalidInputError as exc:
        return _row(item, "invalid_input", str(exc))
    try:
        if options.execute:  # planned as `flatpush execute` plans: margins, MuJoCo's speed range
            from ..execution.setup import plan_for_execution, quasi_static_speed

            cap = None
            if options.sim == "mujoco":
                cap = quasi_static_speed(min(scenario.slider.width, scenario.slider.length))
            result = plan_for_execution(scenario, max_speed=cap, refine=options.refine)
            scenario = result.scenario
        else:
            result = plan(scenario, refine=options.refine)
    except Exception as exc:  # a failure of the planner itself: the row says what, the batch goes on
        return _row(item, "error", _failure(exc))
    if not result.success:
        return _row(item, result.status, result.message)
    write_plan_outputs(result, folder, plots=options.plots)
    if not options.execute:
        return _row(item, "success", result.message, result.T, result.path_length)
    from ..execution import ExecutionSettings, execute_plan
    from ..io import write_execution_outputs

    try:
        session = execute_plan(result, scenario, ExecutionSettings(simulator=options.sim))
    except Exception as exc:  # the plan stands; the execution's failure is reported beside it
        message = f"{result.message}; execution failed: {_failure(exc)}"
        return _row(item, "success", message, result.T, result.path_length, exec_status="error")
    write_execution_outputs(session, result, folder, plots=options.plots)
    metrics = session.main.metrics
    return _row(
        item,
        "success",
        result.message,
        result.T,
        result.path_length,
        exec_status=session.verdict.status,
        exec_final_position_error=metrics.final_position_error,
        exec_final_heading_error=metrics.final_heading_error,
        exec_duration=metrics.duration,
    )


def _fresh_folder(parent: Path, prefix: str, name: str) -> Path:
    """A new folder ``parent/<prefix><name>-<random>``, with the permissions of any folder
    made here (the umask's), since it becomes the input's folder."""
    folder = parent / f"{prefix}{name}-{uuid.uuid4().hex}"
    folder.mkdir()
    return folder


def _move_into_place(folder: Path, target: Path) -> None:
    """Rename ``folder`` to ``target``, replacing an older ``target``: a folder cannot be
    renamed onto a non-empty one, so the older one moves aside first and is removed after."""
    if not folder.is_dir():  # gone (removed as a leftover): keep whatever ``target`` holds
        raise FileNotFoundError(f"{folder}: the task's folder is gone")
    aside = _fresh_folder(target.parent, LEFTOVER_PREFIXES[1], target.name)
    try:
        for attempt in range(3):
            try:
                os.replace(folder, target)
                return
            except OSError:
                if not target.exists():
                    raise
            # an older folder, or another attempt's of the same input: move it aside, go round
            with contextlib.suppress(FileNotFoundError):
                os.replace(target, aside / str(attempt))
        raise OSError(f"{target}: cannot replace the folder, other tasks keep writing it")
    finally:
        shutil.rmtree(aside, ignore_errors=True)


def run_task(item: BatchInput, options: BatchOptions, root: str, digest: str) -> BatchRow:
    """Run one input and write its folder ``root/item.name``; the row, also in its ``batch.json``.

    Parameters
    ----------
    item : BatchInput
    options : BatchOptions
    root : str
        The batch's folder (shared by every worker).
    digest : str
        The input's digest under ``options`` (:meth:`BatchInput.digest`), for its record.

    Returns
    -------
    BatchRow
    """
    t0 = time.perf_counter()
    base = Path(root)
    folder = _fresh_folder(base, LEFTOVER_PREFIXES[0], item.name)
    try:
        row = replace(_outcome(item, options, folder), wall_s=time.perf_counter() - t0)
        with open(folder / RECORD_FILE, "w", encoding="utf-8") as fh:
            json.dump(record_document(digest, options.to_dict(), row), fh, indent=2, allow_nan=False)
            fh.write("\n")
        _move_into_place(folder, base / item.name)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return row


def remove_leftovers(root: Path) -> None:
    """Remove the temporary folders that interrupted tasks left in ``root``."""
    for entry in root.iterdir():
        if entry.name.startswith(LEFTOVER_PREFIXES) and entry.is_dir():
            shutil.rmtree(entry, ignore_errors=True)
