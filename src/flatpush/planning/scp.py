"""Sequential convex programming on few unknowns: a trust-region SQP with an l1 penalty.

The planner's problems have few true unknowns (the free control points of a spline, and
for the joint stage a slowness per grid node) but many nonlinear constraints that are
cheap to linearise: collision rows, the contact bound, the pusher's limits. Each
iteration here linearises them at the current point (a :class:`LocalModel`, computed by
the caller), and solves one QP::

    minimise    g' d + d' H d / 2 + mu sum(t)
    subject to  r_i + J_i d <= t_i  (rows violated at the current point),  t >= 0
                r_i + J_i d <= 0    (the others)
                |d_k| <= radius_k   (the trust region, a box)

Rows that cannot reach zero anywhere in the box are left out of the QP. A QP of fewer than
:data:`SPARSE_FROM` unknowns goes to DAQP (Arnström, Bemporad and Axehill, "A dual
active-set solver for embedded quadratic programming using recursive LDL^T updates", IEEE
TAC 2022), dense, and the rows active in one QP start the next one's active set (matched by
their keys): the active set changes little from one iteration to the next, so a
warm-started dual active-set solve takes a few iterations. A larger QP goes to PIQP
(Schwan, Jiang, Kuhn and Jones, "PIQP: a proximal interior-point quadratic programming
solver", IEEE CDC 2023), sparse: where hundreds of rows are active, an interior point
method takes a few tens of iterations where an active-set method takes one per row.

The step is accepted where the l1 merit ``f + mu sum(max(r, 0))`` falls by at least a tenth
of what the QP predicted, and the box then grows or shrinks with the agreement. Rows may differ from one point to the next
(collision pairs come and go): the merit is always taken over the rows of the point it
is evaluated at. The QP stays feasible at ``d = 0``, so every iteration makes progress or
shrinks the box.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import daqp
import numpy as np
from numpy.typing import NDArray

from . import clock

__all__ = ["LocalModel", "SCPOptions", "SCPResult", "minimize"]

_PROXIMAL = (0.0, 1e-8, 1e-5, 1e-3)  # DAQP's proximal weights, tried in turn
#: DAQP's iterations at most: on the first try, and on each proximal retry (whose
#: iterations are each a QP solve), so that no degenerate QP holds up the iteration
_ITER_LIMITS = {0.0: 10000, 1e-8: 1000, 1e-5: 1000, 1e-3: 1000}
_ACTIVE = 1  # DAQP's flag of a row in the initial active set
_INF = 1e30  # DAQP's infinite bound


@dataclass(frozen=True, eq=False)
class LocalModel:
    """A problem's objective and constraints linearised at one point.

    Attributes
    ----------
    point : ndarray, shape (n,)
        The point. A model may move the point it was asked for to a better one (e.g. lift
        epigraph variables onto their bounds); the iteration then continues from it.
    objective : float
        f(point).
    gradient : ndarray, shape (n,)
    hessian : ndarray, shape (n, n)
        Positive semidefinite model of f's curvature.
    rows : ndarray, shape (m,)
        Constraint values r(point); feasible where <= 0, in units that one penalty weighs
        alike.
    jacobian : ndarray, shape (m, n)
    keys : ndarray of int, shape (m,)
        Identifiers of the rows, the same for the same constraint at any point (they carry
        the active set and the multipliers from one QP to the next); none: no warm start.
    row_curvature : callable, optional
        ``row_curvature(lam)``: ``sum_i lam_i H(r_i)`` for a multiplier of every row, in
        the leading unknowns (a square block). The QP's Hessian adds it, made positive
        semidefinite, with the last QP's multipliers: an SQP step.
    """

    point: NDArray[np.float64]
    objective: float
    gradient: NDArray[np.float64]
    hessian: NDArray[np.float64]
    rows: NDArray[np.float64]
    jacobian: NDArray[np.float64]
    keys: NDArray[np.int64] | None = field(default=None)
    row_curvature: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = field(default=None)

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
    max_growth : float
        The box never grows beyond ``max_growth * radius``: it doubles after a step that
        reaches its side and whose decrease the model predicted within a quarter.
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
        ``clock.now()`` value after which no new iteration starts (inf: none).
    first_decrease : float
        Stop at once, as ``'no_gain'``, where the first QP step predicts a decrease of the
        merit below this fraction of ``|f|``: the start is near an optimum already (the
        planner's finer splines start from the coarser one's).
    """

    radius: float | NDArray[np.float64] = 1.0
    max_growth: float = 1.0
    min_radius: float = 1e-6
    max_iter: int = 200
    tol: float = 1e-9
    feasibility_tol: float = 1e-9
    penalty: float = 10.0
    max_penalty: float = 1e4
    deadline: float = float("inf")
    first_decrease: float = 0.0


