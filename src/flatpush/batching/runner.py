"""Running a batch: each input a task on Dask's workers, the table rebuilt from their records.

By default a :class:`dask.distributed.LocalCluster` of worker processes, one per core and
one thread each, runs the tasks; given a scheduler (an address, a cluster object or a
client), its workers do. Inputs whose folder already records the same digest are skipped,
so running the same batch again only runs what is missing. Tasks are retried when they
fail or their worker dies, and a task that still fails is a row with status ``error``
(not recorded, so the next run tries it again).
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import os
import signal
import sys
import threading
import time
import uuid
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InvalidInputError
from .inputs import BatchInput, resolve_inputs
from .options import BatchOptions
from .rows import BatchRow, exit_code_for, read_record, relabelled, to_table, write_tables
from .task import remove_leftovers, run_task

if TYPE_CHECKING:
    import pyarrow as pa
    from distributed import Client, LocalCluster
    from distributed.deploy import Cluster

__all__ = [
    "EXTRA_MESSAGE",
    "RETRIES",
    "BatchInterrupted",
    "BatchReport",
    "batch",
    "local_cluster",
    "require_extra",
    "run_batch",
]

#: What a missing optional dependency of the batch says.
EXTRA_MESSAGE = "flatpush batch needs the 'batch' extra: pip install 'flatpush[batch]'"
#: How many more times a task runs after it raised; a task whose worker died is run again
#: besides, up to Dask's ``distributed.scheduler.allowed-failures`` times.
RETRIES = 2

#: What ``progress`` may be: show a bar (True), nothing (False), or call this with each row.
Progress = bool | Callable[[BatchRow], object]


class BatchInterrupted(KeyboardInterrupt):
    """The batch was interrupted (Ctrl-C); what was finished is kept and a rerun resumes.

    Attributes
    ----------
    done, total : int
        Inputs with a current record when it stopped, and inputs of the batch.
    """

    def __init__(self, done: int, total: int) -> None:
        super().__init__(f"interrupted with {done} of {total} inputs done")
        self.done, self.total = done, total


def require_extra() -> None:
    """Raise ImportError with :data:`EXTRA_MESSAGE` unless Dask, pyarrow and tqdm import."""
    for module in ("dask.distributed", "pyarrow.parquet", "tqdm"):
        try:
            importlib.import_module(module)
        except ImportError as exc:
            raise ImportError(EXTRA_MESSAGE) from exc


@dataclass(frozen=True)
class BatchReport:
    """What a batch did.

    Attributes
    ----------
    rows : tuple of BatchRow
        One per input, in the order of the inputs, from the inputs' records.
    ran : int
        Inputs run by this call.
    skipped : int
        Inputs whose records were current, not run again.
    wall_s : float
        Wall time of the call [s], the cluster's start included.
    output : Path
        The batch's folder.
    execute : bool
        Whether the plans were executed (the table then has the execution columns).
    """

    rows: tuple[BatchRow, ...]
    ran: int
    skipped: int
    wall_s: float
    output: Path
    execute: bool

    def table(self) -> pa.Table:
        """The rows as a :class:`pyarrow.Table` (the contents of ``results.parquet``)."""
        return to_table(self.rows, self.execute)

    def counts(self) -> dict[str, int]:
        """Inputs per status, most frequent first (ties by name)."""
        found = Counter(row.status for row in self.rows)
        return dict(sorted(found.items(), key=lambda kv: (-kv[1], kv[0])))

    def summary(self) -> str:
        """Counts per status, the wall time and the throughput, in two or three lines."""
        statuses = ", ".join(f"{k} {v}" for k, v in self.counts().items())
        speed = f", {self.ran / self.wall_s:.3g} inputs/s" if self.ran and self.wall_s > 0 else ""
        lines = [
            f"{len(self.rows)} inputs: {self.ran} run, {self.skipped} done before; {statuses}",
            f"wall {self.wall_s:.1f} s{speed}",
        ]
        if self.execute:
            executed = Counter(row.exec_status for row in self.rows if row.exec_status is not None)
            lines.insert(
                1, "executions: " + (", ".join(f"{k} {v}" for k, v in executed.most_common()) or "none")
            )
        return "\n".join(lines)


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore Ctrl-C for a while (in the main thread; elsewhere signals never arrive).

    Processes started meanwhile inherit it: the local workers leave Ctrl-C to the process
    that runs the batch, which closes them."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class _AfterInterrupt(logging.Filter):
    """Drops every record once Ctrl-C has arrived."""

    def __init__(self) -> None:
        super().__init__()
        self.interrupted = False

    def filter(self, record: logging.LogRecord) -> bool:
        return not self.interrupted


@contextlib.contextmanager
def _shutdown_noise_dropped() -> Iterator[None]:
    """From Ctrl-C on, drop what Dask's event loop logs while it cancels its pending calls
    (the tracebacks of its own shutdown, not of any task: those are the rows' errors).

    The mark is set by the signal handler itself, before the interrupt propagates, so that
    no record of the shutdown comes before it; the filter stays once it is set."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    import distributed  # noqa: F401  (sets up the handlers of its loggers)

    drop = _AfterInterrupt()
    # Dask's own handlers, which its child loggers' records reach too
    handlers = [
        h
        for name in ("distributed", "tornado", "tornado.application")
        for h in logging.getLogger(name).handlers
    ]

    def interrupted(signum: int, frame: Any) -> None:
        drop.interrupted = True
        signal.default_int_handler(signum, frame)

    for handler in handlers:
        handler.addFilter(drop)
    previous = signal.signal(signal.SIGINT, interrupted)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if not drop.interrupted:
            for handler in handlers:
                handler.removeFilter(drop)


def local_cluster(workers: int | None = None) -> LocalCluster:
    """The local cluster of a batch: ``workers`` processes (default: one per core), one
    thread each, on the loopback interface, without a dashboard.

    Dask starts its workers with ``MALLOC_TRIM_THRESHOLD_`` set, so that glibc returns freed
    memory to the system at once; the planner's many small allocations then run about 1.5x
    slower, and its tasks hold little memory, so the batch's workers start without it.
    """
    import dask
    from dask.distributed import LocalCluster

    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", default={}))
    environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
        return LocalCluster(
            n_workers=workers or _cores(),
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            # the workers' own records of the cluster's life (a heartbeat that finds the
            # scheduler gone as Ctrl-C stops it, say) stay off the terminal: a task's
            # failure comes back as its row
            silence_logs=logging.CRITICAL,
        )


@contextlib.contextmanager
def _client(workers: int | None, scheduler: str | Client | Cluster | None) -> Iterator[Client]:
    """A client of the given scheduler, or of a local cluster of ``workers`` processes; what
    this opens it closes."""
    from dask.distributed import Client

    from .plugin import IgnoreInterrupts

    if isinstance(scheduler, Client):
        yield scheduler
        return
    if scheduler is not None:
        with Client(scheduler) as client:
            yield client
        return
    with _sigint_ignored():
        cluster = local_cluster(workers)
    try:
        with Client(cluster) as client:
            client.register_plugin(IgnoreInterrupts())
            yield client
    finally:
        with _sigint_ignored():
            cluster.close()


@contextlib.contextmanager
def _quiet_logs() -> Iterator[None]:
    """Show only Dask's errors for a while."""
    logger = logging.getLogger("distributed")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def _bar(progress: Progress, total: int, done: int) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=done,
        desc="batch",
        unit="input",
        file=sys.stderr,
        disable=progress is not True,
        dynamic_ncols=True,
    )


