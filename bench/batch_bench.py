"""Throughput of ``flatpush batch`` against planning the same inputs one after the other.

Run from the repository's root: ``.venv/bin/python -m bench.batch_bench [--fields 100]
[--obstacles 16] [--workers 2]``. On the random fields ``random:OBSTACLES:0-(FIELDS-1)``:

1. **Serial**: every input's task (:func:`flatpush.batching.task.run_task`: plan, write its
   files, no plots) in this one process, without Dask, after the planner's imports.
2. **Plain processes**: the same tasks on a ``multiprocessing`` pool of ``--workers``
   processes, without Dask: the ceiling that the machine's cores give.
3. **Batch, warm**: :func:`flatpush.batching.run_batch` on a local cluster of ``--workers``
   processes that is already up, each worker's imports done: the throughput.
4. **Batch, cold**: :func:`flatpush.batch` as the command line runs it, its own cluster's
   start included.

Also each worker's memory (peak resident set size, and after its imports before any task)
and the wall time per task. Writes ``bench/results/batch_bench.md`` (revision, machine and
date in its first line, and the load average before each part: the machine is shared).

``--sweep FROM-TO`` instead runs the seeds of ``bench/sweep.py``'s varied scenarios through
the batch: it writes each seed's scenario file into a folder and batches that folder
(flatpush itself never imports bench), then writes ``bench/results/batch_sweep.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import yaml

from bench.provenance import measured_by
from bench.sweep import varied_scenario

RESULTS = Path(__file__).resolve().parent / "results"


def _load() -> str:
    return "load average {:.2f}, {:.2f}, {:.2f} (1, 5, 15 min)".format(*os.getloadavg())


def _peak_rss_mb() -> float:
    """This process's peak resident set size [MB] (Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _rss_mb() -> float:
    import psutil

    return float(psutil.Process().memory_info().rss) / 2**20


def _warm_up() -> bool:
    import flatpush.planning.planner  # noqa: F401  (the planner's imports, CasADi's included)

    return True


def _serial(spec: str, folder: Path) -> dict[str, Any]:
    """Every input's task in this process, one after the other."""
    from flatpush.batching.inputs import resolve_inputs
    from flatpush.batching.options import BatchOptions
    from flatpush.batching.task import run_task

    _warm_up()
    folder.mkdir(parents=True)
    options = BatchOptions()
    items = resolve_inputs([spec])
    walls = []
    t0 = time.perf_counter()
    for item in items:
        t = time.perf_counter()
        run_task(item, options, str(folder), item.digest(options.to_dict()))
        walls.append(time.perf_counter() - t)
    return {"wall": time.perf_counter() - t0, "tasks": walls, "n": len(items), "peak_mb": _peak_rss_mb()}


def _warm(spec: str, folder: Path, workers: int) -> dict[str, Any]:
    """The batch on a cluster that is up, each worker's imports done."""
    from dask.distributed import Client

    from flatpush.batching import run_batch
    from flatpush.batching.runner import local_cluster

    cluster = local_cluster(workers)
    try:
        with Client(cluster) as client:
            client.run(_warm_up)
            idle = list(client.run(_rss_mb).values())
            t0 = time.perf_counter()
            report = run_batch([spec], folder, scheduler=client, progress=False)
            wall = time.perf_counter() - t0
            peak = list(client.run(_peak_rss_mb).values())
    finally:
        cluster.close()
    return {
        "wall": wall,
        "tasks": [r.wall_s for r in report.rows],
        "n": len(report.rows),
        "statuses": report.counts(),
        "idle_mb": idle,
        "peak_mb": peak,
    }


def _plain_task(job: tuple[Any, str, str]) -> float:
    from flatpush.batching.options import BatchOptions
    from flatpush.batching.task import run_task

    item, folder, digest = job
    t = time.perf_counter()
    run_task(item, BatchOptions(), folder, digest)
    return time.perf_counter() - t


