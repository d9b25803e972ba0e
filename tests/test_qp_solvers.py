"""bench/qp_solvers.py records the planner's QPs and hands them to each solver as posed."""

from __future__ import annotations

from pathlib import Path

import pytest
from bench.qp_solvers import SOLVERS, recording

import flatpush as fp

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenarios"


def test_every_solver_solves_the_recorded_qps_as_daqp_does() -> None:
    """two-blocks' QPs of both stages are recorded; where DAQP and another interior-point
    solver both report a solution, each solution is feasible and the objectives agree, so
    the conversions to each solver's form pose the same QP."""
    pytest.importorskip("piqp")
    pytest.importorskip("clarabel")
    recorded: list = []
    with recording(recorded, "two-blocks"):
        fp.plan(fp.load_scenario(EXAMPLES / "two-blocks.yaml"))
    assert {q.stage for q in recorded} == {"step 1", "joint"}
    compared = 0
    for qp in recorded:
        ok, x = SOLVERS["DAQP (dense)"](qp)
        if not ok:
            continue
        reference = qp.objective(x)
        assert qp.violation(x) <= 1e-6  # DAQP's primal tolerance
        for name in ("PIQP (dense)", "PIQP (sparse)", "Clarabel"):
            solved, y = SOLVERS[name](qp)
            assert solved, name
            assert qp.violation(y) <= 1e-6, name
            assert abs(qp.objective(y) - reference) <= 1e-5 * (1.0 + abs(reference)), name
            compared += 1
    assert compared >= 3 * 10
