"""The rows of a batch: one per input, kept in its folder and gathered into the table.

Each input's folder holds ``batch.json``: the input's digest (content, options, flatpush's
version), the options and the input's row. The table, ``results.parquet`` and
``results.csv`` in the batch's folder, is rebuilt from those records on every run, so it
holds every input exactly once, whichever run planned it.
"""

from __future__ import annotations

import csv
import json
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._json import jsonable
from .._version import __version__

if TYPE_CHECKING:
    import pyarrow as pa

__all__ = [
    "COLUMNS",
    "EXECUTION_COLUMNS",
    "RECORD_FILE",
    "BatchRow",
    "exit_code_for",
    "read_record",
    "record_document",
    "relabelled",
    "to_table",
    "write_tables",
]

#: The record of an input, in its folder.
RECORD_FILE = "batch.json"
#: The columns of every table.
COLUMNS = ("scenario", "status", "exit_code", "message", "T", "path_length", "wall_s", "output_dir")
#: The columns a batch with execution adds.
EXECUTION_COLUMNS = ("exec_status", "exec_final_position_error", "exec_final_heading_error", "exec_duration")

_STRINGS = frozenset({"scenario", "status", "message", "output_dir", "exec_status"})


def exit_code_for(status: str) -> int:
    """What ``flatpush plan`` returns for a plan (or input) of this status.

    Examples
    --------
    >>> [exit_code_for(s) for s in ("success", "error", "invalid_input", "no_route")]
    [0, 1, 2, 3]
    """
    return {"success": 0, "error": 1, "invalid_input": 2}.get(status, 3)


@dataclass(frozen=True)
class BatchRow:
    """The outcome of one input.

    Attributes
    ----------
    scenario : str
        The input: a file's path or ``random:N:SEED``.
    status : str
        The plan's status (``'success'``, ``'infeasible_goal'``, ``'no_route'``,
        ``'time_limit'``, ...), ``'invalid_input'`` for an input that is not a valid
        scenario, ``'error'`` for an internal failure.
    exit_code : int
        What ``flatpush plan`` would return: 0 success, 2 invalid input, 3 no feasible plan,
        1 internal failure.
    message : str
        The plan's message, or why the input is invalid or what failed.
    T : float or None
        The plan's duration [s]; None without a plan.
    path_length : float or None
        The slider's path length [m]; None without a plan.
    wall_s : float
        Wall time of the input's task: planning, executing and writing its files [s].
    output_dir : str
        The input's folder, relative to the batch's output folder.
    exec_status : str or None
        The execution's verdict (``'reached'``, ``'stalled'``, ``'contact_lost'``,
        ``'collided'``, ``'timeout'``), ``'error'`` when it failed; None when not executed.
    exec_final_position_error, exec_final_heading_error : float or None
        The controlled run's final distance [m] and heading error [rad] to the plan's end
        (``execution.json``).
    exec_duration : float or None
        The length of the controlled run [s].
    """

    scenario: str
    status: str
    exit_code: int
    message: str
    T: float | None
    path_length: float | None
    wall_s: float
    output_dir: str
    exec_status: str | None = None
    exec_final_position_error: float | None = None
    exec_final_heading_error: float | None = None
    exec_duration: float | None = None

    def __post_init__(self) -> None:
        for name in ("T", "path_length", *EXECUTION_COLUMNS[1:]):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                object.__setattr__(self, name, None)  # no plan: no duration, no length

    def to_dict(self) -> dict[str, Any]:
        """The row as a JSON-ready mapping, every column included."""
        return asdict(self)

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> BatchRow:
        """The row of a :meth:`to_dict` mapping (unknown keys are ignored)."""
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in doc.items() if k in known})


def record_document(digest: str, options: Mapping[str, Any], row: BatchRow) -> dict[str, Any]:
    """The ``batch.json`` document of an input."""
    return jsonable(
        {
            "flatpush_version": __version__,
            "digest": digest,
            "options": dict(options),
            "row": row.to_dict(),
        }
    )


def read_record(folder: Path, digest: str) -> BatchRow | None:
    """The row that ``folder`` records for ``digest``; None when there is no readable record
    of that digest (the input has not run with these options and this version)."""
    try:
        doc = json.loads((folder / RECORD_FILE).read_text(encoding="utf-8"))
        if doc.get("digest") != digest:
            return None
        return BatchRow.from_dict(doc["row"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _columns(execute: bool) -> tuple[str, ...]:
    return COLUMNS + EXECUTION_COLUMNS if execute else COLUMNS


def to_table(rows: Sequence[BatchRow], execute: bool) -> pa.Table:
    """The rows as a :class:`pyarrow.Table` of :data:`COLUMNS` (and
    :data:`EXECUTION_COLUMNS` with ``execute``), nulls where a row has no value."""
    import pyarrow as pa

    kinds = {"exit_code": pa.int64()}
    schema = pa.schema(
        [
            (name, kinds.get(name, pa.string() if name in _STRINGS else pa.float64()))
            for name in _columns(execute)
        ]
    )
    return pa.Table.from_pylist([row.to_dict() for row in rows], schema=schema)


def _csv_cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _replace_if_changed(target: Path, write: Any) -> None:
    """Write ``target`` through a temporary file in its folder, then rename it into place;
    an unchanged file is left alone (its modification time too)."""
    fd, name = tempfile.mkstemp(prefix=f".{target.name}-", dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        if target.exists() and target.read_bytes() == tmp.read_bytes():
            return
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def write_tables(rows: Sequence[BatchRow], folder: Path, execute: bool) -> list[Path]:
    """Write ``results.parquet`` and ``results.csv`` into ``folder``, each atomically.

    Returns
    -------
    list of Path
        The two files.
    """
    import pyarrow.parquet as pq

    table = to_table(rows, execute)
    columns = _columns(execute)

    def write_csv(path: Path) -> None:
        with open(path, "w", encoding="utf-8", newline="") as fh:
            out = csv.writer(fh, lineterminator="\n")
            out.writerow(columns)
            for row in rows:
                doc = row.to_dict()
                out.writerow([_csv_cell(doc[c]) for c in columns])

    parquet, text = folder / "results.parquet", folder / "results.csv"
    _replace_if_changed(parquet, lambda path: pq.write_table(table, path))
    _replace_if_changed(text, write_csv)
    return [parquet, text]


def relabelled(row: BatchRow, scenario: str, output_dir: str) -> BatchRow:
    """``row`` under the input's current string and folder (a record found under another
    spelling of the same input keeps its outcome)."""
    if row.scenario == scenario and row.output_dir == output_dir:
        return row
    return replace(row, scenario=scenario, output_dir=output_dir)