@dataclass(frozen=True, eq=False)
class SCPResult:
    """Outcome of :func:`minimize`.

    Attributes
    ----------
    model : LocalModel
        The local model at the last accepted point (``model.point``).
    success : bool
        Converged to a feasible point, or stalled at one.
    status : str
        ``'converged'``, ``'no_gain'`` (see :attr:`SCPOptions.first_decrease`),
        ``'infeasible'`` (stalled at a point that violates rows),
        ``'stalled'`` (the box shrank to nothing at a feasible point before the predicted
        decrease fell below the tolerance), ``'max_iter'``, ``'time_limit'`` or
        ``'qp_failed'``.
    iterations : int
        QP solves.
    qp_time : float
        Seconds spent in the QP solver.
    radius : ndarray
        The trust region's half-widths at the end (where a continuation may start).
    """

    model: LocalModel
    success: bool
    status: str
    iterations: int
    qp_time: float
    radius: NDArray[np.float64]

    @property
    def point(self) -> NDArray[np.float64]:
        """The last accepted point."""
        return self.model.point


@dataclass(frozen=True, eq=False)
class _Step:
    d: NDArray[np.float64]
    predicted: float  # predicted decrease of the merit
    largest_multiplier: float
    active_keys: NDArray[np.int64]
    multipliers: NDArray[np.float64]  # of the active rows
    violation_left: float  # the linearised violation after the step, over the violated rows


#: QPs of at least this many unknowns (step and slacks) go to PIQP's sparse interior point
#: method; smaller ones to DAQP, warm-started. Large joint-stage QPs have hundreds of
#: active rows, which a dual active-set method adds one at a time.
SPARSE_FROM = 100

#: PIQP's settings: single-threaded (the same result on any machine), tolerances below the
#: stages' feasibility tolerances, and iterative refinement of every KKT solve (the joint
#: stage's Hessians span ten decades, where the unrefined iteration stalls short of them).
_PIQP_SETTINGS = {
    "num_threads": 1,
    "eps_abs": 1e-9,
    "eps_rel": 1e-10,
    "max_iter": 250,
    "iterative_refinement_always_enabled": True,
}

#: A PIQP result at its iteration limit is kept where its primal and dual residuals and its
#: duality gap are below this, in the QP's own units (seconds in the joint stage, metres in
#: step 1): the step is still judged by the merit function, and the dense fallback takes
#: seconds on the ill-conditioned QPs where PIQP stalls short of its tolerances.
_PIQP_STALLED_TOL = 1e-5


@dataclass(frozen=True, eq=False)
class _QP:
    """``min f' x + x' H x / 2`` s.t. ``lower <= x <= upper`` on the first ``f.size``
    entries of the bounds and ``lower <= A x <= upper`` on the rest (DAQP's layout); the
    unknowns are the step ``d`` (``n``) then the slacks."""

    H: NDArray[np.float64]
    f: NDArray[np.float64]
    A: NDArray[np.float64]
    upper: NDArray[np.float64]
    lower: NDArray[np.float64]
    sense: NDArray[np.int32]


def _daqp(qp: _QP, deadline: float) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """DAQP's solution and row multipliers (None where it fails, within its iteration limits
    and the ``clock.now()`` deadline)."""
    n = qp.f.size
    # where DAQP cycles on the near-parallel rows that neighbouring grid points give, its
    # proximal iterations (a strictly convex QP each) are tried, with growing weights
    for eps in _PROXIMAL:
        left = deadline - clock.now()
        if left <= 0.0:
            return None
        x, _, flag, info = daqp.solve(
            qp.H,
            qp.f,
            qp.A,
            qp.upper,
            qp.lower,
            qp.sense,
            eps_prox=eps,
            iter_limit=_ITER_LIMITS[eps],
            time_limit=min(left, 1e6),
        )
        if flag in (1, 2) and np.all(np.isfinite(x)):
            return np.asarray(x), np.asarray(info["lam"])[n:]
    return None


