"""Joint refinement of path and timing for minimum time, beyond the two-step method.

The two-step method minimises length first and time second; once the turn-rate limit binds,
a slightly longer path with gentler turns can be faster. :func:`refine_path` starts from
the two-step solution and minimises the duration over the B-spline control points and the
path rate ``w = tau_dot`` together, with every step-1 constraint (collisions,
``|c| <= a/2``, workspace, end poses) and the pusher's limits expressed through the flat
maps: ``v_p = w v_p_geo``, ``omega_p = w omega_geo`` (correction 4). The rates live on step
1's grid with its end cells halved towards the ends, and the duration is
``T = sum 2 h / (w_k + w_{k+1})``, exact for ``z = w^2`` linear in tau in each cell, both as
in the exact timing (the cells' durations are variables of the NLP, tied to the rates). The
velocity limits hold at the nodes and at three points inside every cell, the acceleration
limits at those three, through
``du/dt = z du_geo/dtau + (dz/dtau / 2) u_geo`` with ``z`` linear in the cell; without the
in-cell points the optimum hides peaks between the nodes. Separating lines are added where
the path comes near new obstacle pieces, as in step 1.

The timing found here only shapes the path: the planner times the refined path again with
the exact step 2 and verifies it, and keeps whichever of the two plans is faster.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csc_matrix

from ...errors import InvalidInputError
from ...flatness import flat_expressions
from ...limits import Limits
from ...paths import BSplinePath
from ...timing import PiecewiseZTimeLaw, cell_duration_residuals, cell_durations
from .. import clock
from ..path.problem import DEGREE, GeometricProblem, basis_matrices, ipopt_options
from ..timing.fastest import graded_ends

__all__ = ["RefineResult", "refine_path"]


@dataclass(frozen=True, eq=False)
class RefineResult:
    """Outcome of the joint refinement.

    Attributes
    ----------
    success : bool
    status : str
        IPOPT's return status.
    path : BSplinePath
        The refined path (the last iterate when unsuccessful).
    T_estimate : float
        The duration on the refinement grid [s] (the planner re-times the path exactly).
    iterations : int
    wall_time : float
    """

    success: bool
    status: str
    path: BSplinePath
    T_estimate: float
    iterations: int
    wall_time: float


def refine_path(
    problem: GeometricProblem,
    path: BSplinePath,
    law: PiecewiseZTimeLaw,
    limits: Limits,
    grid_factor: int = 1,
    max_iter: int = 3000,
    time_limit: float = 60.0,
    from_optimum: bool = False,
    progress: Callable[[str], None] | None = None,
) -> RefineResult:
    """Minimise the duration over path and timing jointly, from a two-step plan.

    Parameters
    ----------
    problem : GeometricProblem
        The step-1 problem the path was solved on (same knots and grid), or its
        :func:`~flatpush.planning.path.problem.subdivided` form.
    path : BSplinePath
        A verified plan's path on ``problem``'s spline (its control points start the
        refinement).
    law : PiecewiseZTimeLaw
        That plan's timing (it starts the path rate).
    limits : Limits
    grid_factor : int
        The refinement grid is this many times finer than step 1's (the limits hold at its
        nodes and at three points inside every cell).
    max_iter : int
        IPOPT iterations of all rounds together. A solve stopped by it returns its best
        feasible iterate (unsuccessful, but the planner still re-times and verifies it).
    time_limit : float
        Wall-clock budget of all rounds together [s]; IPOPT stops at it likewise. Unlike
        the iteration budget it makes the result depend on the machine's speed.
    from_optimum : bool
        Whether ``path`` is already a refined optimum, on a coarser spline (the planner's
        finer levels): IPOPT then starts with a small barrier (:data:`WARM_MU_INIT`), as
        it does in every round after the first anyway.
    progress : callable, optional
        Receives a line every :data:`PROGRESS_EVERY` seconds of a solve: its round, IPOPT's
        iteration and the duration on the refinement grid.

    Returns
    -------
    RefineResult
    """
    t0 = clock.now()
    opts = replace(problem.options, n_grid=grid_factor * problem.options.n_grid)
    problem = replace(problem, options=opts)
    if path.control_points.shape[0] != problem.n_control:
        raise InvalidInputError(
            f"path: expected {problem.n_control} control points (problem's spline), "
            f"got {path.control_points.shape[0]}"
        )
    window = max(2, opts.n_grid // 10)
    pairs = problem.near_pairs(path.control_points, opts.activation_distance, window)
    if problem.workspace is not None:
        # every grid point keeps inside the workspace: the minimum-time path moves further
        # from the start than step 1's, and a side it reaches without rows costs a restart
        # or leaves IPOPT locally infeasible
        pairs = np.unique(np.vstack([pairs, problem.all_wall_pairs()]), axis=0)
    start = path.control_points
    mu_init = WARM_MU_INIT if from_optimum else MU_INIT
    # the rates' grid: at rest at both ends, with z linear in a cell, each end cell costs
    # twice its time at full speed, a sizeable share of T on step 1's coarse grid; eight
    # halvings towards the ends leave 2^-8 of that, and step 2 re-times the result exactly
    grid = graded_ends(problem.tau, 8)
    w0 = np.sqrt(np.interp(grid, law.grid, law.z))
    rounds, iterations = 0, 0
    while True:
        rounds += 1
        budget = max(time_limit - (clock.now() - t0), 1.0)
        heard = None if progress is None else _prefixed(progress, f"round {rounds}: ")
        P, w, stats = _solve(
            problem, grid, start, pairs, w0, limits, max_iter - iterations, budget, mu_init, heard
        )
        iterations += int(stats.get("iter_count", 0))
        extra, crossed = problem.missing_pairs(P, pairs)
        if extra.shape[0] == 0 or rounds == 4 or clock.now() - t0 >= time_limit or iterations >= max_iter:
            break
        if crossed:
            P, w = _backed_off(problem, pairs, start, w0, P, w)
            extra = np.unique(np.vstack([extra, problem.missing_pairs(P, pairs)[0]]), axis=0)
        pairs = np.vstack([pairs, extra])
        start, w0 = P, w  # warm start: this round's path and rates, or a safe part of them
        mu_init = WARM_MU_INIT  # a start at or near an optimum, as on a finer level
    status = str(stats.get("return_status", "unknown"))
    if status == "User_Requested_Stop":  # only the deadline stops a solve
        status = "Maximum_WallTime_Exceeded"
    ok = bool(stats.get("success", False)) and extra.shape[0] == 0  # CasADi: acceptable counts
    T_est = float(np.sum(cell_durations(np.diff(grid), w)))
    return RefineResult(
        ok, status, BSplinePath(problem.knots, P, DEGREE), T_est, iterations, clock.now() - t0
    )


def _prefixed(progress: Callable[[str], None], head: str) -> Callable[[str], None]:
    """``progress`` with ``head`` before every line."""
    return lambda line: progress(head + line)


def _backed_off(
    problem: GeometricProblem,
    pairs: NDArray[np.intp],
    P0: NDArray[np.float64],
    w0: NDArray[np.float64],
    P1: NDArray[np.float64],
    w1: NDArray[np.float64],
    halvings: int = 6,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The furthest blend ``(1 - lam) P0 + lam P1``, and of the rates, whose footprints
    cross no obstacle piece they have no line for in ``pairs``, by bisection on ``lam``
    (``P0`` must be such a path).

    A round that ran into such pieces restarts from there, with lines for them and for the
    pieces near the blend. Restarting from the round's own start would lose its progress;
    the blended rates, rather than an exact timing of the blend, keep the start consistent
    with the round's iterate, from which IPOPT does not need its restoration phase.
    """
    lo, hi = 0.0, 1.0
    for _ in range(halvings):
        lam = 0.5 * (lo + hi)
        crossed = problem.missing_pairs(P0 + lam * (P1 - P0), pairs)[1]
        lo, hi = (lo, lam) if crossed else (lam, hi)
    return P0 + lo * (P1 - P0), w0 + lo * (w1 - w0)


