"""Step 1: the shortest collision-free flat B-spline path (paper section 4.3.1), CasADi/IPOPT.

Decision variables are the control points of a clamped degree-5 B-spline zeta(tau),
tau in [0, 1], so every path derivative on the grid is a constant matrix times the control
points. The slider heading and contact follow from the flat maps (``cos theta = y'/|zeta'|``,
``sin theta = -x'/|zeta'|``, ``c = beta^2 kappa``), which gives the slider corners and the
pusher centre as smooth functions of the control points.

Collision avoidance uses one separating line per (grid point, convex obstacle piece) pair:
``n . v >= b`` for the piece's vertices, ``n . w <= b - clearance`` for the slider's corners
and ``n . p <= b - r - clearance`` for the pusher centre, at the grid point and at the next
one (so the hull of two consecutive poses is separated, not only the samples), with
``||n|| <= 1`` (the gap is then at least the clearance). For a non-convex slider the line
separates the hull of all its parts' corners: conservative, where the sequential convex
programs of :mod:`flatpush.planning.path.rows` keep a line per part. Only pairs near the path are
constrained; :mod:`flatpush.planning.verify.checks` re-checks every obstacle afterwards and the
planner adds pairs where needed. The workspace's sides are handled alike: the footprint is
kept inside them only at grid points near them. ``|c| <= a/2`` is the curvature bound of
correction 6.

The objective is the path length plus the paper's regularisation ``gamma int |zeta'|^2``
(normalised by a reference length), evaluated by the trapezoidal rule on the grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import shapely
from numpy.typing import NDArray
from scipy.interpolate import BSpline, make_lsq_spline
from scipy.ndimage import minimum_filter1d
from scipy.sparse import csc_matrix

from ...model import SliderPusher
from ...paths import BSplinePath, clamped_uniform_knots
from .. import clock
from ..obstacles import Obstacles
from .footprint import body_corners

if TYPE_CHECKING:
    import casadi as ca

__all__ = [
    "GeometricOptions",
    "GeometricProblem",
    "GeometricResult",
    "basis_matrices",
    "kinked",
    "solve_geometric",
    "subdivided",
]

DEGREE = 5
WALLS = ("x_min", "x_max", "y_min", "y_max")  # the workspace's sides, piece index -1 - k in pairs


@dataclass(frozen=True)
class GeometricOptions:
    """Settings of the geometric step.

    Attributes
    ----------
    n_grid : int
        Grid intervals on tau in [0, 1] where constraints are imposed.
    gamma : float
        Weight of the regularisation ``int |zeta'|^2 / L_ref`` (the paper's 0.1).
    contact_margin : float
        Fraction of a/2 kept free in the optimiser's contact bound (verification uses a/2).
    clearance_margin : float
        Added to the clearance in the optimiser [m], for the motion between grid points.
    activation_distance : float
        Pairs (grid point, obstacle piece) closer than this in the initial guess are
        constrained [m].
    max_iter : int
        IPOPT iteration limit.
    tangent_rows : bool
        Bound the tangent's turn between neighbouring grid points: never by a right angle
        or more (``zeta'_k . zeta'_{k+1} >= 0``), and by no more than the curvature bound
        allows over the chord between them (``cos turn >= 1 - (kappa_max chord)^2 / 2``,
        with ``kappa_max`` 1.1 times ``SliderPusher.max_curvature``, for an arc up to 1.1 times
        its chord).
        :func:`solve_geometric` adds them where a solution turns back or turns sharply
        between grid points (``|c|`` there over twice its bound).
    lean_lines : bool
        Keep the footprints from the separating lines by the larger of
        ``clearance + clearance_margin`` and :data:`LINE_GAP` of the slider's smaller side,
        instead of their sum (:attr:`GeometricProblem.separation_gap`).
    """

    n_grid: int = 80
    gamma: float = 0.1
    contact_margin: float = 0.02
    clearance_margin: float = 0.0
    activation_distance: float = 1.0
    max_iter: int = 1500
    tangent_rows: bool = False
    lean_lines: bool = False


#: The separating lines' least distance to the footprints, relative to the slider's smaller
#: side: with none (``n = 0, b = 0``) every separation constraint holds.
LINE_GAP = 1e-3


@dataclass(frozen=True, eq=False)
class GeometricResult:
    """Outcome of the geometric step.

    Attributes
    ----------
    success : bool
    status : str
        IPOPT's return status.
    message : str
    path : BSplinePath
        The optimised path (the last iterate when unsuccessful).
    length : float
        Its arc length [m].
    iterations : int
    wall_time : float
        Seconds, construction included.
    n_variables, n_constraints, n_pairs : int
        Size of the NLP and number of separating lines.
    n_grid : int
        Grid intervals on which the constraints were imposed.
    """

    success: bool
    status: str
    message: str
    path: BSplinePath
    length: float
    iterations: int
    wall_time: float
    n_variables: int
    n_constraints: int
    n_pairs: int
    n_grid: int
    pairs: NDArray[np.intp] = field(repr=False)


def basis_matrices(
    knots: NDArray[np.float64], n_control: int, tau: NDArray[np.float64], orders: int = 3
) -> list[NDArray[np.float64]]:
    """Matrices ``M_k`` with ``zeta^(k)(tau_j) = M_k[j] @ P`` for k = 0..orders-1."""
    eye = np.eye(n_control)
    spl = BSpline(knots, eye, DEGREE)
    mats = []
    for k in range(orders):
        d = spl.derivative(k) if k else spl
        m = d(tau)
        mats.append(np.asarray(m, dtype=np.float64))
    return mats


@dataclass(eq=False)
class GeometricProblem:
    """The step-1 NLP for one route, built once and re-solved as pairs are added."""

    model: SliderPusher
    start: tuple[float, float, float | None]
    goal: tuple[float, float, float | None]
    obstacles: Obstacles
    clearance: float
    workspace: tuple[float, float, float, float] | None
    n_control: int
    options: GeometricOptions = field(default_factory=GeometricOptions)
    knot_vector: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        self.knots: NDArray[np.float64] = (
            clamped_uniform_knots(self.n_control, DEGREE) if self.knot_vector is None else self.knot_vector
        )
        if self.knots.size != self.n_control + DEGREE + 1:
            raise ValueError("knot_vector: expected n_control + 6 knots")
        # uniform, with the first and last two cells split in four (the curvature of a
        # clamped spline changes fastest next to its end points) and every knot span cut
        # in four (short spans, where the route turns tightly, need grid points too)
        uniform = np.linspace(0.0, 1.0, self.options.n_grid + 1)
        h = uniform[1]
        ends = np.concatenate([np.arange(1, 8) * h / 4, 1.0 - np.arange(1, 8) * h / 4])
        spans = np.unique(self.knots)
        cuts = (spans[:-1, None] + np.diff(spans)[:, None] * np.array([0.25, 0.5, 0.75])).ravel()
        grid = np.union1d(np.union1d(uniform, ends), np.union1d(spans, cuts))
        keep = np.concatenate([[True], np.diff(grid) > 1e-9])
        self.tau = grid[keep]
        self.basis = basis_matrices(self.knots, self.n_control, self.tau)

    def fit(self, path: BSplinePath) -> BSplinePath:
        """``path`` on this problem's spline: the least-squares fit on nine samples per knot
        span, exact to rounding where the spline space contains the path (a coarser
        spline's, see :func:`subdivided`)."""
        spans = np.unique(self.knots)
        tau = np.unique((spans[:-1, None] + np.diff(spans)[:, None] * np.linspace(0.0, 1.0, 9)).ravel())
        fitted = make_lsq_spline(tau, path(tau), self.knots, k=DEGREE)
        return BSplinePath(fitted.t, fitted.c, DEGREE)

    # ---- geometry of the footprint on the grid, numerically (for activation and warm starts)
    def footprint(
        self, control_points: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Slider corners (N+1, K, 2) (:func:`~flatpush.planning.path.footprint.body_corners`) and
        pusher centres (N+1, 2) on the grid."""
        z, d1, d2 = (m @ control_points for m in self.basis)
        s = np.hypot(d1[:, 0], d1[:, 1])
        cos_t, sin_t = d1[:, 1] / s, -d1[:, 0] / s
        c = self.model.beta**2 * (d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]) / s**3
        body = body_corners(self.model)
        rot = np.stack([np.stack([cos_t, -sin_t], -1), np.stack([sin_t, cos_t], -1)], -2)
        corners = np.einsum("nij,kj->nki", rot, body) + z[:, None, :]
        pusher = z + np.einsum("nij,nj->ni", rot, np.stack([c, np.full_like(c, -self.model.alpha)], -1))
        return corners, pusher

    def near_pairs(
        self, control_points: NDArray[np.float64], distance: float, window: int = 0
    ) -> NDArray[np.intp]:
        """(grid index, piece index) pairs whose footprint lies within ``distance`` of the piece.

        The workspace's sides count as pieces with the negative indices of :data:`WALLS`
        (-1 to -4): a pair with a side gets that bound on the footprint at its grid point.
        With ``window > 0`` a pair is kept when any footprint within ``window`` grid points
        is that close, which covers the drift of the parametrisation during the solve.
        """
        corners, pusher = self.footprint(control_points)
        blocks, ids = [], []
        if self.obstacles.pieces:
            pts = np.concatenate([corners, pusher[:, None, :]], axis=1)
            hulls = shapely.convex_hull(shapely.multipoints(pts))
            pieces = np.array([shapely.Polygon(p.vertices) for p in self.obstacles.pieces], dtype=object)
            blocks.append(shapely.distance(hulls[:, None], pieces[None, :]) - self.model.pusher_radius)
            ids.append(np.arange(len(self.obstacles.pieces)))
        if self.workspace is not None:
            blocks.append(self._wall_distances(corners, pusher))
            ids.append(-1 - np.arange(len(WALLS)))
        if not blocks:
            return np.empty((0, 2), dtype=np.intp)
        d = np.hstack(blocks)
        if window > 0:
            d = minimum_filter1d(d, size=2 * window + 1, axis=0, mode="nearest")
        j, o = np.nonzero(d < distance)
        return np.column_stack([j, np.concatenate(ids)[o]]).astype(np.intp)

    def all_wall_pairs(self) -> NDArray[np.intp]:
        """Every (grid index, side) pair of the workspace, shape (4 n_points, 2); empty
        without a workspace."""
        if self.workspace is None:
            return np.empty((0, 2), dtype=np.intp)
        j, k = np.meshgrid(np.arange(self.tau.size), np.arange(len(WALLS)), indexing="ij")
        return np.column_stack([j.ravel(), -1 - k.ravel()]).astype(np.intp)

    def _wall_distances(
        self, corners: NDArray[np.float64], pusher: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Least distance of each footprint (slider corners, pusher disk) inside each side of
        the workspace, shape (n_points, 4), negative outside."""
        assert self.workspace is not None
        xmin, xmax, ymin, ymax = self.workspace
        r = self.model.pusher_radius
        x, y = corners[..., 0], corners[..., 1]
        px, py = pusher[:, 0], pusher[:, 1]
        return np.column_stack(
            [
                np.minimum(x.min(axis=1) - xmin, px - r - xmin),
                np.minimum(xmax - x.max(axis=1), xmax - px - r),
                np.minimum(y.min(axis=1) - ymin, py - r - ymin),
                np.minimum(ymax - y.max(axis=1), ymax - py - r),
            ]
        )

    def missing_pairs(
        self, control_points: NDArray[np.float64], pairs: NDArray[np.intp]
    ) -> tuple[NDArray[np.intp], bool]:
        """Pairs near a path that ``pairs`` lacks, and whether the path crosses one of them.

        Returns
        -------
        extra : ndarray of int, shape (k, 2)
            (grid index, piece index) pairs within half the activation distance.
        crossed : bool
            Whether a footprint overlaps an obstacle piece it had no separating line for (the
            NLP should then restart from a path that does not).
        """
        known = {tuple(p) for p in pairs.tolist()}

        def unknown(candidates: NDArray[np.intp]) -> NDArray[np.intp]:
            rows = [p for p in candidates.tolist() if tuple(p) not in known]
            return np.array(rows, dtype=np.intp).reshape(-1, 2)

        extra = unknown(self.near_pairs(control_points, 0.5 * self.options.activation_distance, 1))
        inside = unknown(self.near_pairs(control_points, 1e-9))
        crossed = bool(extra.shape[0]) and bool(np.any(inside[:, 1] >= 0))
        return extra, crossed

    @property
    def separation_gap(self) -> float:
        """The least distance of the footprints to a separating line [m]: the clearance and
        its margin, plus :data:`LINE_GAP` of the slider's smaller side, which keeps the lines
        from degenerating where those two are zero; with ``options.lean_lines``, the larger of
        the two instead."""
        kept = self.clearance + self.options.clearance_margin
        gap = LINE_GAP * min(self.model.width, self.model.length)
        return max(kept, gap) if self.options.lean_lines else kept + gap

    def _hyperplanes(
        self, control_points: NDArray[np.float64], pairs: NDArray[np.intp]
    ) -> NDArray[np.float64]:
        """Initial separating lines: each separates its piece from the footprints (slider
        rectangle and pusher disk) at both grid points it constrains, k and k + 1, through
        the nearest points of their convex hull and the piece, with the slack shared so the
        footprints keep the clearance where the initial path allows it. Pairs with the
        workspace's sides get no line."""
        pairs = pairs[pairs[:, 1] >= 0]
        if pairs.shape[0] == 0:
            return np.zeros((0, 3))
        corners, pusher = self.footprint(control_points)
        last = corners.shape[0] - 1
        disks = shapely.get_coordinates(
            shapely.buffer(shapely.points(pusher), self.model.pusher_radius, quad_segs=4)
        ).reshape(pusher.shape[0], -1, 2)
        body = np.concatenate([corners, disks], axis=1)
        pts = np.concatenate([body[pairs[:, 0]], body[np.minimum(pairs[:, 0] + 1, last)]], axis=1)
        hulls = shapely.convex_hull(shapely.multipoints(pts))
        pieces = np.array(
            [shapely.Polygon(self.obstacles.pieces[o].vertices) for o in pairs[:, 1]], dtype=object
        )
        ends = shapely.get_coordinates(shapely.shortest_line(hulls, pieces)).reshape(-1, 2, 2)
        a, b = ends[:, 0], ends[:, 1]
        n = b - a
        gap = np.linalg.norm(n, axis=1)
        touching = gap < 1e-9
        if np.any(touching):
            centre_piece = shapely.get_coordinates(shapely.centroid(pieces[touching]))
            centre_foot = pts[touching].mean(axis=1)
            n[touching] = centre_piece - centre_foot
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        clr = self.separation_gap
        off = np.einsum("ij,ij->i", n, a) + np.where(gap >= clr, 0.5 * (gap + clr), gap)
        return np.column_stack([n, off])

    def build(
        self,
        initial_control_points: npt.ArrayLike,
        pairs: NDArray[np.intp],
        hyperplanes: NDArray[np.float64] | None = None,
        orders: int = 3,
        start_speeds: bool = False,
    ) -> GeometricNLP:
        """The constraints of step 1 as CasADi expressions, with an initial point.

        Parameters
        ----------
        initial_control_points : array_like, shape (n_control, 2)
        pairs : ndarray of int, shape (m, 2)
            (grid index, piece index) pairs: a separating line for each obstacle piece, the
            workspace bound for each side (negative index, :data:`WALLS`). Only these
            points are kept inside the workspace.
        hyperplanes : ndarray, shape (number of obstacle pairs, 3), optional
            Initial ``(n_x, n_y, b)`` of the lines; from nearest points by default.
        orders : int
            Path derivatives lifted at the grid points: 3 (zeta, zeta', zeta'') for the
            geometry, 5 to also express the inputs (for the joint refinement).
        start_speeds : bool
            Widen the bounds on ``|zeta'|`` (a regular parametrisation, relative to the
            control polygon's length) to contain the start's. For the joint refinement,
            which starts from optima: their control polygons are shorter than their
            guesses', and bounds made afresh from them can exclude them, which sends
            IPOPT into its restoration phase at the first iterate.

        Returns
        -------
        GeometricNLP
        """
        import casadi as ca  # only this formulation needs CasADi: loaded on first use

        model, opts = self.model, self.options
        P0 = np.asarray(initial_control_points, dtype=np.float64)
        H0 = self._hyperplanes(P0, pairs) if hyperplanes is None else hyperplanes
        walls, pairs = pairs[pairs[:, 1] < 0], pairs[pairs[:, 1] >= 0]
        n, n_pairs, n_pts = self.n_control, pairs.shape[0], self.tau.size
        length0 = float(np.sum(np.linalg.norm(np.diff(P0, axis=0), axis=1)))
        basis = self.basis if orders <= len(self.basis) else basis_matrices(self.knots, n, self.tau, orders)

        P = ca.SX.sym("P", n, 2)
        H = ca.SX.sym("H", n_pairs, 3)
        # lifted: zeta and its tau-derivatives at the grid points are variables tied to P
        # linearly, so every nonlinear expression depends on one grid point's numbers only
        Z = ca.SX.sym("Z", n_pts, 2 * orders)
        derivs = [Z[:, 2 * k : 2 * k + 2] for k in range(orders)]
        z, d1, d2 = derivs[:3]
        s2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
        s = ca.sqrt(s2)
        cos_t, sin_t = d1[:, 1] / s, -d1[:, 0] / s
        cross = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
        c = model.beta**2 * cross / (s2 * s)
        body = body_corners(model)
        px = [z[:, 0] + cos_t * qx - sin_t * qy for qx, qy in body]
        py = [z[:, 1] + sin_t * qx + cos_t * qy for qx, qy in body]
        pus_x = z[:, 0] + cos_t * c + sin_t * model.alpha
        pus_y = z[:, 1] + sin_t * c - cos_t * model.alpha

        g: list[ca.SX] = []
        lbg: list[NDArray[np.float64]] = []
        ubg: list[NDArray[np.float64]] = []

        def add(expr: ca.SX, lo: float | NDArray[np.float64], hi: float | NDArray[np.float64]) -> None:
            size = expr.numel()
            g.append(ca.vec(expr))
            lbg.append(np.broadcast_to(np.asarray(lo, dtype=np.float64), (size,)).copy())
            ubg.append(np.broadcast_to(np.asarray(hi, dtype=np.float64), (size,)).copy())

        for k, Bk in enumerate(basis[:orders]):
            dense = np.where(np.abs(Bk) > 1e-14, Bk, 0.0)
            add(derivs[k] - ca.DM(csc_matrix(dense)) @ P, 0.0, 0.0)
        # end points and headings
        add(P[0, :].T - ca.DM([self.start[0], self.start[1]]), 0.0, 0.0)
        add(P[n - 1, :].T - ca.DM([self.goal[0], self.goal[1]]), 0.0, 0.0)
        for idx, other, pose, sign in ((1, 0, self.start, 1.0), (n - 2, n - 1, self.goal, -1.0)):
            if pose[2] is None:
                continue
            e = np.array([-np.sin(pose[2]), np.cos(pose[2])])
            d = sign * (P[idx, :] - P[other, :])
            add(d[0] * e[1] - d[1] * e[0], 0.0, 0.0)
            add(d[0] * e[0] + d[1] * e[1], 1e-3 * length0, np.inf)
        # a regular parametrisation and the contact bound |c| <= a/2 (correction 6)
        speeds2 = np.array([0.25 * length0, 2.5 * length0]) ** 2
        if start_speeds:
            start2 = np.sum((basis[1] @ P0) ** 2, axis=1)
            speeds2 = np.array([min(speeds2[0], start2.min()), max(speeds2[1], start2.max())])
        add(s2, speeds2[0], speeds2[1])
        if opts.tangent_rows:
            # the tangent turns by at most the curvature bound times the arc between two
            # points (arc <= 1.1 chord): cos(turn) >= 1 - (kappa_max chord)^2 / 2, and never
            # by a right angle or more
            dot = d1[:-1, 0] * d1[1:, 0] + d1[:-1, 1] * d1[1:, 1]
            step = z[1:, :] - z[:-1, :]
            kappa2 = (1.1 * model.max_curvature) ** 2
            chord2 = step[:, 0] ** 2 + step[:, 1] ** 2
            add(dot, 0.0, np.inf)
            add(dot / (s[:-1] * s[1:]) + 0.5 * kappa2 * chord2, 1.0, np.inf)
        add(c, *model.contact_bounds(opts.contact_margin))
        # workspace, at the grid points near its sides
        if self.workspace is not None:
            m = self.clearance + opts.clearance_margin
            r = model.pusher_radius
            for k, bound in enumerate(self.workspace):
                idx = walls[walls[:, 1] == -1 - k, 0].tolist()
                if not idx:
                    continue
                sign = 1.0 if k % 2 == 0 else -1.0  # a lower (x_min, y_min) or an upper side
                coords, centre = (px, pus_x) if k < 2 else (py, pus_y)
                for expr, gap in [(cx, m) for cx in coords] + [(centre, m + r)]:
                    add(sign * expr[idx], sign * bound + gap, np.inf)
        # separating lines
        if n_pairs:
            clr = self.separation_gap
            nx, ny, off = H[:, 0], H[:, 1], H[:, 2]
            add(nx**2 + ny**2, -np.inf, 1.0)
            for piece_id in np.unique(pairs[:, 1]):
                sel = np.flatnonzero(pairs[:, 1] == piece_id).tolist()
                for vx, vy in self.obstacles.pieces[piece_id].vertices:
                    add(nx[sel] * vx + ny[sel] * vy - off[sel], 0.0, np.inf)
            last = n_pts - 1
            for shift in (0, 1):
                jj = np.minimum(pairs[:, 0] + shift, last)
                if shift and np.all(jj == pairs[:, 0]):
                    continue
                idx = jj.tolist()
                for cx, cy in zip(px, py, strict=True):
                    add(off - nx * cx[idx] - ny * cy[idx], clr, np.inf)
                add(off - nx * pus_x[idx] - ny * pus_y[idx], clr + model.pusher_radius, np.inf)

        dt = np.diff(self.tau)
        weights = ca.DM(0.5 * (np.concatenate([[0.0], dt]) + np.concatenate([dt, [0.0]])))
        length = ca.dot(weights, s)
        regularisation = opts.gamma * ca.dot(weights, s2) / length0
        Z0 = np.hstack([m @ P0 for m in basis[:orders]])
        x0 = np.concatenate([P0.ravel(order="F"), H0.ravel(order="F"), Z0.ravel(order="F")])
        return GeometricNLP(
            x=ca.veccat(P, H, Z),
            g=ca.vertcat(*g),
            lbg=np.concatenate(lbg),
            ubg=np.concatenate(ubg),
            x0=x0,
            length=length,
            regularisation=regularisation,
            derivs=derivs,
            n_control=n,
            n_pairs=n_pairs,
        )

    def solve(
        self,
        initial_control_points: npt.ArrayLike,
        pairs: NDArray[np.intp],
        hyperplanes: NDArray[np.float64] | None = None,
        deadline: float = float("inf"),
    ) -> tuple[GeometricResult, NDArray[np.float64]]:
        """Solve the NLP from an initial guess, stopping at ``deadline`` (a
        ``clock.now()`` value); returns the result and the lines found."""
        import casadi as ca

        t0 = clock.now()
        nlp = self.build(initial_control_points, pairs, hyperplanes)
        options = ipopt_options(self.options.max_iter)
        if np.isfinite(deadline):
            options["ipopt.max_wall_time"] = max(deadline - clock.now(), 1e-3)
        solver = ca.nlpsol(
            "geometric", "ipopt", {"x": nlp.x, "f": nlp.length + nlp.regularisation, "g": nlp.g}, options
        )
        sol = solver(x0=nlp.x0, lbg=nlp.lbg, ubg=nlp.ubg)
        stats = solver.stats()
        P_opt, H_opt = nlp.unpack(np.asarray(sol["x"]).ravel())
        path = BSplinePath(self.knots, P_opt, DEGREE)
        status = str(stats.get("return_status", "unknown"))
        ok = bool(stats.get("success", False)) or status == "Solved_To_Acceptable_Level"
        result = GeometricResult(
            success=ok,
            status=status,
            message="shortest path found" if ok else f"IPOPT stopped: {status}",
            path=path,
            length=path.length,
            iterations=int(stats.get("iter_count", 0)),
            wall_time=clock.now() - t0,
            n_variables=int(nlp.x.numel()),
            n_constraints=int(nlp.g.numel()),
            n_pairs=nlp.n_pairs,
            n_grid=self.tau.size - 1,
            pairs=pairs,
        )
        return result, H_opt


def ipopt_options(max_iter: int) -> dict[str, Any]:
    """IPOPT settings of the planner's NLPs.

    The initial guesses are close to feasible, so the barrier starts small (monotone
    ``mu``, from 1e-4): an adaptive or large initial barrier first pushes the iterate far
    from the guess and costs many more iterations.
    """
    return {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": 1e-8,
        "ipopt.acceptable_tol": 1e-6,
        "ipopt.acceptable_iter": 10,
        "ipopt.mu_strategy": "monotone",
        "ipopt.mu_init": 1e-4,
    }


@dataclass(frozen=True, eq=False)
class GeometricNLP:
    """Variables, constraints and objective terms of step 1, as CasADi expressions.

    Attributes
    ----------
    x : casadi.SX
        All variables: control points (column-major), separating lines, lifted derivatives.
    g : casadi.SX
        Constraints, with bounds ``lbg <= g <= ubg``.
    lbg, ubg : ndarray
    x0 : ndarray
        Initial point.
    length, regularisation : casadi.SX
        The path length (trapezoidal rule) and the paper's ``gamma int |zeta'|^2`` term.
    derivs : list of casadi.SX, each shape (n_grid + 1, 2)
        zeta and its tau-derivatives at the grid points.
    n_control, n_pairs : int
    """

    x: ca.SX
    g: ca.SX
    lbg: NDArray[np.float64]
    ubg: NDArray[np.float64]
    x0: NDArray[np.float64]
    length: ca.SX
    regularisation: ca.SX
    derivs: list[ca.SX]
    n_control: int
    n_pairs: int

    def unpack(self, xs: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Control points (n_control, 2) and lines (n_pairs, 3) from a vector of variables."""
        n, m = self.n_control, self.n_pairs
        return xs[: 2 * n].reshape((n, 2), order="F"), xs[2 * n : 2 * n + 3 * m].reshape((m, 3), order="F")


def subdivided(problem: GeometricProblem) -> GeometricProblem:
    """The same problem on a finer spline: a knot inserted in the middle of every knot span
    (the finer spline space contains the coarser one, so :meth:`GeometricProblem.fit` moves
    a path onto it unchanged). The grid follows the knots (every span is cut in four), so it
    is refined too."""
    spans = np.unique(problem.knots)
    knots = np.sort(np.concatenate([problem.knots, 0.5 * (spans[:-1] + spans[1:])]))
    return replace(problem, n_control=knots.size - DEGREE - 1, knot_vector=knots)


def kinked(path: BSplinePath, model: SliderPusher, tau: NDArray[np.float64], per_cell: int = 8) -> bool:
    """Whether ``path`` turns back (its tangent by more than a right angle) or turns sharply
    (``|c|`` over twice its bound) between two of ``per_cell`` samples in some cell of ``tau``."""
    frac = np.arange(per_cell) / per_cell
    t = np.append((tau[:-1, None] + np.diff(tau)[:, None] * frac).ravel(), tau[-1])
    d1 = path(t, order=1)
    if np.any(np.sum(d1[:-1] * d1[1:], axis=1) <= 0.0):
        return True
    with np.errstate(divide="ignore", invalid="ignore"):  # a stop (zeta' = 0) counts as sharp
        kappa = np.abs(path.curvature(t))
    return bool(np.any(~(kappa <= 2.0 * model.max_curvature)))


def solve_geometric(
    problem: GeometricProblem,
    initial_control_points: npt.ArrayLike,
    max_rounds: int = 4,
    longest: float = np.inf,
    deadline: float = float("inf"),
) -> GeometricResult:
    """Solve ``problem`` from an initial guess, adding separating lines where the path went,
    until ``deadline`` (a ``clock.now()`` value).

    Pairs are activated near the initial guess (within a window of grid points); after each
    solve, pieces that came near the new path are added and the NLP is solved again, from
    the last iterate, or from the initial guess where the path went through a piece that
    had no separating line there (a penetrating iterate gives no useful line), until no
    pair is missing. If pairs are still missing after ``max_rounds``, the result is marked
    unsuccessful. A solution that turns back or sharply between grid points is solved
    again with the tangent rows, unless it is already longer than ``longest`` [m] (the
    rows can only lengthen it): it is then returned unsuccessful, as ``Longer_Than_Given``.
    """
    opts = problem.options
    P_init = np.asarray(initial_control_points, dtype=np.float64)
    P = P_init
    window = max(2, opts.n_grid // 10)
    pairs = problem.near_pairs(P, opts.activation_distance, window)
    hyper: NDArray[np.float64] | None = None
    total_time, total_iter = 0.0, 0
    result: GeometricResult | None = None
    missing = 0
    for _ in range(max_rounds):
        result, H = problem.solve(P, pairs, hyper, deadline)
        total_time += result.wall_time
        total_iter += result.iterations
        extra, crossed = problem.missing_pairs(result.path.control_points, pairs)
        missing = extra.shape[0]
        if missing == 0:
            break
        pairs = np.vstack([pairs, extra])
        if crossed:
            P, hyper = P_init, None  # went through an unconstrained piece: start again
        else:
            current = result.path.control_points
            P, hyper = current, np.vstack([H, problem._hyperplanes(current, extra)])
    assert result is not None
    success = result.success and missing == 0
    if success and not opts.tangent_rows and kinked(result.path, problem.model, problem.tau):
        # a cusp or a sharp turn between grid points, where c is small at the points: the
        # path stops and turns back (zeta'' along zeta'), or turns within one cell, which
        # shortens paths that must leave or arrive with a given heading. Solved again
        # with the tangent rows
        if result.length > longest:
            return replace(
                result,
                success=False,
                status="Longer_Than_Given",
                message=f"the path turns back or sharply between grid points and is already longer than {longest:.3f} m",
                iterations=total_iter,
                wall_time=total_time,
            )
        again = replace(problem, options=replace(opts, tangent_rows=True))
        res = solve_geometric(again, initial_control_points, max_rounds, longest, deadline)
        return replace(res, iterations=res.iterations + total_iter, wall_time=res.wall_time + total_time)
    return GeometricResult(
        success,
        result.status if missing == 0 else "Separating_Lines_Missing",
        result.message
        if missing == 0
        else f"the path still came near {missing} unconstrained piece(s) after {max_rounds} rounds",
        result.path,
        result.length,
        total_iter,
        total_time,
        result.n_variables,
        result.n_constraints,
        result.n_pairs,
        result.n_grid,
        result.pairs,
    )