def _piqp(qp: _QP) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """PIQP's (sparse) solution and row multipliers, in DAQP's sign convention (> 0 where
    the upper bound holds), None where it fails."""
    import piqp
    import scipy.sparse as sp

    n = qp.f.size

    def bound(v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.where(np.abs(v) >= _INF, np.copysign(np.inf, v), v)

    solver = piqp.SparseSolver()
    for name, value in _PIQP_SETTINGS.items():
        setattr(solver.settings, name, value)
    solver.setup(
        sp.csc_matrix(np.triu(qp.H)),
        qp.f,
        None,
        None,
        sp.csc_matrix(qp.A),
        bound(qp.lower[n:]),
        bound(qp.upper[n:]),
        bound(qp.lower[:n]),
        bound(qp.upper[:n]),
    )
    status = solver.solve()
    result = solver.result
    info = result.info
    stalled = (
        status == piqp.PIQP_MAX_ITER_REACHED
        and max(info.primal_res, info.dual_res, abs(info.primal_obj - info.dual_obj)) <= _PIQP_STALLED_TOL
    )
    if status != piqp.PIQP_SOLVED and not stalled:
        return None
    x = np.asarray(result.x)
    if not np.all(np.isfinite(x)):
        return None
    return x, np.asarray(result.z_u) - np.asarray(result.z_l)


def _qp_step(
    m: LocalModel,
    hessian: NDArray[np.float64],
    penalty: float,
    radius: NDArray[np.float64],
    warm: NDArray[np.int64],
    deadline: float,
) -> _Step | None:
    """The QP step from ``m`` with the given Hessian (None where the QP solvers fail),
    warm-started on the rows whose keys are in ``warm`` where DAQP solves it."""
    n = m.gradient.size
    reach = np.abs(m.jacobian) @ radius
    rows = np.flatnonzero(m.rows + reach >= 0.0)  # the others hold anywhere in the box
    values, jac = m.rows[rows], m.jacobian[rows]
    keys = None if m.keys is None else m.keys[rows]
    violated = np.flatnonzero(values > 0.0)
    k, n_rows = violated.size, rows.size
    A = np.zeros((n_rows, n + k))
    A[:, :n] = jac
    A[violated, n + np.arange(k)] = -1.0
    H = np.zeros((n + k, n + k))
    H[:n, :n] = hessian
    # the slacks' cost is linear: a small curvature keeps the QP strictly convex
    scale = max(float(np.max(np.diag(hessian), initial=0.0)), 1e-300)
    H[np.arange(n, n + k), np.arange(n, n + k)] = 1e-8 * scale
    f = np.concatenate([m.gradient, np.full(k, penalty)])
    upper = np.concatenate([radius, np.full(k, _INF), -values])
    lower = np.concatenate([-radius, np.zeros(k), np.full(n_rows, -_INF)])
    sense = np.zeros(upper.size, dtype=np.int32)
    if keys is not None and warm.size:
        sense[n + k :][np.isin(keys, warm)] = _ACTIVE
    qp = _QP(H, f, A, upper, lower, sense)
    solved = _piqp(qp) if n + k >= SPARSE_FROM and clock.now() < deadline else None
    # an interior point's multipliers of inactive rows and its slacks of mended rows are
    # near zero, not zero: below these they count as zero
    lam_floor, slack_floor = (1e-6 * max(1.0, penalty), 1e-8) if solved is not None else (0.0, 1e-12)
    if solved is None:
        solved = _daqp(qp, deadline)
    if solved is None:
        return None
    x, lam = solved
    d, t = x[:n], x[n:]
    model_value = float(m.gradient @ d + 0.5 * d @ hessian @ d + penalty * np.sum(t))
    predicted = penalty * float(np.sum(values[violated])) - model_value
    on = np.abs(lam) > lam_floor
    active = np.empty(0, dtype=np.int64) if keys is None else keys[on]
    # a row still violated at the step has the penalty as its multiplier: only the others
    # say whether the penalty is exact
    slack = np.zeros(n_rows, dtype=bool)
    slack[violated] = t > slack_floor * max(1.0, float(np.max(values[violated], initial=0.0)))
    largest = float(np.max(np.abs(lam[~slack]), initial=0.0))
    return _Step(d, predicted, largest, active, lam[on], float(np.sum(t)))


def _psd(matrix: NDArray[np.float64]) -> NDArray[np.float64]:
    """A positive definite matrix near ``matrix``: its eigenvalues raised to at least
    1e-8 of the largest."""
    w, v = np.linalg.eigh(0.5 * (matrix + matrix.T))
    floor = 1e-8 * max(float(np.max(np.abs(w), initial=0.0)), 1e-300)
    return np.asarray((v * np.maximum(w, floor)) @ v.T)


def _multipliers(m: LocalModel, keys: NDArray[np.int64], lam: NDArray[np.float64]) -> NDArray[np.float64]:
    """Multipliers of ``m``'s rows: ``lam`` where their keys are among ``keys``, else 0."""
    out = np.zeros(m.rows.size)
    if m.keys is None or keys.size == 0:
        return out
    order = np.argsort(keys)
    pos = np.searchsorted(keys, m.keys, sorter=order)
    pos = np.minimum(pos, keys.size - 1)
    hit = keys[order[pos]] == m.keys
    out[hit] = lam[order[pos[hit]]]
    return out


def _hessian(m: LocalModel, keys: NDArray[np.int64], lam: NDArray[np.float64]) -> NDArray[np.float64]:
    """The QP's Hessian at ``m``: the Lagrangian's, with the rows' curvature at the last
    QP's multipliers, made positive semidefinite."""
    if m.row_curvature is None:
        return m.hessian
    block = m.row_curvature(_multipliers(m, keys, lam))
    k = block.shape[0]
    out = m.hessian.copy()
    out[:k, :k] = _psd(out[:k, :k] + block)
    return out


def minimize(
    local: Callable[[NDArray[np.float64]], LocalModel],
    x0: NDArray[np.float64],
    options: SCPOptions | None = None,
) -> SCPResult:
    """Minimise a problem given by its local models, from ``x0``.

    Parameters
    ----------
    local : callable
        ``local(x)`` returns the :class:`LocalModel` at ``x`` (or at a point it moves
        ``x`` to).
    x0 : ndarray, shape (n,)
    options : SCPOptions, optional

    Returns
    -------
    SCPResult
    """
    opts = options or SCPOptions()
    m = local(np.array(x0, dtype=np.float64))
    radius0 = np.broadcast_to(np.asarray(opts.radius, dtype=np.float64), m.point.shape).copy()
    shrink = 1.0  # the box is radius0 * shrink
    penalty = opts.penalty
    qp_time = 0.0
    status = "max_iter"
    warm = np.empty(0, dtype=np.int64)  # the last QP's active rows
    lam = np.empty(0)  # and their multipliers
    first = True  # no step tried yet
    iterations = 0
    while iterations < opts.max_iter:
        iterations += 1
        if clock.now() > opts.deadline:
            status = "time_limit"
            break
        t0 = clock.now()
        step = _qp_step(m, _hessian(m, warm, lam), penalty, radius0 * shrink, warm, opts.deadline)
        qp_time += clock.now() - t0
        if step is None:  # DAQP failed on this QP (degenerate rows): a smaller box changes it
            shrink *= 0.25
            if shrink < opts.min_radius:
                status = "qp_failed"
                break
            continue
        warm, lam = step.active_keys, step.multipliers
        feasible = m.violation <= opts.feasibility_tol
        if penalty < opts.max_penalty:
            if feasible and step.largest_multiplier > 0.5 * penalty:
                # an exact penalty needs more than the largest multiplier (at an infeasible
                # point the rows that the step cannot mend all have the penalty as theirs)
                penalty = min(2.0 * step.largest_multiplier, opts.max_penalty)
                continue
            violated = float(np.sum(np.maximum(m.rows, 0.0)))
            if not feasible and step.violation_left > 0.9 * violated:
                # the step hardly mends the violation: weigh it more (steering)
                penalty = min(10.0 * penalty, opts.max_penalty)
                continue
        if step.predicted <= opts.tol * (1.0 + abs(m.objective)):
            status = "converged" if feasible else "infeasible"
            break
        if first and step.predicted < opts.first_decrease * abs(m.objective):
            status = "no_gain"
            break
        first = False
        trial = local(m.point + step.d)
        ratio = (m.merit(penalty) - trial.merit(penalty)) / step.predicted
        if ratio >= 0.1:
            m = trial
            if ratio >= 0.75 and np.max(np.abs(step.d) / (radius0 * shrink)) >= 0.9:
                shrink = min(2.0 * shrink, opts.max_growth)
        else:
            shrink = 0.25 * min(shrink, float(np.max(np.abs(step.d) / radius0)))
        if shrink < opts.min_radius:
            status = "stalled" if feasible else "infeasible"
            break
    ok = status in ("converged", "stalled", "no_gain") and m.violation <= opts.feasibility_tol
    return SCPResult(m, ok, status, iterations, qp_time, radius0 * shrink)
