"""What every peer shares with the planner: its candidate routes, initial guess and limits.

The peers start from exactly the planner's initial guess
(:func:`flatpush.planning.initial_guesses`): the candidate routes (visibility graphs, one
route per homotopy class, shortest bound first), and for each the step-1 problem and
initial B-spline (heading leads, least-squares fit, number of control points, grid size).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.ndimage import minimum_filter1d

from flatpush.model import SliderPusher
from flatpush.paths import BSplinePath
from flatpush.planning import PlannerOptions, initial_guesses
from flatpush.planning.obstacles import Obstacles
from flatpush.planning.path.problem import DEGREE, GeometricProblem
from flatpush.scenario import Scenario

__all__ = [
    "Candidate",
    "body_points",
    "candidates",
    "footprints",
    "separating_lines",
    "workspace_tuple",
]


@dataclass(frozen=True, eq=False)
class Candidate:
    """One candidate route as the planner would start step 1 on it.

    Attributes
    ----------
    bound : float
        Route length at the tightest inflation, about a lower bound on the path length [m].
    control_points : ndarray, shape (n_control, 2)
        The initial B-spline's control points.
    n_grid : int
        The planner's step-1 grid intervals for this candidate.
    problem : GeometricProblem
        Step 1 of the planner on this candidate (its grid, knots, options).
    """

    bound: float
    control_points: NDArray[np.float64]
    n_grid: int
    problem: GeometricProblem

    @property
    def initial_path(self) -> BSplinePath:
        """The initial guess as a path, tau in [0, 1]."""
        return BSplinePath(self.problem.knots, self.control_points, DEGREE)


def workspace_tuple(scenario: Scenario) -> tuple[float, float, float, float] | None:
    """``(xmin, xmax, ymin, ymax)`` of the scenario's workspace, or None."""
    return None if scenario.workspace is None else scenario.workspace.bounds


def candidates(scenario: Scenario, options: PlannerOptions | None = None) -> list[Candidate]:
    """The planner's candidate routes, shortest bound first, each with its initial spline."""
    opts = options or PlannerOptions()
    return [
        Candidate(g.candidate.bound, g.path.control_points, g.problem.options.n_grid, g.problem)
        for g in initial_guesses(scenario, opts)
    ]


def body_points(model: SliderPusher) -> NDArray[np.float64]:
    """Slider corners in the body frame, shape (4, 2), in the order step 1 uses."""
    a, b = 0.5 * model.width, 0.5 * model.length
    return np.array([[-a, -b], [a, -b], [a, b], [-a, b]])


def footprints(
    model: SliderPusher, states: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Slider corners (n, 4, 2) and pusher centres (n, 2) from states ``(x_s, y_s, theta_s, c, ...)``."""
    x, y, th, c = states[:, 0], states[:, 1], states[:, 2], states[:, 3]
    cos_t, sin_t = np.cos(th), np.sin(th)
    rot = np.stack([np.stack([cos_t, -sin_t], -1), np.stack([sin_t, cos_t], -1)], -2)
    corners = np.einsum("nij,kj->nki", rot, body_points(model)) + np.stack([x, y], -1)[:, None, :]
    pusher = np.stack(
        [x + model.alpha * sin_t + c * cos_t, y - model.alpha * cos_t + c * sin_t],
        -1,
    )
    return corners, pusher


def near_pairs(
    model: SliderPusher,
    obstacles: Obstacles,
    corners: NDArray[np.float64],
    pusher: NDArray[np.float64],
    distance: float,
    window: int = 0,
) -> NDArray[np.intp]:
    """(node, piece) pairs within ``distance``: ``GeometricProblem.near_pairs`` on given footprints."""
    if not obstacles.pieces:
        return np.empty((0, 2), dtype=np.intp)
    pts = np.concatenate([corners, pusher[:, None, :]], axis=1)
    hulls = shapely.convex_hull(shapely.multipoints(pts))
    pieces = np.array([shapely.Polygon(p.vertices) for p in obstacles.pieces], dtype=object)
    d = shapely.distance(hulls[:, None], pieces[None, :]) - model.pusher_radius
    if window > 0:
        d = minimum_filter1d(d, size=2 * window + 1, axis=0, mode="nearest")
    j, o = np.nonzero(d < distance)
    return np.column_stack([j, o]).astype(np.intp)


def separating_lines(
    obstacles: Obstacles,
    corners: NDArray[np.float64],
    pusher: NDArray[np.float64],
    pairs: NDArray[np.intp],
) -> NDArray[np.float64]:
    """Initial lines ``(n_x, n_y, b)`` from nearest points: ``GeometricProblem._hyperplanes``."""
    if pairs.shape[0] == 0:
        return np.zeros((0, 3))
    pts = np.concatenate([corners, pusher[:, None, :]], axis=1)[pairs[:, 0]]
    hulls = shapely.convex_hull(shapely.multipoints(pts))
    pieces = np.array([shapely.Polygon(obstacles.pieces[o].vertices) for o in pairs[:, 1]], dtype=object)
    ends = shapely.get_coordinates(shapely.shortest_line(hulls, pieces)).reshape(-1, 2, 2)
    a, b = ends[:, 0], ends[:, 1]
    n = b - a
    touching = np.linalg.norm(n, axis=1) < 1e-9
    if np.any(touching):
        n[touching] = shapely.get_coordinates(shapely.centroid(pieces[touching])) - pts[touching].mean(axis=1)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return np.column_stack([n, np.einsum("ij,ij->i", n, 0.5 * (a + b))])
