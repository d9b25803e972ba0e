"""The QPs of the planner's sequential convex stages, solved by DAQP and by sparse solvers.

Every QP that :mod:`flatpush.planning.scp` poses while planning the benchmark scenarios
(``bench.plan_bench``'s) and three of ``bench.sweep``'s varied scenarios with acceleration
limits (:data:`VARIED_SEEDS`) is recorded, tagged by its stage: step 1 (the shortest path,
:mod:`flatpush.planning.path.shortest`) or the joint stage (:mod:`flatpush.planning.joint.stage`),
and by its size: below or at least :data:`flatpush.planning.scp.SPARSE_FROM` unknowns
(the planner gives the first to DAQP, warm-started, and the second to PIQP's sparse
solver). Each is then solved cold, in the same process, by

* DAQP (dense, dual active set), as the planner calls it, but without its warm start;
* PIQP (proximal interior point), dense and sparse interfaces;
* Clarabel (interior point, sparse);
* OSQP (operator splitting, sparse), at its default and at a tight tolerance.

For each stage and solver: the median and the largest solve time, how many solves ended
solved, the largest violation of a bound or row by a solution reported solved, and the
largest gap of the objective to DAQP's, relative to ``1 + |DAQP's|`` (a solution that
violates a row by its solver's tolerance can reach a lower objective: the gap and the
violation are read together). The
QP is ``min 1/2 x'Hx + f'x`` s.t. ``lower <= x <= upper`` on the first ``n`` variables
(the trust box) and ``lower <= A x <= upper`` on the rows.

Writes ``bench/results/qp_solvers.md`` (revision, machine and date in its first line).

Run: ``.venv/bin/python -m bench.qp_solvers [--quick] [--per-group N]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import daqp
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

import flatpush as fp
from bench.plan_bench import scenarios
from bench.provenance import measured_by
from bench.sweep import varied_scenario
from flatpush.planning import scp
from flatpush.planning.joint import stage as joint
from flatpush.planning.path import shortest

RESULTS = Path(__file__).resolve().parent / "results"
INF = 1e30  # DAQP's infinity in the bounds


@dataclass(frozen=True)
class QP:
    """One recorded QP: DAQP's arguments (``upper``/``lower`` cover the ``n`` simple bounds
    first, then the rows of ``A``)."""

    stage: str
    scenario: str
    H: NDArray[np.float64]
    f: NDArray[np.float64]
    A: NDArray[np.float64]
    upper: NDArray[np.float64]
    lower: NDArray[np.float64]

    @property
    def n(self) -> int:
        return self.f.size

    def objective(self, x: NDArray[np.float64]) -> float:
        return float(0.5 * x @ self.H @ x + self.f @ x)

    def violation(self, x: NDArray[np.float64]) -> float:
        """The largest violation of a bound or a row at ``x``."""
        n, ax = self.n, self.A @ x
        return float(
            max(
                np.max(self.lower[:n] - x, initial=0.0),
                np.max(x - self.upper[:n], initial=0.0),
                np.max(self.lower[n:] - ax, initial=0.0),
                np.max(ax - self.upper[n:], initial=0.0),
            )
        )


@contextmanager
def recording(into: list[QP], scenario: str) -> Iterator[None]:
    """Record every QP of the planner's SCP stages into ``into``, whichever solver the
    planner gives it to."""
    stage = ["other"]
    real_daqp, real_piqp = scp._daqp, scp._piqp
    real_joint, real_shortest = joint.minimize, shortest.minimize
    last: list[Any] = [None]

    def tagged(name: str, inner: Callable[..., Any]) -> Callable[..., Any]:
        def run(*args: Any, **kwargs: Any) -> Any:
            stage.append(name)
            try:
                return inner(*args, **kwargs)
            finally:
                stage.pop()

        return run

    def record(qp: Any) -> None:
        if qp is not last[0]:  # DAQP retries a QP that PIQP failed on: one record
            last[0] = qp
            into.append(
                QP(
                    stage[-1],
                    scenario,
                    qp.H.copy(),
                    qp.f.copy(),
                    qp.A.copy(),
                    qp.upper.copy(),
                    qp.lower.copy(),
                )
            )

    def daqp_solve(qp: Any, deadline: float) -> Any:
        record(qp)
        return real_daqp(qp, deadline)

    def piqp_solve(qp: Any) -> Any:
        record(qp)
        return real_piqp(qp)

    scp._daqp, scp._piqp = daqp_solve, piqp_solve
    joint.minimize = tagged("joint", real_joint)
    shortest.minimize = tagged("step 1", real_shortest)
    try:
        yield
    finally:
        scp._daqp, scp._piqp = real_daqp, real_piqp
        joint.minimize, shortest.minimize = real_joint, real_shortest


# -- the solvers: each returns (solved, x) ---------------------------------------------------------


def _daqp(qp: QP) -> tuple[bool, NDArray[np.float64]]:
    sense = np.zeros(qp.upper.size, dtype=np.int32)
    x, _, flag, _ = daqp.solve(qp.H, qp.f, qp.A, qp.upper, qp.lower, sense, iter_limit=10000)
    return flag in (1, 2), np.asarray(x)


def _finite(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.where(np.abs(v) >= INF, np.copysign(np.inf, v), v)


def _piqp(qp: QP, sparse: bool) -> tuple[bool, NDArray[np.float64]]:
    import piqp

    n = qp.n
    lb, ub = _finite(qp.lower[:n]), _finite(qp.upper[:n])
    hl, hu = _finite(qp.lower[n:]), _finite(qp.upper[n:])
    if sparse:
        solver = piqp.SparseSolver()
        solver.setup(sp.csc_matrix(np.triu(qp.H)), qp.f, None, None, sp.csc_matrix(qp.A), hl, hu, lb, ub)
    else:
        solver = piqp.DenseSolver()
        solver.setup(qp.H, qp.f, None, None, qp.A, hl, hu, lb, ub)
    status = solver.solve()
    return status == piqp.PIQP_SOLVED, np.asarray(solver.result.x)


def _clarabel(qp: QP) -> tuple[bool, NDArray[np.float64]]:
    import clarabel

    n = qp.n
    eye = sp.identity(n, format="csc")
    rows = sp.csc_matrix(qp.A)
    blocks, rhs = [], []
    for M, lo, hi in ((eye, qp.lower[:n], qp.upper[:n]), (rows, qp.lower[n:], qp.upper[n:])):
        up, down = hi < INF, lo > -INF
        blocks += [M[np.flatnonzero(up)], -M[np.flatnonzero(down)]]
        rhs += [hi[up], -lo[down]]
    G = sp.vstack(blocks, format="csc")
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(
        sp.csc_matrix(np.triu(qp.H)),
        qp.f,
        G,
        np.concatenate(rhs),
        [clarabel.NonnegativeConeT(G.shape[0])],
        settings,
    )
    sol = solver.solve()
    return str(sol.status) == "Solved", np.asarray(sol.x)


def _osqp(qp: QP, tight: bool) -> tuple[bool, NDArray[np.float64]]:
    import osqp

    n = qp.n
    A = sp.vstack([sp.identity(n, format="csc"), sp.csc_matrix(qp.A)], format="csc")
    solver = osqp.OSQP()
    tol = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 100000, "polishing": True} if tight else {}
    solver.setup(
        sp.csc_matrix(np.triu(qp.H)), qp.f, A, _finite(qp.lower), _finite(qp.upper), verbose=False, **tol
    )
    res = solver.solve()
    return res.info.status_val == 1, np.asarray(res.x)


SOLVERS: dict[str, Callable[[QP], tuple[bool, NDArray[np.float64]]]] = {
    "DAQP (dense)": _daqp,
    "PIQP (dense)": lambda qp: _piqp(qp, sparse=False),
    "PIQP (sparse)": lambda qp: _piqp(qp, sparse=True),
    "Clarabel": _clarabel,
    "OSQP": lambda qp: _osqp(qp, tight=False),
    "OSQP (tight)": lambda qp: _osqp(qp, tight=True),
}


@dataclass(frozen=True)
class Run:
    """One solve: its wall time [s], whether it ended solved, and there the objective and
    the largest violation."""

    wall: float
    ok: bool
    objective: float = float("nan")
    violation: float = float("nan")


def _timed(solver: Callable[[QP], tuple[bool, NDArray[np.float64]]], qp: QP) -> Run:
    t0 = time.perf_counter()
    try:
        ok, x = solver(qp)
    except Exception:  # a solver that refuses the QP counts as failed
        return Run(time.perf_counter() - t0, False)
    wall = time.perf_counter() - t0
    if not (ok and bool(np.all(np.isfinite(x)))):
        return Run(wall, False)
    return Run(wall, True, qp.objective(x), qp.violation(x))


def _group(qp: QP) -> str:
    """The QP's stage and size class."""
    side = ">=" if qp.n >= scp.SPARSE_FROM else "<"
    return f"{qp.stage}, {side} {scp.SPARSE_FROM}"


