"""Step 1 by sequential convex programming: the shortest path as a series of small QPs.

The same problem as the IPOPT formulation of :mod:`flatpush.planning.path.problem` (length
plus the paper's regularisation, over the control points of a clamped degree-5 B-spline,
with the contact bound ``|c| <= a/2``, a regular parametrisation, the workspace and the
clearance to every obstacle piece), solved on its true unknowns only: the free control
points. The end points are fixed and a given heading fixes the direction of the second
(or second to last) control point, so those enter as one distance along the heading.

The objective is convex in the control points (a sum of norms of linear maps plus a
quadratic), so its exact Hessian is the QP's. The constraints
(:class:`~flatpush.planning.path.rows.PathConstraints`) are linearised at every
iterate, with exact derivatives of the flat maps. The IPOPT formulation separates slider
and pusher from a piece by one common line, this one by a line each, which is what the
verification checks; where both lie on the same side of the piece the two agree.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from ...paths import BSplinePath
from .. import clock
from ..scp import LocalModel, SCPOptions, minimize
from .problem import DEGREE, GeometricProblem, GeometricResult, kinked
from .rows import FootprintModel, PathConstraints

__all__ = ["solve_shortest"]


class _Step1:
    """The local models of step 1 on one problem."""

    def __init__(self, problem: GeometricProblem, start_points: NDArray[np.float64]) -> None:
        self.constraints = PathConstraints(problem, start_points)
        self.map = self.constraints.map
        dt = np.diff(problem.tau)
        self.weights = 0.5 * (np.concatenate([[0.0], dt]) + np.concatenate([dt, [0.0]]))
        self.gamma = problem.options.gamma / self.constraints.length0
        self.n_pairs = 0

    def objective(self, fp: FootprintModel) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        """Length plus regularisation, its gradient and its (exact, convex) Hessian."""
        d1 = fp.derivs[1]
        w, gamma = self.weights, self.gamma
        s = np.sqrt(fp.speed2)
        u = d1 / s[:, None]
        value = float(w @ s + gamma * (w @ fp.speed2))
        jx, jy = self.constraints.seeds[2], self.constraints.seeds[3]
        grad = (w * u[:, 0]) @ jx + (w * u[:, 1]) @ jy + gamma * (w @ fp.speed2_jac)
        ws = w / s
        hxx = ws * (1.0 - u[:, 0] ** 2) + 2.0 * gamma * w
        hyy = ws * (1.0 - u[:, 1] ** 2) + 2.0 * gamma * w
        hxy = -ws * u[:, 0] * u[:, 1]
        hess = jx.T @ (hxx[:, None] * jx) + jy.T @ (hyy[:, None] * jy) + jx.T @ (hxy[:, None] * jy)
        return value, grad, hess + (jx.T @ (hxy[:, None] * jy)).T

    def local(self, q: NDArray[np.float64]) -> LocalModel:
        fp = self.constraints.footprint(q)
        f, grad, hess = self.objective(fp)
        rows = self.constraints.rows(q, fp, keep=self.constraints.activation)
        self.n_pairs = rows.n_pairs
        m = q.size
        return LocalModel(
            q, f, grad, hess, rows.values, rows.jacobian, rows.keys, lambda lam: rows.curvature(lam, m)
        )


def solve_shortest(
    problem: GeometricProblem,
    initial_control_points: NDArray[np.float64],
    longest: float = np.inf,
    deadline: float = float("inf"),
) -> GeometricResult:
    """Step 1 of ``problem`` by sequential convex programming, from an initial guess.

    Like :func:`flatpush.planning.path.problem.solve_geometric`: a solution that turns back or
    sharply between grid points is solved again with the tangent rows, unless it is
    already longer than ``longest`` [m].

    Parameters
    ----------
    problem : GeometricProblem
    initial_control_points : ndarray, shape (n_control, 2)
    longest : float
        Length of the shortest path solved so far [m].
    deadline : float
        ``clock.now()`` value after which the iterations stop.

    Returns
    -------
    GeometricResult
        ``status`` is that of :func:`flatpush.planning.scp.minimize`.
    """
    t0 = clock.now()
    P0 = np.asarray(initial_control_points, dtype=np.float64)
    step = _Step1(problem, P0)
    q0 = step.map.unknowns(P0)
    radius = 0.25 * max(problem.model.width, problem.model.length)
    result = minimize(
        step.local,
        q0,
        SCPOptions(radius=radius, max_iter=problem.options.max_iter, deadline=deadline),
    )
    path = BSplinePath(problem.knots, step.map.points(result.point), DEGREE)
    out = GeometricResult(
        success=result.success,
        status=result.status,
        message="shortest path found"
        if result.success
        else f"sequential convex programming stopped: {result.status}",
        path=path,
        length=path.length,
        iterations=result.iterations,
        wall_time=clock.now() - t0,
        n_variables=step.map.size,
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
        return replace(res, iterations=res.iterations + out.iterations, wall_time=clock.now() - t0)
    return out
