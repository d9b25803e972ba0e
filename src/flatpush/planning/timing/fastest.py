"""Step 2 as the planner runs it: the exact timing of a path on a grid whose end cells are
halved towards the rest at both ends, made to hold between the nodes within the
planner's tolerance (:data:`~flatpush.planning.timing.between_nodes.PLANNER_GAP`).

The solver itself is :func:`flatpush.planning.timing.optimal.optimal_timing`; this module holds
the choices the planner makes around it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...limits import Limits
from ...model import SliderPusher
from ...paths import FlatPath
from ...timing import PiecewiseZTimeLaw
from .between_nodes import PLANNER_GAP, hold_between_nodes
from .optimal import TimingResult, make_grid, optimal_timing

__all__ = ["fastest_timing", "graded_ends", "graded_grid"]

#: How often :func:`fastest_timing` halves its first and last cells towards the ends. Where
#: the speed may jump (no acceleration limit), each end still costs ``2^-halvings`` of a
#: cell's time at full speed, a loss that 16 halvings bring below the digits the direct
#: transcription resolves. The end cells are then 2^-16 of one, and an integrator at rtol
#: 1e-7 steps over them unless told of their nodes (``breaks`` of
#: :func:`flatpush.simulate`).
END_HALVINGS = 16


def graded_grid(path: FlatPath, n_grid: int, halvings: int = END_HALVINGS) -> NDArray[np.float64]:
    """``n_grid`` equal cells on the path's domain, with nodes added at ``2^-j`` of a cell
    from either end (j = 1..``halvings``), shape ``(n_grid + 1 + 2 halvings,)``."""
    return graded_ends(make_grid(path, n_grid, None), halvings)


def graded_ends(nodes: NDArray[np.float64], halvings: int = END_HALVINGS) -> NDArray[np.float64]:
    """Increasing ``nodes`` with nodes added at ``2^-j`` of the first cell from the start and
    of the last cell from the end (j = 1..``halvings``), shape ``(nodes.size + 2 halvings,)``."""
    near = 0.5 ** np.arange(1, halvings + 1)
    first, last = nodes[1] - nodes[0], nodes[-1] - nodes[-2]
    return np.unique(np.concatenate([nodes, nodes[0] + first * near, nodes[-1] - last * near]))


def fastest_timing(
    model: SliderPusher,
    path: FlatPath,
    limits: Limits,
    n_grid: int = 1000,
    max_splits: int = 3,
    tolerance: float = PLANNER_GAP,
) -> tuple[TimingResult, PiecewiseZTimeLaw | None, float]:
    """The optimal timing on ``n_grid`` cells, made to hold between the nodes too
    (:func:`~flatpush.planning.timing.between_nodes.hold_between_nodes`, re-solving with
    :func:`~flatpush.planning.timing.optimal.optimal_timing`).

    The cells are equal, except the first and last, which are halved ``END_HALVINGS``
    times towards the ends (:func:`graded_grid`): the push starts and ends at rest, and
    with z linear in a cell a whole cell at each end would be spent getting up to speed,
    about a percent of T on a thousand cells. The greedy TOPP-RA
    profile is polished only where it is not provably within ``tolerance`` of the
    optimum (``gap_tolerance`` of :func:`~flatpush.planning.timing.optimal.optimal_timing`).

    Returns
    -------
    result : TimingResult
        The node-wise optimum on the final grid.
    law : PiecewiseZTimeLaw or None
        The time law after scaling; None when ``result`` failed.
    scale : float
        w >= 1, the factor by which the duration grew.
    """
    grid = graded_grid(path, n_grid)
    results = [optimal_timing(model, path, limits, grid=grid, polish=True, gap_tolerance=tolerance)]
    if not results[0].success or results[0].time_law is None:
        return results[0], None, 1.0

    def resolve(finer: NDArray[np.float64]) -> NDArray[np.float64] | None:
        result = optimal_timing(model, path, limits, grid=finer, polish=True, gap_tolerance=tolerance)
        if not result.success:
            return None
        results.append(result)
        return result.z

    _, _, law, scale = hold_between_nodes(
        model, path, limits, results[0].grid, results[0].z, resolve, max_splits, tolerance
    )
    return results[-1], law, scale