def _lost(item: BatchInput, exc: BaseException) -> BatchRow:
    """The row of a task that failed on every attempt (no record: a rerun tries it again)."""
    return BatchRow(
        item.scenario,
        "error",
        exit_code_for("error"),
        f"the task failed on every attempt: {type(exc).__name__}: {exc}",
        None,
        None,
        float("nan"),
        item.name,
    )


def _run_remote(
    client: Client,
    items: Sequence[BatchInput],
    options: BatchOptions,
    root: Path,
    digests: dict[str, str],
    report: Callable[[BatchRow], None],
) -> dict[str, BatchRow]:
    """Submit ``items`` to the cluster; the rows of those that failed on every attempt."""
    from dask.distributed import as_completed

    futures = {
        client.submit(
            run_task,
            item,
            options,
            str(root),
            digests[item.name],
            key=f"flatpush-batch-{item.name}-{uuid.uuid4().hex}",
            retries=RETRIES,
            pure=False,
        ): item
        for item in items
    }
    lost: dict[str, BatchRow] = {}
    try:
        for future in as_completed(futures):
            item = futures[future]
            try:
                row = future.result()
            except Exception as exc:  # KilledWorker, or the task raised on every attempt
                row = lost[item.name] = _lost(item, exc)
            report(row)
    except BaseException:
        with _sigint_ignored(), _quiet_logs(), contextlib.suppress(Exception):
            client.cancel(list(futures))  # the tasks still running end with a warning each: not shown
        raise
    return lost


