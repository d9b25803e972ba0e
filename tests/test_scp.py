"""The sequential convex programming loop (planning/scp.py) on problems with known optima."""

from __future__ import annotations

import numpy as np

from flatpush.planning.scp import LocalModel, SCPOptions, minimize


def _disk_problem(target: np.ndarray, radius: float = 1.0, curvature: bool = True):
    """Minimise ``|q - target|^2 / 2`` outside the disk ``|q| >= radius`` (nonconvex): from
    a target inside the disk the optimum is the target's projection onto the circle."""

    def local(q: np.ndarray) -> LocalModel:
        norm = float(np.linalg.norm(q))
        row = np.array([radius - norm])  # <= 0 outside the disk
        jac = -(q / norm)[None, :]
        diff = q - target
        hess_row = -(np.eye(2) - np.outer(q, q) / norm**2) / norm  # the row's curvature

        def rows_curvature(lam: np.ndarray) -> np.ndarray:
            return lam[0] * hess_row

        return LocalModel(
            q.copy(),
            0.5 * float(diff @ diff),
            diff,
            np.eye(2),
            row,
            jac,
            np.array([7], dtype=np.int64),
            rows_curvature if curvature else None,
        )

    return local


def test_converges_to_the_projection_onto_a_nonconvex_constraint() -> None:
    """With the row's curvature in the QP (an SQP step) the iteration converges fast; with
    the objective's alone it needs more steps and stops farther from the optimum."""
    target = np.array([0.3, 0.1])
    optimum = target / np.linalg.norm(target)
    start = np.array([2.0, 1.5])
    sqp = minimize(_disk_problem(target), start, SCPOptions(radius=0.5))
    assert sqp.success and sqp.status == "converged"
    np.testing.assert_allclose(sqp.point, optimum, atol=1e-7)
    assert sqp.model.violation <= 1e-9
    flat = minimize(_disk_problem(target, curvature=False), start, SCPOptions(radius=0.5))
    assert flat.iterations > sqp.iterations
    assert np.linalg.norm(flat.point - optimum) > np.linalg.norm(sqp.point - optimum)


def test_an_infeasible_start_becomes_feasible() -> None:
    """From inside the disk the iteration first mends the violation, then converges."""
    target = np.array([-0.2, 0.05])
    result = minimize(_disk_problem(target), np.array([0.1, -0.1]), SCPOptions(radius=0.3))
    assert result.success
    np.testing.assert_allclose(result.point, target / np.linalg.norm(target), atol=1e-6)


def test_a_small_first_step_stops_at_once_as_no_gain() -> None:
    """From the optimum, a first step promising less than the given fraction stops there."""
    target = np.array([0.3, 0.1])
    optimum = target / np.linalg.norm(target)
    result = minimize(
        _disk_problem(target), optimum * (1 + 1e-4), SCPOptions(radius=0.5, first_decrease=1e-3)
    )
    assert result.status == "no_gain" and result.iterations == 1 and result.success


def test_the_deadline_stops_the_iteration() -> None:
    result = minimize(_disk_problem(np.array([0.3, 0.1])), np.array([2.0, 1.5]), SCPOptions(deadline=0.0))
    assert result.status == "time_limit" and not result.success


def _halfspace_problem(target: np.ndarray, normals: np.ndarray):
    """Minimise ``|q - target|^2 / 2`` subject to ``normals @ q <= 1``: a convex problem in
    ``target.size`` unknowns, the projection of ``target`` onto a polytope."""

    def local(q: np.ndarray) -> LocalModel:
        diff = q - target
        return LocalModel(
            q.copy(),
            0.5 * float(diff @ diff),
            diff,
            np.eye(q.size),
            normals @ q - 1.0,
            normals,
            np.arange(normals.shape[0], dtype=np.int64),
        )

    return local


def test_large_qps_go_to_the_sparse_solver_and_agree_with_daqp(monkeypatch) -> None:
    """A QP of at least SPARSE_FROM unknowns is PIQP's, a smaller one DAQP's; on the same
    problem both reach the projection that the problem's structure gives in closed form."""
    from flatpush.planning import scp

    n = scp.SPARSE_FROM + 50
    rng = np.random.default_rng(3)
    target = rng.uniform(-1.0, 3.0, n)
    normals = np.eye(n)  # q_i <= 1: the projection clips the target at 1
    optimum = np.minimum(target, 1.0)
    calls = {"piqp": 0}
    real = scp._piqp

    def counted(qp):
        calls["piqp"] += 1
        return real(qp)

    monkeypatch.setattr(scp, "_piqp", counted)
    options = SCPOptions(radius=4.0, tol=1e-12)
    sparse = minimize(_halfspace_problem(target, normals), np.zeros(n), options)
    assert calls["piqp"] > 0
    monkeypatch.setattr(scp, "SPARSE_FROM", 10**9)
    calls["piqp"] = 0
    dense = minimize(_halfspace_problem(target, normals), np.zeros(n), options)
    assert calls["piqp"] == 0
    for result in (sparse, dense):
        assert result.success
        np.testing.assert_allclose(result.point, optimum, atol=1e-6)
    np.testing.assert_allclose(sparse.point, dense.point, atol=1e-6)
