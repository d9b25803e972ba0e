"""Peer 3: scipy's SLSQP on step 1, the stand-in for the paper's fmincon SQP.

The NLP is flatpush's own (:meth:`flatpush.planning.path.problem.GeometricProblem.build`: the
same variables, objective ``length + regularisation``, constraints and pairs), turned into
CasADi functions for the objective, the constraints and their exact gradients, and handed to
``scipy.optimize.minimize(method='SLSQP')``: ``lbg == ubg`` rows as equalities, the others as
``g - lbg >= 0`` and ``ubg - g >= 0`` where the bounds are finite. The rounds that add pairs
where the path went are those of :func:`flatpush.planning.path.problem.solve_geometric`.

SLSQP's quadratic subproblems are dense, so by default the lifted grid variables (zeta and its
derivatives at the grid points, tied to the control points by linear equalities) are
substituted out first: the same problem on the control points and lines alone, about a
sixth of the variables. ``eliminate=False`` hands SLSQP the NLP exactly as IPOPT gets it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from flatpush.paths import BSplinePath
from flatpush.planning.path.problem import DEGREE, GeometricNLP, GeometricProblem

__all__ = ["SlsqpResult", "solve_slsqp", "solve_slsqp_rounds"]


@dataclass(frozen=True, eq=False)
class SlsqpResult:
    """SLSQP's step 1.

    Attributes
    ----------
    success : bool
        SLSQP's own flag (the path is then timed and verified by the caller).
    status : str
        SLSQP's message.
    path : BSplinePath
    length : float
    iterations : int
    wall_time : float
        Seconds, construction of the functions included.
    n_variables, n_constraints, n_pairs : int
    max_violation : float
        Largest constraint violation at the returned point (in the units of each row).
    """

    success: bool
    status: str
    path: BSplinePath
    length: float
    iterations: int
    wall_time: float
    n_variables: int
    n_constraints: int
    n_pairs: int
    max_violation: float
    lines: NDArray[np.float64]


def _reduced(nlp: GeometricNLP, problem: GeometricProblem) -> tuple[ca.SX, ca.SX, ca.SX, int]:
    """Substitute the lifted derivatives ``Z = B P``; drop their defining equalities."""
    n, m = nlp.n_control, nlp.n_pairs
    x = nlp.x
    P = ca.reshape(x[: 2 * n], n, 2)
    Zsym = [d for d in nlp.derivs]
    values = [ca.DM(b) @ P for b in problem.basis[: len(Zsym)]]
    n_lift = sum(int(z.numel()) for z in Zsym)  # the first rows of g define them
    g = ca.substitute(
        nlp.g[n_lift:], ca.vertcat(*[ca.vec(z) for z in Zsym]), ca.vertcat(*[ca.vec(v) for v in values])
    )
    f = ca.substitute(
        nlp.length + nlp.regularisation,
        ca.vertcat(*[ca.vec(z) for z in Zsym]),
        ca.vertcat(*[ca.vec(v) for v in values]),
    )
    return x[: 2 * n + 3 * m], f, g, n_lift


def solve_slsqp(
    problem: GeometricProblem,
    initial_control_points: NDArray[np.float64],
    pairs: NDArray[np.intp],
    hyperplanes: NDArray[np.float64] | None = None,
    eliminate: bool = True,
    max_iter: int = 500,
    ftol: float = 1e-8,
    time_limit: float = np.inf,
) -> SlsqpResult:
    """One SLSQP solve of step 1 with the given pairs (see :meth:`GeometricProblem.build`).

    ``time_limit`` [s] stops SLSQP between iterations (the result is then unsuccessful).
    """
    t0 = time.perf_counter()
    nlp = problem.build(initial_control_points, pairs, hyperplanes)
    if eliminate:
        x, f, g, n_lift = _reduced(nlp, problem)
        x0 = nlp.x0[: x.numel()]
        lbg, ubg = nlp.lbg[n_lift:], nlp.ubg[n_lift:]
    else:
        x, f, g, x0, lbg, ubg = nlp.x, nlp.length + nlp.regularisation, nlp.g, nlp.x0, nlp.lbg, nlp.ubg
    fun = ca.Function("f", [x], [f, ca.gradient(f, x)])
    eq = np.flatnonzero(lbg == ubg)
    lo = np.flatnonzero((lbg != ubg) & np.isfinite(lbg))
    hi = np.flatnonzero((lbg != ubg) & np.isfinite(ubg))
    g_eq = g[eq.tolist()] - ca.DM(lbg[eq])
    g_in = ca.vertcat(g[lo.tolist()] - ca.DM(lbg[lo]), ca.DM(ubg[hi]) - g[hi.tolist()])
    cons_eq = ca.Function("g_eq", [x], [g_eq, ca.jacobian(g_eq, x)])
    cons_in = ca.Function("g_in", [x], [g_in, ca.jacobian(g_in, x)])

    def objective(v: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        val, grad = fun(v)
        return float(val), grad.full().ravel()

    def dense(fn: ca.Function) -> tuple[Any, Any]:
        """Value and dense jacobian of ``fn``, evaluated once per point through CasADi buffers."""
        rows, cols = (np.asarray(i, dtype=np.intp) for i in fn.sparsity_out(1).get_triplet())
        shape = (fn.size1_out(0), fn.size1_in(0))
        arg = np.zeros(shape[1])
        val = np.zeros(shape[0])
        nz = np.zeros(rows.size)
        buf, evaluate = fn.buffer()
        # CasADi's stubs ask for a byte size as well; its documented Python form (and SWIG
        # binding) takes the memoryview alone
        buf.set_arg(0, memoryview(arg))  # type: ignore[call-arg, arg-type]
        buf.set_res(0, memoryview(val))  # type: ignore[call-arg, arg-type]
        buf.set_res(1, memoryview(nz))  # type: ignore[call-arg, arg-type]
        last: list[NDArray[np.float64]] = []

        def both(v: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
            if not last or not np.array_equal(last[0], v):
                arg[:] = v
                evaluate()  # writes val and nz
                jac = np.zeros(shape)
                jac[rows, cols] = nz
                last[:] = [np.array(v), val.copy(), jac]
            return last[1], last[2]

        both.keep_alive = (buf, fn)  # type: ignore[attr-defined]  # evaluate() writes through buf
        return (lambda v: both(v)[0].copy()), (lambda v: both(v)[1])

    eq_fun, eq_jac = dense(cons_eq)
    in_fun, in_jac = dense(cons_in)
    constraints = [
        {"type": "eq", "fun": eq_fun, "jac": eq_jac},
        {"type": "ineq", "fun": in_fun, "jac": in_jac},
    ]

    def stop_after_limit(intermediate_result: Any) -> None:
        if time.perf_counter() - t0 > time_limit:
            raise StopIteration

    sol = minimize(
        objective,
        x0,
        jac=True,
        method="SLSQP",
        constraints=constraints,
        options={"maxiter": max_iter, "ftol": ftol},
        callback=stop_after_limit,
    )
    xs = np.asarray(sol.x, dtype=np.float64)
    P, H = nlp.unpack(np.concatenate([xs, np.zeros(max(0, nlp.x0.size - xs.size))]))
    viol = max(
        float(np.max(np.abs(eq_fun(xs)), initial=0.0)),
        float(np.max(-in_fun(xs), initial=0.0)),
    )
    path = BSplinePath(problem.knots, P, DEGREE)
    return SlsqpResult(
        bool(sol.success),
        str(sol.message),
        path,
        path.length,
        int(sol.nit),
        time.perf_counter() - t0,
        int(x.numel()),
        int(eq.size + lo.size + hi.size),
        int(pairs.shape[0]),
        viol,
        H,
    )


def solve_slsqp_rounds(
    problem: GeometricProblem,
    initial_control_points: NDArray[np.float64],
    max_rounds: int = 4,
    eliminate: bool = True,
    max_iter: int = 500,
    time_limit: float = np.inf,
) -> SlsqpResult:
    """:func:`flatpush.planning.path.problem.solve_geometric` with SLSQP in place of IPOPT."""
    opts = problem.options
    P = np.asarray(initial_control_points, dtype=np.float64)
    window = max(2, opts.n_grid // 10)
    pairs = problem.near_pairs(P, opts.activation_distance, window)
    hyper: NDArray[np.float64] | None = None
    t0 = time.perf_counter()
    iters = 0
    result: SlsqpResult | None = None
    for _ in range(max_rounds):
        left = time_limit - (time.perf_counter() - t0)
        result = solve_slsqp(problem, P, pairs, hyper, eliminate, max_iter, time_limit=left)
        iters += result.iterations
        P = result.path.control_points
        near = problem.near_pairs(P, 0.5 * opts.activation_distance, 1)
        known = {tuple(p) for p in pairs.tolist()}
        extra = np.array([p for p in near.tolist() if tuple(p) not in known], dtype=np.intp).reshape(-1, 2)
        if extra.shape[0] == 0 or not result.success:
            break
        hyper = np.vstack([result.lines, problem._hyperplanes(P, extra)])
        pairs = np.vstack([pairs, extra])
    assert result is not None
    return SlsqpResult(
        result.success,
        result.status,
        result.path,
        result.length,
        iters,
        time.perf_counter() - t0,
        result.n_variables,
        result.n_constraints,
        result.n_pairs,
        result.max_violation,
        result.lines,
    )
