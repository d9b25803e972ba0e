"""Sequential convex programming on few unknowns: a trust-region SQP with an l1 penalty.

The planner's problems have few true unknowns (the free control points of a spline, and
for the joint stage a slowness per grid node) but many nonlinear constraints that are
cheap to linearise: collision rows, the contact bound, the pusher's limits. Each
iteration here linearises them at the current point (a :class:`LocalModel`, computed by
the caller), and solves one small dense QP with DAQP (Arnström, Bemporad and Axehill, "A
dual active-set solver for embedded quadratic programming using recursive LDL^T
updates", IEEE TAC 2022):

    minimise    g' d + d' H d / 2 + mu sum(t)
    subject to  r_i + J_i d <= t_i  (rows violated at the current point),  t >= 0
                r_i + J_i d <= 0    (the others)
                |d_k| <= radius_k   (the trust region, a box)

The step is accepted where the l1 merit ``f + mu sum(max(r, 0))`` falls by at least a
tenth of what the QP predicted, and the box then grows or shrinks with the agreement.
Rows may differ from one point to the next (collision pairs come and go): the merit is
always taken over the rows of the point it is evaluated at. The QP stays feasible at
``d = 0``, so every iteration makes progress or shrinks the box.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import daqp
import numpy as np
from numpy.typing import NDArray

__all__ = ["LocalModel", "SCPOptions", "SCPResult", "minimize"]

_PROXIMAL = (1e-8, 1e-5, 1e-3)  # DAQP's proximal weights, tried in turn


@dataclass(frozen=True, eq=False)
class LocalModel:
    """A problem's objective and constraints linearised at one point ``q``.

    Attributes
    ----------
    objective : float
        f(q).
    gradient : ndarray, shape (n,)
    hessian : ndarray, shape (n, n)
        Positive semidefinite model of f's curvature.
    rows : ndarray, shape (m,)
        Constraint values r(q); feasible where <= 0, in the units of ``q`` (so that one
        penalty weighs them alike).
    jacobian : ndarray, shape (m, n)
    """

    objective: float
    gradient: NDArray[np.float64]
    hessian: NDArray[np.float64]
    rows: NDArray[np.float64]
    jacobian: NDArray[np.float64]

    @property
    def violation(self) -> float:
        """Largest constraint violation, 0 when feasible."""
        return float(max(self.rows.max(initial=0.0), 0.0))

    def merit(self, penalty: float) -> float:
        """``f + penalty * sum(max(r, 0))``."""
        return self.objective + penalty * float(np.sum(np.maximum(self.rows, 0.0)))


@dataclass(frozen=True)
class SCPOptions:
    """Settings of :func:`minimize`.

    Attributes
    ----------
    radius : float or ndarray
        Initial half-width of the trust-region box, per unknown or for all.
    min_radius : float
        The iteration stops when the box (relative to ``radius``) shrinks below this.
    max_iter : int
        QP solves at most.
    tol : float
        Converged when the predicted decrease of the merit is below ``tol * (1 + |f|)``
        and the point is feasible.
    feasibility_tol : float
        Largest violation of a row that counts as feasible, in the rows' units.
    penalty : float
        Initial weight of the l1 penalty; it grows to twice the largest multiplier, up
        to ``max_penalty``.
    max_penalty : float
    deadline : float
        ``time.perf_counter()`` value after which no new iteration starts (inf: none).
    """

    radius: float | NDArray[np.float64] = 1.0
    min_radius: float = 1e-9
    max_iter: int = 200
    tol: float = 1e-10
    feasibility_tol: float = 1e-9
    penalty: float = 10.0
    max_penalty: float = 1e4
    deadline: float = float("inf")


@dataclass(frozen=True, eq=False)
class SCPResult:
    """Outcome of :func:`minimize`.

    Attributes
    ----------
    q : ndarray, shape (n,)
        The last accepted point.
    model : LocalModel
        The local model at ``q``.
    success : bool
        Converged to a feasible point.
    status : str
        ``'converged'``, ``'infeasible'`` (stalled at a point that violates rows),
        ``'stalled'`` (the box shrank to nothing at a feasible point before the predicted
        decrease fell below the tolerance), ``'max_iter'``, ``'time_limit'`` or
        ``'qp_failed'``.
    iterations : int
        QP solves.
    qp_time : float
        Seconds spent in the QP solver.
    """

    q: NDArray[np.float64]
    model: LocalModel
    success: bool
    status: str
    iterations: int
    qp_time: float


def _qp_step(
    m: LocalModel, penalty: float, radius: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float, float, bool]:
    """The QP step from ``m``: the step, the predicted merit decrease, the largest row
    multiplier, and whether DAQP solved it."""
    n = m.gradient.size
    violated = np.flatnonzero(m.rows > 0.0)
    k = violated.size
    rows = m.rows.size
    A = np.zeros((rows, n + k))
    A[:, :n] = m.jacobian
    A[violated, n + np.arange(k)] = -1.0
    H = np.zeros((n + k, n + k))
    H[:n, :n] = m.hessian
    scale = max(float(np.max(np.abs(np.diag(m.hessian)), initial=0.0)), 1.0)
    H[np.diag_indices(n + k)] += 1e-10 * scale
    f = np.concatenate([m.gradient, np.full(k, penalty)])
    upper = np.concatenate([radius, np.full(k, 1e30), -m.rows])
    lower = np.concatenate([-radius, np.zeros(k), np.full(rows, -1e30)])
    sense = np.zeros(upper.size, dtype=np.int32)
    # DAQP's proximal iterations keep it from cycling on the near-parallel rows that
    # neighbouring grid points give; a larger proximal weight where it still cycles
    for eps in _PROXIMAL:
        x, _, flag, info = daqp.solve(H, f, A, upper, lower, sense, eps_prox=eps)
        if flag in (1, 2) and np.all(np.isfinite(x)):
            break
    else:
        return np.zeros(n), 0.0, 0.0, False
    d, t = x[:n], x[n:]
    model_value = float(m.gradient @ d + 0.5 * d @ m.hessian @ d + penalty * np.sum(t))
    predicted = penalty * float(np.sum(m.rows[violated])) - model_value
    lam = np.asarray(info["lam"])[n + k :]
    return d, predicted, float(np.max(np.abs(lam), initial=0.0)), True


def minimize(
    local: Callable[[NDArray[np.float64]], LocalModel],
    q0: NDArray[np.float64],
    options: SCPOptions | None = None,
    accept: Callable[[NDArray[np.float64], LocalModel], None] | None = None,
) -> SCPResult:
    """Minimise a problem given by its local models, from ``q0``.

    Parameters
    ----------
    local : callable
        ``local(q)`` returns the :class:`LocalModel` at ``q``.
    q0 : ndarray, shape (n,)
    options : SCPOptions, optional
    accept : callable, optional
        Called with every accepted point and its model.

    Returns
    -------
    SCPResult
    """
    opts = options or SCPOptions()
    q = np.array(q0, dtype=np.float64)
    m = local(q)
    radius0 = np.broadcast_to(np.asarray(opts.radius, dtype=np.float64), q.shape).copy()
    shrink = 1.0  # the box is radius0 * shrink
    penalty = opts.penalty
    qp_time = 0.0
    status = "max_iter"
    iterations = 0
    for iterations in range(1, opts.max_iter + 1):
        if time.perf_counter() > opts.deadline:
            status = "time_limit"
            break
        t0 = time.perf_counter()
        d, predicted, lam, solved = _qp_step(m, penalty, radius0 * shrink)
        qp_time += time.perf_counter() - t0
        if not solved:
            status = "qp_failed"
            break
        if lam > 0.5 * penalty and penalty < opts.max_penalty:
            # an exact penalty needs more than the largest multiplier
            penalty = min(2.0 * lam, opts.max_penalty)
            continue
        feasible = m.violation <= opts.feasibility_tol
        if predicted <= opts.tol * (1.0 + abs(m.objective)):
            status = "converged" if feasible else "infeasible"
            break
        trial = local(q + d)
        actual = m.merit(penalty) - trial.merit(penalty)
        ratio = actual / predicted
        if ratio >= 0.1:
            q, m = q + d, trial
            if accept is not None:
                accept(q, m)
            if ratio >= 0.75 and np.max(np.abs(d) / (radius0 * shrink)) >= 0.9:
                shrink = min(2.0 * shrink, 1.0)
        else:
            shrink = 0.25 * min(shrink, float(np.max(np.abs(d) / radius0)))
        if shrink < opts.min_radius:
            status = "stalled" if feasible else "infeasible"
            break
    ok = status == "converged" or (status == "stalled" and m.violation <= opts.feasibility_tol)
    return SCPResult(q, m, ok, status, iterations, qp_time)
