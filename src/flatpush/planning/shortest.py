"""Step 1 by sequential convex programming: the shortest path as a series of small QPs.

The same problem as the IPOPT formulation of :mod:`flatpush.planning.geometric` (length
plus the paper's regularisation, over the control points of a clamped degree-5 B-spline,
with the contact bound ``|c| <= a/2``, a regular parametrisation, the workspace and the
clearance to every obstacle piece), solved on its true unknowns only: the free control
points. The end points are fixed and a given heading fixes the direction of the second
(or second to last) control point, so those enter as one distance along the heading.

The objective is convex in the control points (a sum of norms of linear maps plus a
quadratic), so its exact Hessian is the QP's. The constraints are linearised at every
iterate through the flat maps, with exact derivatives (:mod:`flatpush._forward`).
Collision avoidance keeps each footprint, at a grid point and the next, beyond a line:
the line of largest margin between the convex hull of the two footprints and the
obstacle piece, found at the current iterate (shapely). At a solution the lines are the
IPOPT formulation's separating lines, so both formulations have the same optima. Pairs of
grid cells and pieces are taken where the hull comes within the activation distance
(an STR-tree query), afresh at every iterate.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import shapely
from numpy.typing import NDArray

from .._forward import Dual, ops, seeded
from ..paths import BSplinePath
from .footprint import footprint_expressions
from .geometric import DEGREE, GeometricProblem, GeometricResult, kinked
from .scp import LocalModel, SCPOptions, minimize

__all__ = ["ControlPointMap", "FootprintModel", "solve_shortest"]

@dataclass(frozen=True, eq=False)
class ControlPointMap:
    """Control points as an affine map of the free unknowns: ``P = offset + (Zx q, Zy q)``.

    The first and last control points are the start and goal; with a heading given, the
    second (second to last) lies ``t >= 0`` along it from the first (last), and ``t`` is
    the unknown.

    Attributes
    ----------
    offset : ndarray, shape (n, 2)
    zx, zy : ndarray, shape (n, m)
    lead_rows : ndarray of int
        The unknowns that are heading leads ``t``.
    """

    offset: NDArray[np.float64]
    zx: NDArray[np.float64]
    zy: NDArray[np.float64]
    lead_rows: NDArray[np.intp]

    @classmethod
    def of(cls, problem: GeometricProblem) -> ControlPointMap:
        """The map of ``problem``'s end points and headings."""
        n = problem.n_control
        offset = np.zeros((n, 2))
        offset[0] = problem.start[:2]
        offset[-1] = problem.goal[:2]
        cols_x: list[NDArray[np.float64]] = []
        cols_y: list[NDArray[np.float64]] = []
        leads: list[int] = []

        def column(i: int, ex: float, ey: float) -> None:
            cx, cy = np.zeros(n), np.zeros(n)
            cx[i], cy[i] = ex, ey
            cols_x.append(cx)
            cols_y.append(cy)

        free = list(range(1, n - 1))
        for index, anchor, pose, sign in ((1, 0, problem.start, 1.0), (n - 2, n - 1, problem.goal, -1.0)):
            if pose[2] is None:
                continue
            free.remove(index)
            offset[index] = offset[anchor]
            leads.append(len(cols_x))
            column(index, -sign * np.sin(pose[2]), sign * np.cos(pose[2]))
        for i in free:
            column(i, 1.0, 0.0)
            column(i, 0.0, 1.0)
        return cls(offset, np.array(cols_x).T, np.array(cols_y).T, np.array(leads, dtype=np.intp))

    @property
    def size(self) -> int:
        """Number of unknowns."""
        return self.zx.shape[1]

    def points(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Control points (n, 2) of the unknowns ``q``."""
        return self.offset + np.column_stack([self.zx @ q, self.zy @ q])

    def unknowns(self, control_points: NDArray[np.float64]) -> NDArray[np.float64]:
        """The unknowns nearest to given control points (least squares): a start that
        misses a heading is projected onto it."""
        z = np.vstack([self.zx, self.zy])
        rhs = (np.asarray(control_points) - self.offset).ravel(order="F")
        q, *_ = np.linalg.lstsq(z, rhs, rcond=None)
        return np.asarray(q, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class FootprintModel:
    """The footprint on a problem's grid and its Jacobians with respect to the unknowns.

    Attributes
    ----------
    control_points : ndarray, shape (n, 2)
    derivs : ndarray, shape (3, N, 2)
        zeta, zeta', zeta'' on the grid.
    points : ndarray, shape (N, 5, 2)
        The four corners and the pusher's centre at each grid point [m].
    points_jac : ndarray, shape (N, 5, 2, m)
    c, c_jac : ndarray, shapes (N,), (N, m)
    speed2, speed2_jac : ndarray, shapes (N,), (N, m)
    d1_jac : ndarray, shape (N, 2, m)
        Jacobian of zeta' (linear in the unknowns).
    """

    control_points: NDArray[np.float64]
    derivs: NDArray[np.float64]
    points: NDArray[np.float64]
    points_jac: NDArray[np.float64]
    c: NDArray[np.float64]
    c_jac: NDArray[np.float64]
    speed2: NDArray[np.float64]
    speed2_jac: NDArray[np.float64]
    d1_jac: NDArray[np.float64]


class _Step1:
    """The local models of step 1 on one problem."""

    def __init__(self, problem: GeometricProblem, start_points: NDArray[np.float64]) -> None:
        self.problem = problem
        self.map = ControlPointMap.of(problem)
        model = problem.model
        m = self.map.size
        basis = problem.basis[:3]
        # seeds (x, y) of orders 0..2 against the unknowns: shape (6, N, m)
        self.seeds = np.stack([b @ z for b in basis for z in (self.map.zx, self.map.zy)])
        self.basis = basis
        dt = np.diff(problem.tau)
        self.weights = 0.5 * (np.concatenate([[0.0], dt]) + np.concatenate([dt, [0.0]]))
        self.length0 = float(np.sum(np.linalg.norm(np.diff(start_points, axis=0), axis=1)))
        self.speed2_bounds = np.array([0.25 * self.length0, 2.5 * self.length0]) ** 2
        self.cmax = model.contact_limit * (1.0 - problem.options.contact_margin)
        self.pieces = np.array([shapely.Polygon(p.vertices) for p in problem.obstacles.pieces], dtype=object)
        self.piece_vertices = [p.vertices for p in problem.obstacles.pieces]
        self.tree = shapely.STRtree(self.pieces) if self.pieces.size else None
        self.gap = problem.separation_gap
        self.activation = problem.options.activation_distance
        self.m = m

    # ---- geometry -------------------------------------------------------------------
    def footprint(self, q: NDArray[np.float64]) -> FootprintModel:
        """The footprint and its Jacobians at ``q``."""
        P = self.map.points(q)
        derivs = np.stack([b @ P for b in self.basis])  # (3, N, 2)
        duals = seeded(derivs.transpose(0, 2, 1).reshape(6, -1))
        fp = footprint_expressions(
            [(duals[2 * k], duals[2 * k + 1]) for k in range(3)], self.problem.model, ops
        )
        outs: list[Dual] = [
            *(v for pair in zip(fp.corners_x, fp.corners_y, strict=True) for v in pair),
            fp.pusher_x,
            fp.pusher_y,
            fp.c,
            fp.speed2,
        ]
        values = np.stack([o.v for o in outs])  # (12, N)
        grads = np.stack([o.d for o in outs])  # (12, 6, N)
        jac = np.einsum("osn,snm->onm", grads, self.seeds)  # (12, N, m)
        n_pts = derivs.shape[1]
        points = values[:10].T.reshape(n_pts, 5, 2)
        points_jac = jac[:10].transpose(1, 0, 2).reshape(n_pts, 5, 2, self.m)
        d1_jac = np.stack([self.seeds[2], self.seeds[3]], axis=1)
        return FootprintModel(P, derivs, points, points_jac, values[10], jac[10], values[11], jac[11], d1_jac)

    def collision_rows(self, fp: FootprintModel) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
        """Rows ``n . w + gap - h <= 0`` (h: the piece's least ``n . v``) for every cell of
        the grid near a piece: one line for the slider's corners at both ends of the cell
        (the largest margin from the hull of the two rectangles), one for the pusher's disk
        (from the segment between its two centres, ``r`` further); and the number of pairs."""
        if self.tree is None:
            return np.empty(0), np.empty((0, self.m)), 0
        pts = fp.points
        r = self.problem.model.pusher_radius
        corners = np.concatenate([pts[:-1, :4], pts[1:, :4]], axis=1)  # (N - 1, 8, 2)
        centres = np.stack([pts[:-1, 4], pts[1:, 4]], axis=1)  # (N - 1, 2, 2)
        jac = fp.points_jac
        corner_jac = np.concatenate([jac[:-1, :4], jac[1:, :4]], axis=1)
        centre_jac = np.stack([jac[:-1, 4], jac[1:, 4]], axis=1)
        values, jacs, pairs = [], [], 0
        for shapes, points, points_jac, radius in (
            (shapely.convex_hull(shapely.multipoints(corners)), corners, corner_jac, 0.0),
            (shapely.linestrings(centres), centres, centre_jac, r),
        ):
            cell, piece = self.tree.query(shapes, predicate="dwithin", distance=self.activation + radius)
            if cell.size == 0:
                continue
            pairs += int(cell.size)
            line = shapely.shortest_line(shapes[cell], self.pieces[piece])
            ends = shapely.get_coordinates(line).reshape(-1, 2, 2)
            normal = ends[:, 1] - ends[:, 0]
            touching = np.linalg.norm(normal, axis=1) < 1e-12
            if np.any(touching):  # overlapping: from the footprint's centre towards the piece's
                centre = shapely.get_coordinates(shapely.centroid(self.pieces[piece[touching]]))
                normal[touching] = centre - points[cell[touching]].mean(axis=1)
            normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
            support = np.array(
                [float(np.min(self.piece_vertices[o] @ nv)) for o, nv in zip(piece.tolist(), normal, strict=True)]
            )
            w = np.einsum("pkd,pd->pk", points[cell], normal)
            values.append((w + radius + self.gap - support[:, None]).ravel())
            jacs.append(np.einsum("pkdm,pd->pkm", points_jac[cell], normal).reshape(-1, self.m))
        if not values:
            return np.empty(0), np.empty((0, self.m)), 0
        return np.concatenate(values), np.vstack(jacs), pairs

    def workspace_rows(self, fp: FootprintModel) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Rows keeping the corners and the pusher's disk inside the workspace."""
        ws = self.problem.workspace
        if ws is None:
            return np.empty(0), np.empty((0, self.m))
        margin = self.problem.clearance + self.problem.options.clearance_margin
        extra = np.array([0.0, 0.0, 0.0, 0.0, self.problem.model.pusher_radius])
        values, jacs = [], []
        for k, bound in enumerate(ws):
            axis, sign = k // 2, (1.0 if k % 2 == 0 else -1.0)  # lower or upper side
            coord = fp.points[:, :, axis]
            values.append(sign * (bound - coord) + margin + extra[None, :])
            jacs.append(-sign * fp.points_jac[:, :, axis, :])
        return np.concatenate(values).ravel(), np.concatenate(jacs).reshape(-1, self.m)

    def tangent_rows(self, fp: FootprintModel) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Rows bounding the tangent's turn between neighbouring grid points (see
        :attr:`GeometricOptions.tangent_rows`), in units of the turn's cosine times the
        path's reference length."""
        d1, z = fp.derivs[1], fp.derivs[0]
        a, b = d1[:-1], d1[1:]
        ja, jb = fp.d1_jac[:-1], fp.d1_jac[1:]
        dot = np.sum(a * b, axis=1)
        dot_jac = np.einsum("nd,ndm->nm", a, jb) + np.einsum("nd,ndm->nm", b, ja)
        sa, sb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        sa_jac = np.einsum("nd,ndm->nm", a / sa[:, None], ja)
        sb_jac = np.einsum("nd,ndm->nm", b / sb[:, None], jb)
        cos = dot / (sa * sb)
        cos_jac = dot_jac / (sa * sb)[:, None] - cos[:, None] * (sa_jac / sa[:, None] + sb_jac / sb[:, None])
        step = z[1:] - z[:-1]
        zjac = np.stack([self.seeds[0], self.seeds[1]], axis=1)
        step_jac = zjac[1:] - zjac[:-1]
        kappa2 = (1.1 * self.problem.model.max_curvature) ** 2
        chord2 = np.sum(step * step, axis=1)
        chord2_jac = 2.0 * np.einsum("nd,ndm->nm", step, step_jac)
        scale = self.length0
        turn = 1.0 - cos - 0.5 * kappa2 * chord2
        turn_jac = -cos_jac - 0.5 * kappa2 * chord2_jac
        back = -dot / (sa * sb)
        return (
            scale * np.concatenate([turn, back]),
            scale * np.concatenate([turn_jac, -cos_jac]),
        )

    # ---- the local model ---------------------------------------------------------------
    def objective(self, fp: FootprintModel) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        """Length plus regularisation, its gradient and its (exact, convex) Hessian."""
        d1 = fp.derivs[1]
        w = self.weights
        s = np.sqrt(fp.speed2)
        u = d1 / s[:, None]
        gamma = self.problem.options.gamma / self.length0
        value = float(w @ s + gamma * (w @ fp.speed2))
        jx, jy = fp.d1_jac[:, 0], fp.d1_jac[:, 1]
        grad = (w * u[:, 0]) @ jx + (w * u[:, 1]) @ jy + gamma * (w @ fp.speed2_jac)
        ws = w / s
        hxx, hyy, hxy = ws * (1.0 - u[:, 0] ** 2), ws * (1.0 - u[:, 1] ** 2), -ws * u[:, 0] * u[:, 1]
        hess = (
            jx.T @ ((hxx + 2.0 * gamma * w)[:, None] * jx)
            + jy.T @ ((hyy + 2.0 * gamma * w)[:, None] * jy)
            + jx.T @ (hxy[:, None] * jy)
            + jy.T @ (hxy[:, None] * jx)
        )
        return value, grad, hess

    def local(self, q: NDArray[np.float64]) -> LocalModel:
        fp = self.footprint(q)
        f, grad, hess = self.objective(fp)
        blocks: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
        c_jac = fp.c_jac
        blocks.append((np.concatenate([fp.c - self.cmax, -fp.c - self.cmax]), np.vstack([c_jac, -c_jac])))
        lo, hi = self.speed2_bounds
        s_lo, s_hi = 2.0 * np.sqrt(lo), 2.0 * np.sqrt(hi)
        blocks.append(
            (
                np.concatenate([(lo - fp.speed2) / s_lo, (fp.speed2 - hi) / s_hi]),
                np.vstack([-fp.speed2_jac / s_lo, fp.speed2_jac / s_hi]),
            )
        )
        if self.map.lead_rows.size:
            eye = np.eye(self.m)[self.map.lead_rows]
            blocks.append((1e-3 * self.length0 - q[self.map.lead_rows], -eye))
        ws_rows, ws_jac = self.workspace_rows(fp)
        near = ws_rows > -self.activation
        blocks.append((ws_rows[near], ws_jac[near]))
        col_rows, col_jac, self.n_pairs = self.collision_rows(fp)
        near = col_rows > -self.activation
        blocks.append((col_rows[near], col_jac[near]))
        if self.problem.options.tangent_rows:
            blocks.append(self.tangent_rows(fp))
        rows = np.concatenate([b[0] for b in blocks])
        jac = np.vstack([b[1] for b in blocks])
        return LocalModel(f, grad, hess, rows, jac)


def solve_shortest(
    problem: GeometricProblem,
    initial_control_points: NDArray[np.float64],
    longest: float = np.inf,
    deadline: float = float("inf"),
) -> GeometricResult:
    """Step 1 of ``problem`` by sequential convex programming, from an initial guess.

    Like :func:`flatpush.planning.geometric.solve_geometric`: a solution that turns back or
    sharply between grid points is solved again with the tangent rows, unless it is
    already longer than ``longest`` [m].

    Parameters
    ----------
    problem : GeometricProblem
    initial_control_points : ndarray, shape (n_control, 2)
    longest : float
        Length of the shortest path solved so far [m].
    deadline : float
        ``time.perf_counter()`` value after which the iterations stop.

    Returns
    -------
    GeometricResult
        ``status`` is that of :func:`flatpush.planning.scp.minimize`.
    """
    t0 = time.perf_counter()
    P0 = np.asarray(initial_control_points, dtype=np.float64)
    step = _Step1(problem, P0)
    q0 = step.map.unknowns(P0)
    radius = 0.25 * max(problem.model.width, problem.model.length)
    result = minimize(
        step.local,
        q0,
        SCPOptions(radius=radius, min_radius=1e-9, max_iter=problem.options.max_iter, deadline=deadline),
    )
    path = BSplinePath(problem.knots, step.map.points(result.q), DEGREE)
    out = GeometricResult(
        success=result.success,
        status=result.status,
        message="shortest path found" if result.success else f"sequential convex programming stopped: {result.status}",
        path=path,
        length=path.length,
        iterations=result.iterations,
        wall_time=time.perf_counter() - t0,
        n_variables=step.m,
        n_constraints=int(result.model.rows.size),
        n_pairs=step.n_pairs,
        n_grid=problem.tau.size - 1,
        pairs=np.empty((0, 2), dtype=np.intp),
    )
    if out.success and not problem.options.tangent_rows and kinked(path, problem.model, problem.tau):
        if out.length > longest:
            return replace(
                out,
                success=False,
                status="Longer_Than_Given",
                message=f"the path turns back or sharply between grid points and is already longer than {longest:.3f} m",
            )
        again = replace(problem, options=replace(problem.options, tangent_rows=True))
        res = solve_shortest(again, P0, longest, deadline)
        return replace(res, iterations=res.iterations + out.iterations, wall_time=time.perf_counter() - t0)
    return out