def _into_limits(
    limits: ca.Function, x0: NDArray[np.float64], cell: NDArray[np.intp], margin: float = 0.995
) -> NDArray[np.float64]:
    """The start's path rates (the last ``n_pts`` entries of ``x0``), lowered where a limit
    is exceeded until every one holds with ``margin``.

    The two-step rates, interpolated onto the refinement grid, exceed the velocity limits
    inside some cells (with ``z`` linear in a cell, the interpolation cuts the exact
    timing's concave caps). Lowering only where a limit is exceeded keeps the start close to
    the two-step duration, where lowering the whole profile by its worst cell would slow
    all of it. The velocity limits grow with each node's rate, so lowering
    the rates of the offending nodes and cells' ends meets them in one pass. An
    acceleration limit also depends on the rates' differences (lowering single nodes made
    dents that broke it further): what it still lacks is scaled globally.

    Parameters
    ----------
    limits : casadi.Function
        ``x -> (lin, vel, acc)``, the limits as ``|value| <= 1``: ``lin`` at the nodes (one
        block of ``n_pts`` per limit, growing with the rate ``w``); ``vel`` (growing with
        ``z = w^2``) and ``acc`` at the points inside the cells, one block of ``cell.size``
        per limit, the point ``i`` of a block in cell ``cell[i]``.
    x0 : ndarray, shape (n_x,)
    cell : ndarray of int, shape (n_inner,)

    Returns
    -------
    ndarray, shape (n_pts,)
    """
    x = x0.copy()
    n_pts = int(cell.max()) + 2
    lin, vel, _ = (np.abs(np.asarray(v, dtype=np.float64).ravel()) for v in limits(x))
    scale = np.minimum(1.0, margin / np.maximum(lin.reshape(-1, n_pts).max(axis=0), 1e-300))
    worst = np.zeros(n_pts - 1)
    np.maximum.at(worst, np.tile(cell, vel.size // cell.size), vel)
    in_cell = np.sqrt(np.minimum(1.0, margin / np.maximum(worst, 1e-300)))
    scale[:-1] = np.minimum(scale[:-1], in_cell)
    scale[1:] = np.minimum(scale[1:], in_cell)
    x[-n_pts:] *= scale
    peaks = [float(np.max(np.abs(np.asarray(v)), initial=0.0)) for v in limits(x)]
    return x[-n_pts:] * min(
        1.0, margin / max(peaks[0], 1e-300), *(np.sqrt(margin / max(p, 1e-300)) for p in peaks[1:])
    )


# The refinement only shapes the path (the planner re-times it exactly and verifies it): it
# stops once the duration has settled (relative change below 1e-6 over 10 iterations) with
# the constraints met to 1e-7, instead of chasing the last digits of a badly conditioned
# optimum. A looser settling rule can stop a finer level before it improves on its start; a
# tighter one spends its budget on digits that step 2 does not keep. A restoration phase
# that regularises the Hessian beyond 1e6 has failed already, and its factorisations then
# grow slow (MUMPS reallocating): IPOPT gives up there.

#: IPOPT's initial barrier from a two-step plan. The start is feasible but far from the
#: optimum (T can drop by tens of percent): a larger barrier than step 1's suits it
#: better, and a small one risks a failed restoration from such a start.
MU_INIT = 1e-3
#: IPOPT's initial barrier from an optimum or near one: every round after the first (the
#: previous round's optimum, or a safe blend towards it) and the finer levels (an optimum
#: on the coarser spline). A large barrier first pushes such a start away from its active
#: limits, and its T far up, before it comes back; a small one keeps it near the optimum
#: it starts from.
WARM_MU_INIT = 1e-6
_REFINE_IPOPT = {
    "ipopt.tol": 1e-6,
    "ipopt.acceptable_tol": 1e-2,
    "ipopt.acceptable_iter": 10,
    "ipopt.acceptable_constr_viol_tol": 1e-7,
    "ipopt.acceptable_obj_change_tol": 1e-6,
    "ipopt.max_hessian_perturbation": 1e6,
    # MUMPS's working space beyond its estimate. IPOPT's default, 1000%, has the linear
    # solves spend much of their time allocating, for the same iterates; IPOPT enlarges
    # the space where a factorisation needs more
    "ipopt.mumps_mem_percent": 100,
}


#: Seconds between two progress lines of a solve.
PROGRESS_EVERY = 10.0


class _Monitor(ca.Callback):
    """IPOPT's iteration callback: stops the solve once a wall-clock deadline passes, and
    keeps the best feasible iterate.

    ``ipopt.max_wall_time`` is checked at the main algorithm's iterations only; a
    restoration phase can run far past it. The callback is called at every iteration of
    both (the solve then ends as ``User_Requested_Stop``, with the last iterate). A solve
    that fails can end far from where it was best (a barrier update can lead a settled
    solve into a restoration phase that fails much higher). The iterate with the lowest
    objective among those that meet every bound to :data:`FEASIBLE` is kept (``best``).
    CasADi passes the original problem's ``x``, ``f`` and ``g`` in the restoration phase
    too.

    With ``progress``, it also reports IPOPT's iteration and the duration (the sum of
    ``x[durations]``) every ``every`` seconds.
    """

    def __init__(
        self,
        bounds: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
        deadline: float,
        progress: Callable[[str], None] | None = None,
        durations: slice = slice(0, 0),
        every: float = PROGRESS_EVERY,
    ) -> None:
        ca.Callback.__init__(self)
        self.bounds, self.deadline = bounds, deadline
        self.n_x, self.n_g = bounds[0].size, bounds[2].size
        self.best: NDArray[np.float64] | None = None
        self.best_f = np.inf
        self.progress, self.durations, self.every = progress, durations, every
        self.calls = 0
        self.next_line = clock.now() + every
        self.construct("refine_monitor", {})

    def get_n_in(self) -> int:
        return int(ca.nlpsol_n_out())

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return str(ca.nlpsol_out(i))

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        size = {"f": 1, "x": self.n_x, "lam_x": self.n_x, "g": self.n_g, "lam_g": self.n_g}
        n = size.get(str(ca.nlpsol_out(i)))
        return ca.Sparsity.dense(n) if n else ca.Sparsity(0, 0)

    def eval(self, arg: Sequence[ca.DM]) -> list[int]:
        x, f, g = (np.asarray(v, dtype=np.float64).ravel() for v in arg[:3])  # nlpsol's outputs
        lbx, ubx, lbg, ubg = self.bounds
        worst = max(np.max(v, initial=-np.inf) for v in (lbx - x, x - ubx, lbg - g, g - ubg))
        if worst <= FEASIBLE and f[0] < self.best_f:
            self.best, self.best_f = x, float(f[0])
        self.calls += 1
        now = clock.now()
        if self.progress is not None and now >= self.next_line:
            T = float(np.sum(x[self.durations]))
            self.progress(f"iteration {self.calls - 1}, the iterate's T = {T:.4f} s on the refinement grid")
            self.next_line = now + self.every
        return [int(now > self.deadline)]


#: The largest violation of a bound [scaled units: the limits as ``|value| <= 1``, the lifted
#: derivatives and the lines in metres] of an iterate the monitor keeps: the refinement's
#: ``acceptable_constr_viol_tol``.
FEASIBLE = 1e-7


def _solve(
    problem: GeometricProblem,
    grid: NDArray[np.float64],
    control_points: NDArray[np.float64],
    pairs: NDArray[np.intp],
    w0: NDArray[np.float64],
    limits: Limits,
    max_iter: int,
    max_wall_time: float,
    mu_init: float,
    progress: Callable[[str], None] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], dict[str, Any]]:
    """One joint NLP: control points, path rates on ``grid`` (step 1's nodes among its
    own) and IPOPT's statistics."""
    model = problem.model
    nlp = problem.build(control_points, pairs, orders=5, start_speeds=True)
    d = nlp.derivs
    expr = flat_expressions([(dk[:, 0], dk[:, 1]) for dk in d], model.beta, model.alpha, ops=ca)
    tau = problem.tau
    n_pts = grid.size
    W = ca.SX.sym("w", n_pts)
    # the cells' durations are variables, tied to the rates by a bilinear equation, and the
    # objective is their sum: written as the sum of 2 h / (w_k + w_k+1) directly, its
    # curvature grows as 1 / w^3 towards the resting ends, and IPOPT converges more slowly
    dt = ca.SX.sym("dt", n_pts - 1)
    # every limit as |expression| / bound <= 1; the velocities grow with w, the squared
    # velocities and the accelerations with z = w^2. Inside the cells z is linear in tau, and
    # ``du/dt = z du_geo/dtau + (dz/dtau / 2) u_geo`` (the cells do not straddle knots, so the
    # fifth derivative is continuous inside them)
    frac = np.array([0.25, 0.5, 0.75])
    k = np.repeat(np.arange(n_pts - 1), frac.size)
    f = np.tile(frac, n_pts - 1)
    inner = grid[k] + f * np.diff(grid)[k]
    on_tau = np.isin(grid, tau)
    n_in = inner.size
    accel = [
        (name, bound)
        for name, bound in (("v_p", limits.max_accel), ("omega_p", limits.max_angular_accel))
        if bound is not None
    ]
    # lifted like the grid points' derivatives, so that each nonlinear expression depends
    # on one point's numbers (a small Hessian, and a fast build): at the points inside the
    # cells and at the timing grid's nodes between step 1's
    P_sym = ca.reshape(nlp.x[: 2 * nlp.n_control], nlp.n_control, 2)
    points = np.concatenate([inner, grid[~on_tau]])
    mats = basis_matrices(problem.knots, nlp.n_control, points, orders=6 if accel else 5)
    Z_in = ca.SX.sym("Z_in", points.size, 2 * len(mats))
    between = [Z_in[:, 2 * j : 2 * j + 2] for j in range(len(mats))]
    lift = [
        ca.vec(dj - ca.DM(csc_matrix(np.where(np.abs(m) > 1e-14, m, 0.0))) @ P_sym)
        for dj, m in zip(between, mats, strict=True)
    ]
    lift.append(cell_duration_residuals(dt, ca.DM(np.diff(grid)), W))
    Z_in0 = np.hstack([m @ control_points for m in mats])
    ex = flat_expressions([(dk[:, 0], dk[:, 1]) for dk in between[:5]], model.beta, model.alpha, ops=ca)
    # the unit-rate inputs at the timing grid's nodes, in its order
    order = np.argsort(np.concatenate([np.flatnonzero(on_tau), np.flatnonzero(~on_tau)])).tolist()
    linear = [
        W * ca.vertcat(expr[name], ex[name][n_in:])[order] / bound
        for name, bound in (("v_p", limits.max_speed), ("omega_p", limits.max_turn_rate))
    ]
    Zk, Zk1 = W[k.tolist()] ** 2, W[(k + 1).tolist()] ** 2
    z_inner = (1.0 - ca.DM(f)) * Zk + ca.DM(f) * Zk1
    quadratic = [
        z_inner * ex["v_p"][:n_in] ** 2 / limits.max_speed**2,
        z_inner * ex["omega_p"][:n_in] ** 2 / limits.max_turn_rate**2,
    ]
    if accel:
        dz = (Zk1 - Zk) / ca.DM(np.diff(grid)[k])
        lower, higher = ca.vec(Z_in[:, :10]), ca.vec(Z_in[:, 2:12])
        for name, bound in accel:
            rate = ca.jtimes(ex[name][:n_in], lower, higher)
            quadratic.append((z_inner * rate + 0.5 * dz * ex[name][:n_in]) / bound)
    x = ca.vertcat(nlp.x, ca.vec(Z_in), dt, W)
    x0 = np.concatenate([nlp.x0, Z_in0.ravel(order="F"), np.zeros(n_pts - 1), w0])
    lin, quad = ca.vertcat(*linear), ca.vertcat(*quadratic)
    vel, acc = ca.vertcat(*quadratic[:2]), ca.vertcat(*quadratic[2:])
    w0 = _into_limits(ca.Function("limits", [x], [lin, vel, acc]), x0, k)
    x0[-2 * n_pts + 1 :] = np.concatenate([cell_durations(np.diff(grid), w0), w0])
    n_lift = sum(e.numel() for e in lift)
    g = [nlp.g, *lift, lin, quad]
    lbg = [
        nlp.lbg,
        np.zeros(n_lift),
        np.concatenate([np.zeros(n_pts), np.full(lin.numel() - n_pts, -1.0)]),
        np.full(quad.numel(), -1.0),
    ]
    ubg = [nlp.ubg, np.zeros(n_lift), np.ones(lin.numel()), np.ones(quad.numel())]
    n_free = x.numel() - n_pts
    lbx = np.concatenate([np.full(n_free, -np.inf), np.zeros(n_pts)])
    ubx = np.concatenate([np.full(n_free, np.inf), np.full(n_pts, np.inf)])
    ubx[-n_pts] = ubx[-1] = 0.0  # at rest at both ends
    g_all = ca.vertcat(*g)
    bounds = (lbx, ubx, np.concatenate(lbg), np.concatenate(ubg))
    durations = slice(x.numel() - 2 * n_pts + 1, x.numel() - n_pts)
    monitor = _Monitor(bounds, clock.now() + max_wall_time, progress, durations)
    solver = ca.nlpsol(
        "refine",
        "ipopt",
        {"x": x, "f": ca.sum1(dt) + 1e-3 * nlp.regularisation, "g": g_all},
        ipopt_options(max_iter)
        | _REFINE_IPOPT
        | {
            "ipopt.mu_init": mu_init,
            "ipopt.max_wall_time": float(max_wall_time),
            "iteration_callback": monitor,
        },
    )
    sol = solver(x0=x0, lbx=bounds[0], ubx=bounds[1], lbg=bounds[2], ubg=bounds[3])
    stats = solver.stats()
    xs = np.asarray(sol["x"], dtype=np.float64).ravel()
    if not stats.get("success", False) and monitor.best is not None:  # acceptable is a success
        xs = monitor.best
    control_points, _ = nlp.unpack(xs)
    return control_points, xs[-n_pts:], stats