def _plain(spec: str, folder: Path, workers: int) -> dict[str, Any]:
    """The same tasks on a pool of ``workers`` plain processes (multiprocessing, no Dask),
    each process's imports done first: what the machine's cores give by themselves."""
    import multiprocessing as mp

    from flatpush.batching.inputs import resolve_inputs
    from flatpush.batching.options import BatchOptions

    folder.mkdir(parents=True)
    items = resolve_inputs([spec])
    key = BatchOptions().to_dict()
    jobs = [(item, str(folder), item.digest(key)) for item in items]
    with mp.get_context("spawn").Pool(workers) as pool:
        pool.map(_warm_up_job, range(workers), chunksize=1)
        t0 = time.perf_counter()
        walls = pool.map(_plain_task, jobs, chunksize=1)
        wall = time.perf_counter() - t0
    return {"wall": wall, "tasks": walls, "n": len(items)}


def _warm_up_job(_: int) -> bool:
    time.sleep(0.5)  # long enough that every process of the pool gets one
    return _warm_up()


def _cold(spec: str, folder: Path, workers: int) -> dict[str, Any]:
    """:func:`flatpush.batch` with its own local cluster, its start included."""
    import flatpush

    t0 = time.perf_counter()
    table = flatpush.batch([spec], folder, workers=workers, progress=False)
    return {"wall": time.perf_counter() - t0, "n": table.num_rows}


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def throughput(fields: int, obstacles: int, workers: int, results: Path) -> list[str]:
    spec = f"random:{obstacles}:0-{fields - 1}"
    loads = {}
    with tempfile.TemporaryDirectory(prefix="batch-bench-") as tmp:
        loads["serial"] = _load()
        serial = _serial(spec, Path(tmp) / "serial")
        print(f"serial: {serial['wall']:.1f} s for {serial['n']} inputs", flush=True)
        loads["plain"] = _load()
        plain = _plain(spec, Path(tmp) / "plain", workers)
        print(f"{workers} plain processes: {plain['wall']:.1f} s", flush=True)
        loads["warm"] = _load()
        warm = _warm(spec, Path(tmp) / "warm", workers)
        print(f"batch, warm cluster: {warm['wall']:.1f} s ({warm['statuses']})", flush=True)
        loads["cold"] = _load()
        cold = _cold(spec, Path(tmp) / "cold", workers)
        print(f"batch, cold: {cold['wall']:.1f} s", flush=True)
    loads["end"] = _load()
    n = serial["n"]
    ratio_warm, ratio_cold = serial["wall"] / warm["wall"], serial["wall"] / cold["wall"]
    statuses = ", ".join(f"{k} {v}" for k, v in warm["statuses"].items())
    command = f"python -m bench.batch_bench --fields {fields} --obstacles {obstacles} --workers {workers}"
    lines = [
        measured_by(command),
        "",
        f"**{workers} workers plan {ratio_warm:.2f}x as many inputs per second as one process** "
        f"({n} random fields `{spec}`, each planned and written without plots; {statuses}); "
        f"{ratio_cold:.2f}x with the local cluster's start and the workers' imports included.",
        "",
        "| run | wall [s] | inputs/s | against serial | load average before |",
        "|---|---|---|---|---|",
        f"| serial, one process, no Dask | {serial['wall']:.1f} | {n / serial['wall']:.2f} | 1.00 | {loads['serial']} |",
        f"| {workers} plain processes (multiprocessing), no Dask | {plain['wall']:.1f} | {n / plain['wall']:.2f} | "
        f"{serial['wall'] / plain['wall']:.2f} | {loads['plain']} |",
        f"| batch, {workers} workers, cluster up | {warm['wall']:.1f} | {n / warm['wall']:.2f} | "
        f"{ratio_warm:.2f} | {loads['warm']} |",
        f"| batch, {workers} workers, cluster started by the batch | {cold['wall']:.1f} | {n / cold['wall']:.2f} | "
        f"{ratio_cold:.2f} | {loads['cold']} |",
        "",
        f"Per task (one input: plan and write `trajectory.csv`, `plan.json`, `batch.json`), on a worker: "
        f"median {statistics.median(warm['tasks']):.2f} s, 90th percentile {_pct(warm['tasks'], 0.9):.2f} s, "
        f"max {max(warm['tasks']):.2f} s; in a plain process median {statistics.median(plain['tasks']):.2f} s; "
        f"in the serial process median {statistics.median(serial['tasks']):.2f} s.",
        "",
        f"Memory per worker process: {max(warm['idle_mb']):.0f} MB resident after its imports, before any "
        f"task; peak {max(warm['peak_mb']):.0f} MB over the batch (largest of the {workers} workers). The "
        f"serial process peaked at {serial['peak_mb']:.0f} MB. Load average at the end: {loads['end']}.",
    ]
    (results / "batch_bench.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return lines


def _seeds(text: str) -> range:
    first, _, last = text.partition("-")
    return range(int(first), int(last or first) + 1)


def _against_sweep(rows: Any) -> str:
    """How the batch's rows compare with ``bench/results/sweep.json`` (``bench.sweep``'s
    serial run): the same status, and the relative change of T, seed by seed."""
    recorded = {r["seed"]: r for r in json.loads((RESULTS / "sweep.json").read_text(encoding="utf-8"))}
    same_status, compared, changes, moved = 0, 0, [], []
    for row in rows:
        seed = int(Path(row.scenario).stem.split("-")[-1])
        old = recorded.get(seed)
        if old is None:
            continue
        compared += 1
        same_status += old["status"] == row.status
        if row.T is not None and old.get("T") is not None:
            changes.append(abs(row.T - old["T"]) / old["T"])
            if row.T != old["T"]:
                moved.append(f"seed {seed}: {old['T']:.6g} s serially, {row.T:.6g} s in the batch")
    identical = sum(c == 0.0 for c in changes)
    text = (
        f"Against `bench/results/sweep.json` (the serial sweep), seed by seed: the same status "
        f"{same_status}/{compared}; T compared on {len(changes)}, bit-identical on {identical}, "
        f"largest relative change {max(changes, default=0.0):.2g}."
    )
    if moved:
        text += " T differs on " + "; ".join(moved) + "."
    return text


def sweep(seeds: range, workers: int, results: Path, folder: Path) -> list[str]:
    """The varied scenarios of ``seeds``, written as files, batched as a folder."""
    from flatpush.batching import run_batch

    scenarios = folder / "scenarios"
    scenarios.mkdir(parents=True, exist_ok=True)
    for seed in seeds:
        _, data = varied_scenario(seed)
        path = scenarios / f"sweep-{seed:04d}.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    load = _load()
    report = run_batch([scenarios], folder / "out", workers=workers)
    print(report.summary(), flush=True)
    walls = [r.wall_s for r in report.rows if r.wall_s == r.wall_s]
    counts = Counter(r.status for r in report.rows)
    command = f"python -m bench.batch_bench --sweep {seeds.start}-{seeds.stop - 1} --workers {workers}"
    same = _against_sweep(report.rows)
    lines = [
        measured_by(command),
        "",
        same,
        "",
        f"**{counts['success']}/{len(report.rows)} planned** through `flatpush batch` "
        f"({', '.join(f'{k} {v}' for k, v in report.counts().items())}); {report.ran} run, "
        f"{report.skipped} done before, in {report.wall_s:.1f} s on {workers} workers ({load} before). "
        f"Wall time per task: median {statistics.median(walls):.2f} s, max {max(walls):.2f} s.",
        "",
        "| scenario | status | message |",
        "|---|---|---|",
    ]
    lines += [f"| {Path(r.scenario).stem} | {r.status} | {r.message} |" for r in report.rows if r.exit_code]
    (results / "batch_sweep.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fields", type=int, default=100, help="number of random fields (seeds 0 to N-1)")
    parser.add_argument("--obstacles", type=int, default=16, help="obstacles per field")
    parser.add_argument("--workers", type=int, default=2, help="worker processes of the local cluster")
    parser.add_argument(
        "--sweep",
        metavar="FROM-TO",
        default=None,
        help="run bench/sweep.py's seeds FROM to TO (inclusive) through the batch instead",
    )
    parser.add_argument(
        "--folder",
        type=Path,
        default=None,
        help="with --sweep: where the scenario files and the batch go (default: a temporary folder); "
        "the same folder again resumes",
    )
    parser.add_argument("--results", type=Path, default=RESULTS, help="folder of the results file")
    args = parser.parse_args()
    args.results.mkdir(parents=True, exist_ok=True)
    if args.sweep is not None:
        if args.folder is not None:
            lines = sweep(_seeds(args.sweep), args.workers, args.results, args.folder)
        else:
            with tempfile.TemporaryDirectory(prefix="batch-sweep-") as tmp:
                lines = sweep(_seeds(args.sweep), args.workers, args.results, Path(tmp))
    else:
        lines = throughput(args.fields, args.obstacles, args.workers, args.results)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