def run_batch(
    inputs: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    output: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | Client | Cluster | None = None,
    execute: bool = False,
    sim: str = "model",
    refine: bool = False,
    plots: bool = False,
    progress: Progress = True,
) -> BatchReport:
    """Plan (and execute) every input on Dask's workers; the report of what was done.

    Parameters are those of :func:`batch`.

    Returns
    -------
    BatchReport
    """
    t0 = time.perf_counter()
    require_extra()
    options = BatchOptions(execute=execute, sim=sim, refine=refine, plots=plots)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InvalidInputError(f"workers: expected an integer >= 1, got {workers!r}")
    if workers is not None and scheduler is not None:
        raise InvalidInputError("workers: only applies without a scheduler (a cluster has its own workers)")
    if execute and sim == "mujoco":
        try:
            importlib.import_module("mujoco")
        except ImportError:
            raise InvalidInputError("sim: 'mujoco' needs MuJoCo: pip install 'flatpush[mujoco]'") from None
    entries = [inputs] if isinstance(inputs, (str, os.PathLike)) else list(inputs)
    items = resolve_inputs(entries)  # every usage error is raised before anything is written
    root = Path(output).resolve()
    root.mkdir(parents=True, exist_ok=True)
    remove_leftovers(root)
    key = options.to_dict()
    digests = {item.name: item.digest(key) for item in items}
    todo = [item for item in items if read_record(root / item.name, digests[item.name]) is None]
    bar = _bar(progress, len(items), len(items) - len(todo))
    statuses: Counter[str] = Counter()

    def report(row: BatchRow) -> None:
        statuses[row.status] += 1
        bar.set_postfix_str(", ".join(f"{k} {v}" for k, v in statuses.most_common()), refresh=False)
        bar.update(1)
        if callable(progress):
            progress(row)

    lost: dict[str, BatchRow] = {}
    try:
        for item in todo:
            if item.error is not None:  # nothing to plan: recorded here, without a worker
                report(run_task(item, options, str(root), digests[item.name]))
        remote = [item for item in todo if item.error is None]
        if remote:
            with _shutdown_noise_dropped(), _client(workers, scheduler) as client:
                lost = _run_remote(client, remote, options, root, digests, report)
    except KeyboardInterrupt:
        done = sum(read_record(root / item.name, digests[item.name]) is not None for item in items)
        raise BatchInterrupted(done, len(items)) from None
    finally:
        bar.close()
    rows = []
    for item in items:
        recorded = read_record(root / item.name, digests[item.name])
        if recorded is not None:
            rows.append(relabelled(recorded, item.scenario, item.name))
        else:
            rows.append(lost.get(item.name) or _lost(item, RuntimeError("no record was written")))
    write_tables(rows, root, execute)
    remove_leftovers(root)
    return BatchReport(
        tuple(rows), len(todo), len(items) - len(todo), time.perf_counter() - t0, root, execute
    )


def batch(
    inputs: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    output: str | os.PathLike[str],
    *,
    workers: int | None = None,
    scheduler: str | Client | Cluster | None = None,
    execute: bool = False,
    sim: str = "model",
    refine: bool = False,
    plots: bool = False,
    progress: Progress = True,
) -> pa.Table:
    """Plan many scenarios in parallel, on local worker processes or a Dask cluster.

    Each input gets a folder under ``output`` with the files ``flatpush plan`` writes (and
    with ``execute``, those of ``flatpush execute``) and a ``batch.json`` record; the table
    of every input is written to ``output/results.parquet`` and ``output/results.csv`` and
    returned. Running the same batch again skips every input whose record is current (same
    scenario content, options and flatpush version).

    Parameters
    ----------
    inputs : str, path-like or iterable of them
        Scenario files, folders of them (``*.yaml``, ``*.yml``, ``*.json``) and generator
        specs ``random:N_OBSTACLES:SEED_FROM-SEED_TO`` (or ``random:N_OBSTACLES:SEED``).
    output : str or path-like
        The batch's folder, created if missing; on a cluster, a folder every worker can write.
    workers : int, optional
        Worker processes of the local cluster (default: one per core); not with ``scheduler``.
    scheduler : str, Cluster or Client, optional
        A Dask scheduler's address (``tcp://host:8786``), a cluster object (e.g.
        ``dask_jobqueue.SLURMCluster``) or a connected client; by default a local cluster.
    execute : bool
        Also execute each plan as ``flatpush execute`` does and add the execution columns.
    sim : {'model', 'mujoco'}
        The simulator of the executions.
    refine : bool
        Plan with ``refine=True``.
    plots : bool
        Also write the PNG plots (off by default, for throughput).
    progress : bool or callable
        True: a progress bar on stderr; False: silence; a callable: called with each row as
        its input finishes (no bar).

    Returns
    -------
    pyarrow.Table
        One row per input, in input order: ``scenario``, ``status``, ``exit_code``,
        ``message``, ``T``, ``path_length``, ``wall_s``, ``output_dir`` (relative to
        ``output``), and with ``execute`` ``exec_status``, ``exec_final_position_error``,
        ``exec_final_heading_error``, ``exec_duration``. ``table.to_pylist()`` gives dicts,
        ``table.to_pandas()`` a DataFrame where pandas is installed.

    Raises
    ------
    InvalidInputError
        For no inputs, a missing path, a malformed generator spec or a bad option; nothing
        is written then.
    ImportError
        When the ``batch`` extra is not installed.
    BatchInterrupted
        On Ctrl-C, after the cluster is closed; a rerun resumes.

    Examples
    --------
    >>> import flatpush
    >>> table = flatpush.batch(["random:4:0-9", "scenarios/"], "out/")  # doctest: +SKIP
    >>> table.column("status").to_pylist()[:2]  # doctest: +SKIP
    ['success', 'success']
    """
    return run_batch(
        inputs,
        output,
        workers=workers,
        scheduler=scheduler,
        execute=execute,
        sim=sim,
        refine=refine,
        plots=plots,
        progress=progress,
    ).table()
