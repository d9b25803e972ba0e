"""A path's constraints on a problem's grid, linearised in the free control points.

Both sequential convex programs of the planner (step 1, :mod:`flatpush.planning.path.shortest`,
and the joint stage, :mod:`flatpush.planning.joint.stage`) keep the same geometric constraints
as the IPOPT formulation of :class:`~flatpush.planning.path.problem.GeometricProblem`:

* the contact bound ``|c| <= a/2`` (less the contact margin), a curvature bound;
* a regular parametrisation: ``|zeta'|`` within 0.25 and 2.5 times the start's control
  polygon length;
* the slider's corners and the pusher's disk inside the workspace;
* clearance to every obstacle piece, between the grid points too: for every grid cell
  near a piece, the slider's corners at both ends of the cell lie beyond the line of
  largest margin between the convex hull of the two rectangles and the piece (for a
  non-convex slider, each convex part's corners beyond a line of their own), and the
  pusher's two centres ``r`` beyond the line of largest margin between the segment
  joining them and the piece (shapely, at the current point). At a solution these are
  separating lines of each body and the piece, which the verification then checks on a
  ten times finer grid;
* optionally, the tangent rows (:attr:`GeometricOptions.tangent_rows`).

:class:`PathConstraints` evaluates them as rows ``r <= 0`` with their first and second
derivatives, in metres, through the footprint formulas of
:mod:`flatpush.planning.path.footprint` evaluated on dual numbers. Cells are paired with pieces
where they come within the activation distance, afresh at every point.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np
import shapely
from numpy.typing import NDArray

from ..._forward import Dual2, ops2, seeded2
from .footprint import body_parts, footprint_expressions
from .problem import GeometricProblem, basis_matrices

__all__ = ["KIND", "ControlPointMap", "FootprintModel", "PathConstraints", "Rows"]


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
    lead_columns : ndarray of int
        The unknowns that are heading leads ``t``.
    """

    offset: NDArray[np.float64]
    zx: NDArray[np.float64]
    zy: NDArray[np.float64]
    lead_columns: NDArray[np.intp]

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
        misses a heading is projected onto it, and a lead that points backwards is turned
        forwards (the path would leave against the heading: a cusp, which the regular
        parametrisation's bound keeps any iteration from undoing)."""
        z = np.vstack([self.zx, self.zy])
        rhs = (np.asarray(control_points) - self.offset).ravel(order="F")
        q, *_ = np.linalg.lstsq(z, rhs, rcond=None)
        q[self.lead_columns] = np.abs(q[self.lead_columns])
        return np.asarray(q, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class PointOutputs:
    """Functions of the path's derivatives at grid points, with their derivatives.

    Attributes
    ----------
    values : ndarray, shape (O, N)
        O outputs at N grid points.
    jacobian : ndarray, shape (O, N, m)
        In the unknowns.
    seed_hessian : ndarray, shape (O, S, S, N)
        Second derivatives in the S path-derivative components (the seeds).
    seeds : ndarray, shape (S, N, m)
        The seeds' Jacobian in the unknowns (the seeds are linear in them).
    """

    values: NDArray[np.float64]
    jacobian: NDArray[np.float64]
    seed_hessian: NDArray[np.float64]
    seeds: NDArray[np.float64]

    @classmethod
    def of(cls, outputs: list[Dual2], seeds: NDArray[np.float64]) -> PointOutputs:
        """From second-order duals seeded with the path's derivatives (``seeds``: their
        Jacobian in the unknowns, shape (S, N, m))."""
        grad = np.stack([o.d for o in outputs])
        used = seeds[: grad.shape[1]]
        # the chain rule at every point: (O, S, N) by (N, S, m) to (O, N, m)
        jacobian = np.matmul(grad.transpose(2, 0, 1), used.transpose(1, 0, 2)).transpose(1, 0, 2)
        return cls(np.stack([o.v for o in outputs]), jacobian, np.stack([o.hessian() for o in outputs]), used)

    def curvature(
        self, at: NDArray[np.intp], coef: NDArray[np.float64], weight: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``sum_t weight_t sum_o coef_to H(output o at grid point at_t)`` in the unknowns,
        shape (m, m)."""
        n_out, n_pts = self.values.shape
        W = np.zeros((n_pts, n_out))
        np.add.at(W, at, weight[:, None] * coef)
        used = np.flatnonzero(np.any(W != 0.0, axis=1))
        n_seeds, _, m = self.seeds.shape
        if used.size == 0:
            return np.zeros((m, m))
        # the weighted seed Hessian of each point, (n, S, S), then S^T H S summed over points
        hess = self.seed_hessian[..., used].reshape(n_out, n_seeds * n_seeds, used.size)
        H = np.matmul(W[used][:, None, :], hess.transpose(2, 0, 1)).reshape(used.size, n_seeds, n_seeds)
        S = self.seeds[:, used, :].transpose(1, 0, 2)  # (n, S, m)
        HS = np.matmul(H, S)
        return np.asarray(S.reshape(-1, m).T @ HS.reshape(-1, m))


@dataclass(frozen=True, eq=False)
class Terms:
    """The curvature of rows: row ``row[t]`` contains ``sum_o coef[t, o] output_o(at[t])``
    of ``outputs`` (a row may have several terms; linear rows have none)."""

    outputs: PointOutputs
    row: NDArray[np.intp]
    at: NDArray[np.intp]
    coef: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class FootprintModel:
    """The path and its footprint on the grid, with derivatives in the unknowns (m of them).

    Attributes
    ----------
    control_points : ndarray, shape (n, 2)
    derivs : ndarray, shape (orders, N, 2)
        zeta and its tau-derivatives on the grid.
    outputs : PointOutputs
        On the grid: x, y of each of the K slider corners and of the pusher's centre, then
        c and |zeta'|^2.
    """

    control_points: NDArray[np.float64]
    derivs: NDArray[np.float64]
    outputs: PointOutputs

    @property
    def n_points(self) -> int:
        """K + 1: the slider's corners and the pusher's centre."""
        return (self.outputs.values.shape[0] - 2) // 2

    @property
    def c_output(self) -> int:
        """The index of ``c`` among the outputs (``|zeta'|^2`` follows it)."""
        return 2 * self.n_points

    @property
    def points(self) -> NDArray[np.float64]:
        """The corners and the pusher's centre at each grid point, (N, K + 1, 2) [m]."""
        k = self.n_points
        return self.outputs.values[: 2 * k].T.reshape(-1, k, 2)

    @property
    def points_jac(self) -> NDArray[np.float64]:
        """Their Jacobian, (N, K + 1, 2, m)."""
        jac, k = self.outputs.jacobian, self.n_points
        return jac[: 2 * k].transpose(1, 0, 2).reshape(jac.shape[1], k, 2, jac.shape[2])

    @property
    def c(self) -> NDArray[np.float64]:
        """The contact offset (N,) [m]."""
        return self.outputs.values[self.c_output]

    @property
    def c_jac(self) -> NDArray[np.float64]:
        return self.outputs.jacobian[self.c_output]

    @property
    def speed2(self) -> NDArray[np.float64]:
        """``|zeta'|^2`` (N,)."""
        return self.outputs.values[self.c_output + 1]

    @property
    def speed2_jac(self) -> NDArray[np.float64]:
        return self.outputs.jacobian[self.c_output + 1]


#: Row keys of each kind of constraint lie in ``kind * KIND + [0, KIND)``.
KIND = 10**12


@dataclass(frozen=True, eq=False)
class Rows:
    """Constraint rows ``values <= 0``, their Jacobian ``(rows, m)``, their keys (the same
    for the same constraint at any point: see :class:`flatpush.planning.scp.LocalModel`),
    their curvature terms, and the number of (cell, piece) pairs among them."""

    values: NDArray[np.float64]
    jacobian: NDArray[np.float64]
    keys: NDArray[np.int64]
    terms: tuple[Terms, ...] = ()
    n_pairs: int = 0

    @classmethod
    def of(
        cls,
        kind: int,
        values: NDArray[np.float64],
        jacobian: NDArray[np.float64],
        terms: tuple[Terms, ...] = (),
    ) -> Rows:
        """Rows of one kind, keyed by their position."""
        return cls(values, jacobian, kind * KIND + np.arange(values.size, dtype=np.int64), terms)

    @classmethod
    def empty(cls, m: int) -> Rows:
        return cls(np.empty(0), np.empty((0, m)), np.empty(0, dtype=np.int64))

    def where(self, keep: NDArray[np.bool_]) -> Rows:
        """The rows where ``keep`` holds."""
        index = np.cumsum(keep) - 1
        terms = []
        for t in self.terms:
            k = keep[t.row]
            terms.append(Terms(t.outputs, index[t.row[k]], t.at[k], t.coef[k]))
        return Rows(self.values[keep], self.jacobian[keep], self.keys[keep], tuple(terms), self.n_pairs)

    def scaled(self, factor: float) -> Rows:
        """The rows times a positive factor."""
        terms = tuple(Terms(t.outputs, t.row, t.at, factor * t.coef) for t in self.terms)
        return Rows(factor * self.values, factor * self.jacobian, self.keys, terms, self.n_pairs)

    def padded(self, extra: int) -> Rows:
        """The rows with ``extra`` unknowns appended that they do not depend on."""
        jac = np.hstack([self.jacobian, np.zeros((self.values.size, extra))])
        return Rows(self.values, jac, self.keys, self.terms, self.n_pairs)

    @classmethod
    def stack(cls, blocks: list[Rows]) -> Rows:
        """The rows of several blocks, in order."""
        offsets = np.cumsum([0] + [b.values.size for b in blocks])
        terms = tuple(
            Terms(t.outputs, t.row + offset, t.at, t.coef)
            for b, offset in zip(blocks, offsets[:-1], strict=True)
            for t in b.terms
        )
        return cls(
            np.concatenate([b.values for b in blocks]),
            np.vstack([b.jacobian for b in blocks]),
            np.concatenate([b.keys for b in blocks]),
            terms,
            sum(b.n_pairs for b in blocks),
        )

    def curvature(self, lam: NDArray[np.float64], m: int) -> NDArray[np.float64]:
        """``sum_i lam_i H(r_i)`` in the first ``m`` unknowns, shape (m, m), for a
        multiplier of every row."""
        out = np.zeros((m, m))
        for t in self.terms:
            weight = lam[t.row]
            if np.any(weight != 0.0):
                out += t.outputs.curvature(t.at, t.coef, weight)
        return out


class PathConstraints:
    """The geometric constraints of ``problem`` as functions of the free unknowns.

    Parameters
    ----------
    problem : GeometricProblem
        Its grid, spline, options and obstacles.
    start_points : ndarray, shape (n_control, 2)
        The start's control points: their polygon's length sets the parametrisation's
        bounds, as in the IPOPT formulation.
    orders : int
        Path derivatives evaluated on the grid (3 for the footprint; 5 for the inputs).
    """

    def __init__(self, problem: GeometricProblem, start_points: NDArray[np.float64], orders: int = 3) -> None:
        self.problem = problem
        self.map = ControlPointMap.of(problem)
        self.m = self.map.size
        n = problem.n_control
        self.basis = (
            problem.basis
            if orders <= len(problem.basis)
            else basis_matrices(problem.knots, n, problem.tau, orders)
        )
        self.basis = self.basis[:orders]
        #: the derivatives' Jacobians: (x, y) of every order against the unknowns, (2 orders, N, m)
        self.seeds = np.stack([b @ z for b in self.basis for z in (self.map.zx, self.map.zy)])
        self.length0 = float(np.sum(np.linalg.norm(np.diff(start_points, axis=0), axis=1)))
        self.speed2_bounds = np.array([0.25 * self.length0, 2.5 * self.length0]) ** 2
        self.c_bounds = problem.model.contact_bounds(problem.options.contact_margin)
        self.pieces = np.array([shapely.Polygon(p.vertices) for p in problem.obstacles.pieces], dtype=object)
        # the pieces' vertices, each padded to the most vertices by repeating its first
        most = max((p.vertices.shape[0] for p in problem.obstacles.pieces), default=0)
        self.piece_vertices = np.array(
            [
                np.vstack([p.vertices, np.repeat(p.vertices[:1], most - p.vertices.shape[0], axis=0)])
                for p in problem.obstacles.pieces
            ]
        ).reshape(len(problem.obstacles.pieces), most, 2)
        self.piece_bounds = shapely.bounds(self.pieces).reshape(-1, 4)  # xmin, ymin, xmax, ymax
        self.gap = problem.separation_gap
        self.activation = problem.options.activation_distance
        parts = body_parts(problem.model)
        self.corners = [(float(x), float(y)) for p in parts for x, y in p]
        ends = np.cumsum([0] + [len(p) for p in parts])
        #: the corners of each part, as indices into :attr:`corners`
        self.part_corners = [np.arange(a, b) for a, b in pairwise(ends)]

    def derivatives(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Control points (n, 2) and the path's derivatives on the grid (orders, N, 2)."""
        P = self.map.points(q)
        return P, np.stack([b @ P for b in self.basis])

    def footprint(self, q: NDArray[np.float64]) -> FootprintModel:
        """The footprint at ``q``, with its first and second derivatives."""
        P, derivs = self.derivatives(q)
        duals = seeded2(derivs[:3].transpose(0, 2, 1).reshape(6, -1))
        model = self.problem.model
        fp = footprint_expressions(
            [(duals[2 * k], duals[2 * k + 1]) for k in range(3)], model.beta, model.alpha, self.corners, ops2
        )
        outs: list[Dual2] = [
            *(v for pair in zip(fp.corners_x, fp.corners_y, strict=True) for v in pair),
            fp.pusher_x,
            fp.pusher_y,
            fp.c,
            fp.speed2,
        ]
        return FootprintModel(P, derivs, PointOutputs.of(outs, self.seeds))

    # ---- the rows -----------------------------------------------------------------------
    def _pointwise(self, fp: FootprintModel, output: int, signs: list[float]) -> Rows:
        """Rows ``sign * output`` at every grid point, one block per sign (values without
        their bounds), with their curvature terms."""
        n = fp.outputs.values.shape[1]
        at = np.tile(np.arange(n), len(signs))
        coef = np.zeros((at.size, fp.outputs.values.shape[0]))
        coef[:, output] = np.repeat(signs, n)
        values = np.concatenate([sg * fp.outputs.values[output] for sg in signs])
        jac = np.vstack([sg * fp.outputs.jacobian[output] for sg in signs])
        return Rows(
            values, jac, np.empty(0, dtype=np.int64), (Terms(fp.outputs, np.arange(at.size), at, coef),)
        )

    def contact_rows(self, fp: FootprintModel) -> Rows:
        """``c_min (1 - contact margin) <= c <= c_max (1 - contact margin)`` [m]."""
        rows = self._pointwise(fp, fp.c_output, [1.0, -1.0])
        n = rows.values.size // 2
        lo, hi = self.c_bounds
        return Rows.of(1, rows.values - np.repeat([hi, -lo], n), rows.jacobian, rows.terms)

    def speed_rows(self, fp: FootprintModel) -> Rows:
        """The regular parametrisation, as bounds on ``|zeta'|`` (to first order) [m]."""
        lo, hi = self.speed2_bounds
        s_lo, s_hi = 2.0 * np.sqrt(lo), 2.0 * np.sqrt(hi)
        n = fp.speed2.size
        rows = self._pointwise(fp, fp.c_output + 1, [-1.0, 1.0])
        scale = np.repeat([1.0 / s_lo, 1.0 / s_hi], n)
        shift = np.repeat([lo / s_lo, -hi / s_hi], n)
        terms = tuple(Terms(t.outputs, t.row, t.at, scale[t.row, None] * t.coef) for t in rows.terms)
        return Rows.of(2, scale * rows.values + shift, scale[:, None] * rows.jacobian, terms)

    def lead_rows(self, q: NDArray[np.float64]) -> Rows:
        """A heading's lead ``t >= 1e-3`` of the reference length [m]."""
        cols = self.map.lead_columns
        return Rows.of(3, 1e-3 * self.length0 - q[cols], -np.eye(self.m)[cols])

    def workspace_rows(self, fp: FootprintModel) -> Rows:
        """The corners and the pusher's disk inside the workspace, by the clearance and
        its margin [m]."""
        ws = self.problem.workspace
        if ws is None:
            return Rows.empty(self.m)
        margin = self.problem.clearance + self.problem.options.clearance_margin
        k_pts = fp.n_points
        extra = np.zeros(k_pts)
        extra[-1] = self.problem.model.pusher_radius
        n = fp.outputs.values.shape[1]
        values, jacs, coefs = [], [], []
        for k, bound in enumerate(ws):
            axis, sign = k // 2, (1.0 if k % 2 == 0 else -1.0)  # a lower or an upper side
            values.append(sign * (bound - fp.points[:, :, axis]) + margin + extra[None, :])
            jacs.append(-sign * fp.points_jac[:, :, axis, :])
            coef = np.zeros((n, k_pts, fp.outputs.values.shape[0]))
            coef[:, np.arange(k_pts), 2 * np.arange(k_pts) + axis] = -sign
            coefs.append(coef)
        at = np.tile(np.repeat(np.arange(n), k_pts), len(ws))
        terms = (Terms(fp.outputs, np.arange(at.size), at, np.concatenate(coefs).reshape(at.size, -1)),)
        return Rows.of(5, np.concatenate(values).ravel(), np.concatenate(jacs).reshape(-1, self.m), terms)

    def collision_rows(self, fp: FootprintModel) -> Rows:
        """Rows ``n . w + gap - h <= 0`` [m] (``h``: the piece's least ``n . v``) for every
        grid cell near a piece: one line for each convex part's corners at both ends of the
        cell (:func:`~flatpush.planning.path.footprint.body_parts`), one for the pusher's two
        centres, ``r`` further.

        A cell and a piece are near where they come within the activation distance: their
        bounding boxes first (numpy), then the line of largest margin (shapely).
        """
        if not self.pieces.size:
            return Rows.empty(self.m)
        pts, jac = fp.points, fp.points_jac
        r = self.problem.model.pusher_radius
        pusher = fp.n_points - 1
        # each body: its points at both ends of every cell, their Jacobian, its radius, and
        # which footprint point each row constrains (the cell's first or second grid point,
        # and its outputs' x index)
        bodies = [
            (
                np.concatenate([pts[:-1, idx], pts[1:, idx]], axis=1),
                np.concatenate([jac[:-1, idx], jac[1:, idx]], axis=1),
                0.0,
                np.repeat([0, 1], idx.size),
                np.tile(2 * idx, 2),
            )
            for idx in self.part_corners
        ]
        bodies.append(
            (
                np.stack([pts[:-1, pusher], pts[1:, pusher]], axis=1),
                np.stack([jac[:-1, pusher], jac[1:, pusher]], axis=1),
                r,
                np.array([0, 1]),
                np.array([2 * pusher, 2 * pusher]),
            )
        )
        stride = max(8, 2 * max(idx.size for idx in self.part_corners))  # rows per pair at most
        n_out = fp.outputs.values.shape[0]
        values, jacs, keys, ats, coefs, pairs = [], [], [], [], [], 0
        for body, (points, points_jac, radius, shift, out) in enumerate(bodies):
            reach = radius + self.activation
            lo, hi = points.min(axis=1) - reach, points.max(axis=1) + reach
            b = self.piece_bounds
            near = (
                (lo[:, None, 0] <= b[None, :, 2])
                & (hi[:, None, 0] >= b[None, :, 0])
                & (lo[:, None, 1] <= b[None, :, 3])
                & (hi[:, None, 1] >= b[None, :, 1])
            )
            cell, piece = np.nonzero(near)
            if cell.size == 0:
                continue
            used, index = np.unique(cell, return_inverse=True)
            if body < len(bodies) - 1:
                shapes = shapely.convex_hull(shapely.multipoints(points[used]))
            else:
                shapes = shapely.linestrings(points[used])
            normal, distance = self._normals(shapes[index], piece, points[cell])
            close = distance <= reach
            cell, piece, normal = cell[close], piece[close], normal[close]
            if cell.size == 0:
                continue
            pairs += int(cell.size)
            support = np.min(np.einsum("pvd,pd->pv", self.piece_vertices[piece], normal), axis=1)
            w = np.einsum("pkd,pd->pk", points[cell], normal)
            values.append((w + radius + self.gap - support[:, None]).ravel())
            jacs.append(np.einsum("pkdm,pd->pkm", points_jac[cell], normal).reshape(-1, self.m))
            pair = (cell.astype(np.int64) * self.pieces.size + piece) * len(bodies) + body
            keys.append((6 * KIND + pair[:, None] * stride + np.arange(w.shape[1])).ravel())
            ats.append((cell[:, None] + shift[None, :]).ravel())
            coef = np.zeros((cell.size, shift.size, n_out))
            k = np.arange(shift.size)
            coef[:, k, out] = normal[:, 0:1]
            coef[:, k, out + 1] = normal[:, 1:2]
            coefs.append(coef.reshape(-1, n_out))
        if not values:
            return Rows.empty(self.m)
        at = np.concatenate(ats)
        terms = (Terms(fp.outputs, np.arange(at.size), at, np.vstack(coefs)),)
        return Rows(np.concatenate(values), np.vstack(jacs), np.concatenate(keys), terms, pairs)

    def _normals(
        self, shapes: NDArray[np.object_], piece: NDArray[np.intp], points: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Unit normals (k, 2) of the lines of largest margin between shapes and pieces,
        pointing to the piece (where they overlap, from the points' centre to the piece's),
        and the shapes' distances to the pieces (k,)."""
        ends = shapely.get_coordinates(shapely.shortest_line(shapes, self.pieces[piece])).reshape(-1, 2, 2)
        normal = ends[:, 1] - ends[:, 0]
        distance = np.linalg.norm(normal, axis=1)
        touching = distance < 1e-12
        if np.any(touching):
            centre = shapely.get_coordinates(shapely.centroid(self.pieces[piece[touching]]))
            normal[touching] = centre - points[touching].mean(axis=1)
        return normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300), distance

    def tangent_rows(self, fp: FootprintModel) -> Rows:
        """The tangent's turn between neighbouring grid points bounded (see
        :attr:`GeometricOptions.tangent_rows`): rows in its cosine, times the reference
        length."""
        z, d1 = fp.derivs[0], fp.derivs[1]
        zjac, d1_jac = self.seeds[0:2].transpose(1, 0, 2), self.seeds[2:4].transpose(1, 0, 2)
        a, b, ja, jb = d1[:-1], d1[1:], d1_jac[:-1], d1_jac[1:]
        dot = np.sum(a * b, axis=1)
        dot_jac = np.einsum("nd,ndm->nm", a, jb) + np.einsum("nd,ndm->nm", b, ja)
        sa, sb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        sa_jac = np.einsum("nd,ndm->nm", a / sa[:, None], ja)
        sb_jac = np.einsum("nd,ndm->nm", b / sb[:, None], jb)
        cos = dot / (sa * sb)
        cos_jac = dot_jac / (sa * sb)[:, None] - cos[:, None] * (sa_jac / sa[:, None] + sb_jac / sb[:, None])
        step, step_jac = z[1:] - z[:-1], zjac[1:] - zjac[:-1]
        kappa2 = (1.1 * self.problem.model.max_curvature) ** 2
        chord2_jac = 2.0 * np.einsum("nd,ndm->nm", step, step_jac)
        turn = 1.0 - cos - 0.5 * kappa2 * np.sum(step * step, axis=1)
        turn_jac = -cos_jac - 0.5 * kappa2 * chord2_jac
        return Rows.of(
            4, self.length0 * np.concatenate([turn, -cos]), self.length0 * np.vstack([turn_jac, -cos_jac])
        )

    def rows(self, q: NDArray[np.float64], fp: FootprintModel, keep: float) -> Rows:
        """Every geometric row at ``q``; the workspace and collision rows only where they are
        violated or within ``keep`` [m] of it."""
        blocks = [self.contact_rows(fp), self.speed_rows(fp), self.lead_rows(q)]
        if self.problem.options.tangent_rows:
            blocks.append(self.tangent_rows(fp))
        for block in (self.workspace_rows(fp), self.collision_rows(fp)):
            blocks.append(block.where(block.values > -keep))
        return Rows.stack(blocks)
