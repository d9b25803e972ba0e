"""The joint stage: path and timing together for minimum time, by sequential convex programming.

The two-step method minimises length first and time second; once the turn-rate limit
binds, a slightly longer path with gentler turns is faster. This stage starts from a
timed path and minimises the duration over the free control points ``q`` of its spline,
with every geometric constraint of step 1
(:class:`~flatpush.planning.path.rows.PathConstraints`).

Every input is ``tau_dot`` times its unit-rate value ``u_geo`` (correction 4), so
under velocity limits alone the fastest timing of a path runs at the largest admissible
``tau_dot`` everywhere and takes ``T = int max_i |u_geo,i(tau; q)| / limit_i dtau``,
evaluated by the trapezoidal rule on timing nodes. The stage poses it in epigraph form:
the slowness ``s = 1 / tau_dot`` at each node is an unknown, with a row
``|u_geo,i(tau_k; q)| / limit_i <= s_k`` for each limit, so every QP weighs the speed and
the turn rate at each node together, ties included, instead of following the larger one
(the inputs' first and second derivatives come from
:func:`flatpush.flatness.input_expressions` on dual numbers). Where a limit rises between
nodes more than the rule allows, nodes are added there and the iteration goes on.

With acceleration limits, with ``z = tau_dot^2`` linear between nodes and rest at both
ends, a cell takes
``h (s_k + s_{k+1}) / 2`` to second order and an end cell ``2 h s``; the velocity limits read
``|u_geo(tau_k; q)| <= limit * s_k``, and the acceleration of ``u = u_geo / s`` along a
cell ``du/dt = (u_geo' s - u_geo s') / s^3``, with the differences of the cell's end values
in place of the derivatives.

The timing found here only shapes the path: the planner times the result again with the
exact step 2 and verifies it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..._forward import ops2, seeded2
from ...flatness import input_expressions
from ...limits import Limits
from ...model import SliderPusher
from ...paths import BSplinePath
from ...timing import PiecewiseZTimeLaw
from .. import clock
from ..path.problem import DEGREE, GeometricProblem, basis_matrices
from ..path.rows import ControlPointMap, PathConstraints, PointOutputs, Rows, Terms
from ..scp import LocalModel, SCPOptions, SCPResult, minimize
from ..timing.fastest import graded_grid
from ..timing.optimal import optimal_timing

__all__ = ["JointResult", "solve_joint"]

_V_P, _OMEGA_P = 0, 1  # the outputs of the unit-rate inputs at the timing nodes


@dataclass(frozen=True, eq=False)
class JointResult:
    """Outcome of :func:`solve_joint`.

    Attributes
    ----------
    success : bool
        The iteration converged to a point that meets every row.
    status : str
        That of :func:`flatpush.planning.scp.minimize`.
    path : BSplinePath
        The last accepted path.
    T_estimate : float
        Its duration in the stage's own timing model [s].
    iterations : int
    wall_time : float
    """

    success: bool
    status: str
    path: BSplinePath
    T_estimate: float
    iterations: int
    wall_time: float


def timing_nodes(tau: NDArray[np.float64], per_cell: int) -> NDArray[np.float64]:
    """A grid with every cell cut into ``per_cell`` equal parts."""
    frac = np.arange(per_cell) / per_cell
    return np.append((tau[:-1, None] + np.diff(tau)[:, None] * frac).ravel(), tau[-1])


class _Joint:
    """The local models of the joint stage on one problem.

    The unknowns are the free control points ``q`` and the slowness ``s`` at the
    slowness nodes. Under velocity limits alone these are all the timing nodes, and
    the duration is the trapezoidal rule of ``s``. With acceleration limits
    (``from_rest``) the push starts and ends at rest: the slowness nodes are the interior
    ones, and the end cells take twice their time at the speed of their inner node.
    """

    def __init__(
        self,
        problem: GeometricProblem,
        start: BSplinePath,
        limits: Limits,
        nodes: NDArray[np.float64],
        s_scale: float,
        from_rest: bool,
    ) -> None:
        self.problem = problem
        self.limits = limits
        self.from_rest = from_rest
        self.constraints = PathConstraints(problem, start.control_points)
        cmap = self.constraints.map
        self.m = cmap.size
        basis = basis_matrices(problem.knots, problem.n_control, nodes, 5)
        self.node_basis = basis
        self.node_seeds = np.stack([b @ z for b in basis for z in (cmap.zx, cmap.zy)])
        h = np.diff(nodes)
        self.h = h
        #: the trapezoidal rule's weights of every node
        self.trapezoid = 0.5 * (np.concatenate([[0.0], h]) + np.concatenate([h, [0.0]]))
        if from_rest:
            self.at = np.arange(1, nodes.size - 1)
            weights = 0.5 * (h[:-1] + h[1:])
            weights[0] += 1.5 * h[0]
            weights[-1] += 1.5 * h[-1]
        else:
            self.at = np.arange(nodes.size)
            weights = self.trapezoid
        #: the slowness nodes' weights in the duration [s per unit slowness]
        self.weights = weights
        self.n_s = weights.size
        self.s_scale = s_scale  # seconds per metre of the geometric rows

    def split(self, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return x[: self.m], x[self.m :]

    def inputs(self, q: NDArray[np.float64]) -> tuple[PointOutputs, NDArray[np.float64]]:
        """``v_p`` and ``omega_p`` at unit rate at the timing nodes, and the path's
        derivatives there."""
        P = self.constraints.map.points(q)
        derivs = np.stack([b @ P for b in self.node_basis])
        duals = seeded2(derivs[1:].transpose(0, 2, 1).reshape(8, -1))
        pairs = [(None, None)] + [(duals[2 * k], duals[2 * k + 1]) for k in range(4)]
        model = self.problem.model
        expr = input_expressions(pairs, model.beta, model.alpha, ops2)
        return PointOutputs.of([expr["v_p"], expr["omega_p"]], self.node_seeds[2:]), derivs

    def needed(self, inputs: PointOutputs) -> NDArray[np.float64]:
        """The least slowness that meets the velocity limits at each slowness node."""
        lim = self.limits
        v = inputs.values[:, self.at]
        return np.maximum(np.abs(v[_V_P]) / lim.max_speed, np.abs(v[_OMEGA_P]) / lim.max_turn_rate)

    def length_hessian(self, derivs: NDArray[np.float64]) -> NDArray[np.float64]:
        """The Hessian of the path length in the unknowns (convex): T's curvature model
        where the rows give none."""
        d1 = derivs[1]
        s = np.linalg.norm(d1, axis=1)
        u = d1 / s[:, None]
        ws = self.trapezoid / s
        jx, jy = self.node_seeds[2], self.node_seeds[3]
        hxy = jx.T @ ((-ws * u[:, 0] * u[:, 1])[:, None] * jy)
        return (
            jx.T @ ((ws * (1.0 - u[:, 0] ** 2))[:, None] * jx)
            + jy.T @ ((ws * (1.0 - u[:, 1] ** 2))[:, None] * jy)
            + hxy
            + hxy.T
        )

    def velocity_rows(self, s: NDArray[np.float64], inputs: PointOutputs) -> Rows:
        """``w_k (|u_geo| / limit - s_k) <= 0`` [s] at the slowness nodes."""
        w, n, m, nodes = self.weights, self.n_s, self.m, self.at
        values, jacs, ats, coefs = [], [], [], []
        limited: list[tuple[int, float, tuple[float, ...]]] = [(_V_P, self.limits.max_speed, (1.0,))]
        if not self.limits.is_holonomic:  # a holonomic pusher's velocity turns at any rate
            limited.append((_OMEGA_P, self.limits.max_turn_rate, (1.0, -1.0)))
        for output, limit, signs in limited:
            g, gj = inputs.values[output, nodes], inputs.jacobian[output, nodes]
            for sign in signs:
                scale = w * sign / limit
                values.append(scale * g - w * s)
                jac = np.zeros((n, m + n))
                jac[:, :m] = scale[:, None] * gj
                jac[np.arange(n), m + np.arange(n)] = -w
                jacs.append(jac)
                ats.append(nodes)
                coef = np.zeros((n, 2))
                coef[:, output] = scale
                coefs.append(coef)
        count = sum(v.size for v in values)
        terms = (Terms(inputs, np.arange(count), np.concatenate(ats), np.vstack(coefs)),)
        return Rows.of(7, np.concatenate(values), np.vstack(jacs), terms)

    def acceleration_rows(self, s: NDArray[np.float64], inputs: PointOutputs) -> Rows:
        """``|du/dt| <= limit`` on every cell [s], from rest: the interior cells' rows
        times ``s_m^2 / limit`` and the end cells' times ``s / (2 limit)``.

        For a holonomic pusher they bound the tangential part of its acceleration, the
        speed's rate, alone: the stage's paths are timed again by step 2, which holds the
        whole vector to its limit."""
        lim, n, m, h = self.limits, self.n_s, self.m, self.h
        values: list[NDArray[np.float64]] = []
        jacs: list[NDArray[np.float64]] = []
        ats: list[NDArray[np.intp]] = []
        coefs: list[NDArray[np.float64]] = []
        term_rows: list[NDArray[np.intp]] = []
        rows = 0  # rows so far
        for output, limit in ((_V_P, lim.max_accel), (_OMEGA_P, lim.max_angular_accel)):
            if limit is None:
                continue
            g, gj = inputs.values[output], inputs.jacobian[output]
            # the interior cells, between interior nodes k and k + 1 (slowness k - 1, k)
            k = np.arange(1, n)
            a, b, ja, jb = g[k], g[k + 1], gj[k], gj[k + 1]
            sa, sb, hc = s[:-1], s[1:], h[1:-1]
            sm, ds = 0.5 * (sa + sb), sb - sa
            dg, gm = b - a, 0.5 * (a + b)
            for sign in (1.0, -1.0):
                val = sign * (dg / sm - gm * ds / sm**2) / limit - hc * sm
                d_dg, d_gm = sign / (limit * sm), -sign * ds / (limit * sm**2)
                d_ds = -sign * gm / (limit * sm**2)
                d_sm = sign * (-dg / sm**2 + 2.0 * gm * ds / sm**3) / limit - hc
                ca, cb = 0.5 * d_gm - d_dg, 0.5 * d_gm + d_dg
                jac = np.zeros((val.size, m + n))
                jac[:, :m] = ca[:, None] * ja + cb[:, None] * jb
                idx = np.arange(val.size)
                jac[idx, m + idx] = 0.5 * d_sm - d_ds
                jac[idx, m + idx + 1] = 0.5 * d_sm + d_ds
                values.append(val)
                jacs.append(jac)
                for node, c in ((k, ca), (k + 1, cb)):  # a term for each node of the cell
                    ats.append(node)
                    coef = np.zeros((val.size, 2))
                    coef[:, output] = c
                    coefs.append(coef)
                    term_rows.append(rows + idx)
                rows += val.size
            # the end cells, from rest: |u_geo(end)| / (2 h s^2) <= limit
            for end, j, hk in ((0, 0, h[0]), (g.size - 1, n - 1, h[-1])):
                for sign in (1.0, -1.0):
                    c = sign / (2.0 * limit * s[j])
                    row = np.zeros((1, m + n))
                    row[0, :m] = c * gj[end]
                    row[0, m + j] = -sign * g[end] / (2.0 * limit * s[j] ** 2) - hk
                    values.append(np.array([c * g[end] - hk * s[j]]))
                    jacs.append(row)
                    ats.append(np.array([end]))
                    coef = np.zeros((1, 2))
                    coef[0, output] = c
                    coefs.append(coef)
                    term_rows.append(np.array([rows]))
                    rows += 1
        terms = (Terms(inputs, np.concatenate(term_rows), np.concatenate(ats), np.vstack(coefs)),)
        return Rows.of(8, np.concatenate(values), np.vstack(jacs), terms)

    def local(self, x: NDArray[np.float64]) -> LocalModel:
        """The local model at ``x``, with the slowness lifted to meet the velocity limits.

        The duration is linear in the slowness; its curvature model in the control
        points is that of the path length, where the rows give none.
        """
        q, s = self.split(x)
        c = self.constraints
        fp = c.footprint(q)
        inputs, derivs = self.inputs(q)
        s = np.maximum(s, self.needed(inputs))
        n, m = self.n_s, self.m
        blocks = [
            c.rows(q, fp, keep=c.activation).scaled(self.s_scale).padded(n),
            self.velocity_rows(s, inputs),
        ]
        if self.from_rest:
            blocks.append(self.acceleration_rows(s, inputs))
        rows = Rows.stack(blocks)
        T = float(self.weights @ s)
        grad = np.concatenate([np.zeros(m), self.weights])
        hess = np.zeros((m + n, m + n))
        hess[:m, :m] = (T / c.length0) * self.length_hessian(derivs)
        # the slowness enters linearly; a small curvature keeps the QP strictly convex
        # without moving its solution from the rows that bound it
        hess[np.arange(m, m + n), np.arange(m, m + n)] = 1e-1 * self.weights / s
        return LocalModel(
            np.concatenate([q, s]),
            T,
            grad,
            hess,
            rows.values,
            rows.jacobian,
            rows.keys,
            lambda lam: rows.curvature(lam, m),
        )


def solve_joint(
    problem: GeometricProblem,
    path: BSplinePath,
    limits: Limits,
    law: PiecewiseZTimeLaw,
    max_iter: int = 100,
    deadline: float = float("inf"),
    per_cell: int = 1,
    first_decrease: float = 0.0,
    tol: float = 1e-5,
) -> JointResult:
    """Minimise the duration over path and timing jointly, from a timed path.

    Parameters
    ----------
    problem : GeometricProblem
        The geometric problem (spline, grid, obstacles, options) of ``path``.
    path : BSplinePath
        The start, on ``problem``'s spline.
    limits : Limits
    law : PiecewiseZTimeLaw
        The start's timing (its slowness starts the iteration's).
    max_iter : int
        QP solves at most.
    deadline : float
        ``clock.now()`` value after which the iterations stop.
    per_cell : int
        The timing nodes cut every cell of the problem's grid into this many
        (:attr:`~flatpush.planning.options.PlannerOptions.joint_nodes_per_cell`).
    first_decrease : float
        Stop at once where the first step promises less than this fraction of the
        duration (:attr:`~flatpush.planning.scp.SCPOptions.first_decrease`).
    tol : float
        Converged where a step promises less than this fraction of the duration.

    Returns
    -------
    JointResult
    """
    t0 = clock.now()
    size = max(problem.model.width, problem.model.length)
    options = SCPOptions(
        radius=START_RADIUS * size,
        max_growth=MAX_GROWTH,
        max_iter=max_iter,
        tol=tol,
        feasibility_tol=1e-7 * law.T,
        deadline=deadline,
        first_decrease=first_decrease,
    )
    q = ControlPointMap.of(problem).unknowns(path.control_points)
    s_scale = law.T / max(path.length, 1e-300)
    # the path's shape under the velocity limits first, the ratios' integral on nodes
    # refined where the limits rise between them
    velocity = replace(limits, max_accel=None, max_angular_accel=None)
    nodes = timing_nodes(problem.tau, per_cell)
    iterations = 0
    radius = np.full(q.size, START_RADIUS * size)
    for round_ in range(1 + PEAK_ROUNDS):
        joint = _Joint(problem, path, velocity, nodes, s_scale, from_rest=False)
        s = joint.needed(joint.inputs(q)[0])
        # half the iterations left, so that the nodes are refined before they run out
        left = max_iter - iterations
        opts = replace(
            options,
            radius=np.concatenate([radius, 0.5 * s]),
            max_iter=left if round_ == PEAK_ROUNDS else max(left // 2, min(left, MIN_ROUND)),
            first_decrease=first_decrease if round_ == 0 else 0.0,
        )
        result = minimize(joint.local, np.concatenate([q, s]), opts)
        iterations += result.iterations
        q = result.point[: joint.m]
        # the next round goes on from about the last round's trust region
        radius = np.clip(4.0 * result.radius[: joint.m], 1e-3 * START_RADIUS * size, START_RADIUS * size)
        out = BSplinePath(problem.knots, joint.constraints.map.points(q), DEGREE)
        if result.status == "no_gain":
            break
        extra = _underestimated(problem.model, out, velocity, nodes)
        if extra.size == 0 or iterations >= max_iter or result.status == "time_limit":
            break
        nodes = np.union1d(nodes, extra)  # a node in the middle of each, and on from here
    if limits.has_accel_limits and result.status != "no_gain":
        # then with the accelerations, the slowness an unknown too, from the path's timing
        start = optimal_timing(problem.model, out, limits, grid=graded_grid(out, 200), polish=False)
        if start.time_law is not None:
            result, out = _with_accelerations(problem, out, limits, start.time_law, s_scale, options)
            iterations += result.iterations
    return JointResult(
        result.success, result.status, out, result.model.objective, iterations, clock.now() - t0
    )


#: The joint stage's first trust region, relative to the slider's larger side: the turn
#: rate, from the path's fourth derivative, changes fast with the control points.
START_RADIUS = 0.05

#: The trust region grows to this multiple of its first size at most: the fastest path may
#: lie far from the start, a slider's size or more at many control points.
MAX_GROWTH = 16.0

#: QP solves of the joint stage's phase with the accelerations, at most.
ACCEL_ITERATIONS = 100


def _with_accelerations(
    problem: GeometricProblem,
    path: BSplinePath,
    limits: Limits,
    law: PiecewiseZTimeLaw,
    s_scale: float,
    options: SCPOptions,
) -> tuple[SCPResult, BSplinePath]:
    """The joint stage with acceleration limits: control points and slowness together,
    from ``path`` timed by ``law``, for :data:`ACCEL_ITERATIONS` QP solves at most."""
    nodes = problem.tau
    s = _slowness(nodes, law)[1:-1]
    s = np.where(np.isfinite(s), s, np.max(s[np.isfinite(s)], initial=law.T))
    joint = _Joint(problem, path, limits, nodes, s_scale, from_rest=True)
    q = joint.constraints.map.unknowns(path.control_points)
    size = max(problem.model.width, problem.model.length)
    radius = np.concatenate([np.full(joint.m, 0.25 * size), 0.5 * s])
    opts = replace(options, radius=radius, max_iter=ACCEL_ITERATIONS, first_decrease=0.0)
    result = minimize(joint.local, np.concatenate([q, s]), opts)
    return result, BSplinePath(problem.knots, joint.constraints.map.points(result.point[: joint.m]), DEGREE)


#: Rounds of :func:`solve_joint` with timing nodes added where the limits rise between nodes.
PEAK_ROUNDS = 6

#: QP solves of a round before the last, at least (where as many are left): each takes half
#: the iterations left.
MIN_ROUND = 10


def _underestimated(
    model: SliderPusher,
    path: BSplinePath,
    limits: Limits,
    nodes: NDArray[np.float64],
    per_cell: int = 4,
) -> NDArray[np.float64]:
    """Midpoints of the cells of ``nodes`` where the timing model, which sees the nodes
    only, underestimates the time by more than 1e-5 of the total: where the time of the
    cell at ``per_cell`` samples, ``int max(|u_geo| / limit) dtau`` by the trapezoidal rule,
    exceeds that of its two end nodes."""
    fine = timing_nodes(nodes, per_cell)
    derivs = path.derivatives(fine, up_to=4)
    expr = input_expressions([(derivs[k, :, 0], derivs[k, :, 1]) for k in range(5)], model.beta, model.alpha)
    ratio = np.maximum(np.abs(expr["v_p"]) / limits.max_speed, np.abs(expr["omega_p"]) / limits.max_turn_rate)
    h = np.diff(nodes)
    inner = ratio[:-1].reshape(-1, per_cell)
    ends = 0.5 * (ratio[:-1:per_cell] + ratio[per_cell::per_cell])
    sampled = (inner.sum(axis=1) - 0.5 * inner[:, 0] + 0.5 * ratio[per_cell::per_cell]) / per_cell
    excess = h * (sampled - ends)
    total = float(np.sum(h * ends))
    where = np.flatnonzero(excess > 1e-5 * total)
    return np.asarray(nodes[where] + 0.5 * h[where], dtype=np.float64)


def _slowness(tau: NDArray[np.float64], law: PiecewiseZTimeLaw) -> NDArray[np.float64]:
    """``1 / tau_dot`` of ``law`` at path coordinates (inf where it is at rest)."""
    z = np.interp(tau, law.grid, law.z)
    with np.errstate(divide="ignore"):
        return np.asarray(1.0 / np.sqrt(z), dtype=np.float64)