def _sample(qps: list[QP], per_group: int) -> list[QP]:
    """At most ``per_group`` QPs of each group, spread evenly over the recorded ones."""
    out = []
    for group in sorted({_group(q) for q in qps}):
        mine = [q for q in qps if _group(q) == group]
        picks = np.unique(np.linspace(0, len(mine) - 1, min(per_group, len(mine))).round().astype(int))
        out += [mine[i] for i in picks]
    return out


#: Seeds of ``bench.sweep.varied_scenario`` recorded too: three with acceleration limits
#: whose joint stage poses QPs of hundreds of unknowns (the benchmark scenarios pose none).
VARIED_SEEDS = (30, 36, 98)


def _scenarios(quick: bool) -> list[tuple[str, Callable[[], Any]]]:
    out: list[tuple[str, Callable[[], Any]]] = list(scenarios(quick))
    for seed in VARIED_SEEDS[:1] if quick else VARIED_SEEDS:
        out.append((f"varied {seed}", partial(_varied, seed)))
    return out


def _varied(seed: int) -> Any:
    return varied_scenario(seed)[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the quick scenario set")
    ap.add_argument("--per-group", type=int, default=200, help="QPs solved per group, at most")
    args = ap.parse_args()
    recorded: list[QP] = []
    for name, make in _scenarios(args.quick):
        with recording(recorded, name):
            fp.plan(make())
    qps = _sample(recorded, args.per_group)
    lines = [
        measured_by("python -m bench.qp_solvers" + (" --quick" if args.quick else "")),
        "",
        f"{len(recorded)} QPs recorded over {len({q.scenario for q in recorded})} scenarios; "
        f"{len(qps)} solved here, cold, by each solver in turn.",
        "",
        f"The planner solves a QP of fewer than {scp.SPARSE_FROM} unknowns by DAQP, warm-started on "
        "the last QP's active rows, and a larger one by PIQP (sparse).",
        "",
        "| stage, unknowns | QPs | unknowns (median, max) | rows (median, max) | solver | solved | "
        "median [ms] | max [ms] | largest violation | largest objective gap to DAQP |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for stage in sorted({_group(q) for q in qps}):
        mine = [q for q in qps if _group(q) == stage]
        ns, ms = [q.n for q in mine], [q.A.shape[0] for q in mine]
        size = f"{statistics.median(ns):g}, {max(ns)}", f"{statistics.median(ms):g}, {max(ms)}"
        reference = [_timed(_daqp, q) for q in mine]
        for label, solver in SOLVERS.items():
            runs = reference if solver is _daqp else [_timed(solver, q) for q in mine]
            walls = [1e3 * r.wall for r in runs]
            gaps = [
                abs(r.objective - d.objective) / (1.0 + abs(d.objective))
                for r, d in zip(runs, reference, strict=True)
                if r.ok and d.ok
            ]
            solved = [r for r in runs if r.ok]
            worst = max((r.violation for r in solved), default=float("nan"))
            lines.append(
                f"| {stage} | {len(mine)} | {size[0]} | {size[1]} | {label} | {len(solved)}/{len(mine)} | "
                f"{statistics.median(walls):.3f} | {max(walls):.2f} | {worst:.1e} | "
                f"{max(gaps, default=float('nan')):.1e} |"
            )
    text = "\n".join(lines) + "\n"
    (RESULTS / "qp_solvers.md").write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
