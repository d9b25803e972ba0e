"""Limits between the nodes of a timing: step 2's constraints hold at its nodes only, so
the inputs are checked on finer samples of every cell, and a timing is slowed down
where they exceed a limit."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..._validate import check_int
from ...errors import InvalidInputError
from ...flatness import input_expressions
from ...limits import Limits
from ...model import SliderPusher
from ...paths import FlatPath
from ...timing import PiecewiseZTimeLaw, piecewise_z
from .optimal import TimingResult
from .reachability import (
    OMEGA_P,
    V_P,
    acceleration_ratios,
    fifth_from_left,
    input_rates,
    speed_problem,
    stack_inputs,
    total_time,
    unit_expressions,
    unit_rate_inputs,
)

__all__ = ["TimingCheck", "check_timing", "hold_between_nodes", "limit_ratios", "peak_limit_ratio"]


@dataclass(frozen=True, eq=False)
class TimingCheck:
    """The limits of a timing checked between its nodes (see :func:`check_timing`).

    Attributes
    ----------
    ok : bool
        No ratio exceeds ``1 + rtol``.
    tau : ndarray, shape (K, refine + 1)
        Sampled path coordinates, row k covering cell ``[tau_k, tau_{k+1}]`` end to end.
    ratios : dict of str to ndarray, shape (K, refine + 1)
        ``|value| / limit`` for each limited quantity (``'speed'``, ``'turn_rate'`` and, when
        set, ``'accel'``, ``'angular_accel'``); accelerations use the cell's own ``tau_ddot``.
    max_ratio : dict of str to float
        The largest ratio of each quantity.
    violating_cells : ndarray of int, shape (m,)
        Cells k with some ratio above ``1 + rtol``: refine the grid there.
    rtol : float
    """

    ok: bool
    tau: NDArray[np.float64]
    ratios: dict[str, NDArray[np.float64]]
    max_ratio: dict[str, float]
    violating_cells: NDArray[np.intp]
    rtol: float = field(default=1e-3)

    @property
    def worst(self) -> float:
        """The largest ratio over all quantities."""
        return max(self.max_ratio.values())


def limit_ratios(
    model: SliderPusher,
    path: FlatPath,
    limits: Limits,
    grid: NDArray[np.float64],
    z: NDArray[np.float64],
    tau: NDArray[np.float64],
    stretch: bool = False,
) -> NDArray[np.float64]:
    """The largest ratio |value| / limit over every limited quantity at path points ``tau``.

    ``z`` is linear in tau between grid nodes and ``tau_ddot = z'/2`` constant on each cell,
    so velocities are ``sqrt(z) u_geo`` and accelerations ``tau_ddot u_geo + z du_geo``
    exactly, as executed by the time law.

    With ``stretch``, each acceleration's ratio is replaced by its square root: the factor
    by which the whole timing must be slowed down for that limit to hold (dividing z by
    ``w^2`` divides the velocities by w and the accelerations by ``w^2``).
    """
    if limits.has_accel_limits:
        u, du = unit_rate_inputs(model, path, tau)
        v_p, omega_p = u[:, 2], u[:, 3]
    else:  # the inputs alone, without the states
        d = path.derivatives(tau)
        expr = input_expressions([(d[k, :, 0], d[k, :, 1]) for k in range(5)], model.beta, model.alpha)
        v_p, omega_p = expr["v_p"], expr["omega_p"]
    zt = np.interp(tau, grid, z)
    root = np.sqrt(zt)
    ratios = [np.abs(root * v_p) / limits.max_speed, np.abs(root * omega_p) / limits.max_turn_rate]
    if limits.has_accel_limits:
        k = np.clip(np.searchsorted(grid, tau, side="right") - 1, 0, grid.size - 2)
        tau_ddot = 0.5 * (z[k + 1] - z[k]) / (grid[k + 1] - grid[k])
        for ratio in acceleration_ratios(limits, u, du, zt, tau_ddot).values():
            ratios.append(np.sqrt(ratio) if stretch else ratio)
    return np.max(ratios, axis=0)


def peak_limit_ratio(
    model: SliderPusher,
    path: FlatPath,
    limits: Limits,
    grid: NDArray[np.float64],
    z: NDArray[np.float64],
    stretch: bool = False,
) -> float:
    """The supremum of the limit ratios between the nodes of a timing, to about 1e-9
    (of the stretch factors with ``stretch``, as in :func:`limit_ratios`).

    Each cell is sampled at 17 points; around every local maximum of the samples of the
    cells that could come within 1e-3 of the worst, and on either side of every breakpoint
    of the path (where the accelerations jump), a vectorised golden-section search closes
    in on the peak (a sharp peak of omega_p between samples would otherwise go unseen).
    """
    samples = _cell_samples(model, path, limits, grid, z, stretch)
    return _peak(model, path, limits, grid, z, *samples, stretch)


def _cell_samples(
    model: SliderPusher,
    path: FlatPath,
    limits: Limits,
    grid: NDArray[np.float64],
    z: NDArray[np.float64],
    stretch: bool = False,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """17 equidistant points of each cell (ends included) and the limit ratios there, each
    shape (K, 17)."""
    frac = np.linspace(0.0, 1.0, 17)
    tau = grid[:-1, None] + np.diff(grid)[:, None] * frac[None, :]
    ratios = limit_ratios(model, path, limits, grid, z, tau.ravel(), stretch).reshape(tau.shape)
    return tau, ratios


def _sample_peaks(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each cell's largest ratio, shape (K,), from its samples ``r`` (K, m): the largest
    sample, or the vertex of the parabola through it and its neighbours (the two after the
    first sample, the two before the last) where that vertex lies among them."""
    rows = np.arange(r.shape[0])
    j = np.clip(np.argmax(r, axis=1), 1, r.shape[1] - 2)
    y0, y1, y2 = r[rows, j - 1], r[rows, j], r[rows, j + 1]
    curvature = y0 - 2.0 * y1 + y2
    bent = curvature < 0.0
    safe = np.where(bent, curvature, -1.0)
    offset = 0.5 * (y0 - y2) / safe  # the vertex, in sample spacings from sample j
    vertex = y1 - (y2 - y0) ** 2 / (8.0 * safe)
    return np.maximum(r.max(axis=1), np.where(bent & (np.abs(offset) <= 1.0), vertex, -np.inf))


def _peak(
    model: SliderPusher,
    path: FlatPath,
    limits: Limits,
    grid: NDArray[np.float64],
    z: NDArray[np.float64],
    tau: NDArray[np.float64],
    r: NDArray[np.float64],
    stretch: bool = False,
) -> float:
    """:func:`peak_limit_ratio` from the samples of :func:`_cell_samples`."""
    best = r.max(axis=1)
    worst = float(best.max())
    # a cell can peak between its samples by about an eighth of its largest second
    # difference (a parabola through three samples): those that might reach the worst are
    # searched too, so that a narrow peak next to a low sample is not missed
    between = np.abs(np.diff(r, n=2, axis=1)).max(axis=1) / 8.0
    pick = np.flatnonzero(best + between >= worst - 1e-3)
    # every local maximum of their samples is bracketed (both ends of a cell can tie, with
    # a kink at a knot beside the lower one)
    sub = r[pick]
    padded = np.pad(sub, ((0, 0), (1, 1)), constant_values=-np.inf)
    rows, j = np.nonzero((sub >= padded[:, :-2]) & (sub >= padded[:, 2:]))
    cells = pick[rows]
    spacing = np.diff(grid) / (r.shape[1] - 1)
    lo = np.maximum(tau[cells, j] - spacing[cells], grid[cells])
    hi = np.minimum(tau[cells, j] + spacing[cells], grid[cells + 1])
    # the accelerations jump at the path's breakpoints (a quintic spline's fifth derivative
    # does), which no sample may show: a bracket on either side of each
    knots = path.breakpoints()
    knots = knots[(knots > grid[0]) & (knots < grid[-1])]
    left = np.searchsorted(grid, knots, side="left") - 1
    right = np.searchsorted(grid, knots, side="right") - 1
    lo = np.concatenate([lo, np.maximum(knots - spacing[left], grid[left]), knots])
    hi = np.concatenate([hi, knots, np.minimum(knots + spacing[right], grid[right + 1])])
    cell = np.concatenate([cells, left, right])
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    for _ in range(30):  # the bracket shrinks to 1e-6 of a sample spacing
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        fa, fb = np.split(limit_ratios(model, path, limits, grid, z, np.concatenate([a, b]), stretch), 2)
        lo, hi = np.where(fa > fb, lo, a), np.where(fa > fb, b, hi)
        top = np.maximum(fa, fb)
        worst = max(worst, float(top.max()))
        # a bracket is searched on while its peak might still pass the worst: by its
        # curvature (the cell's, from the samples) over the bracket's width, or by its slope
        # if the peak is at an end (a kink at a knot); on a plateau of saturated cells most
        # brackets drop out after a few steps
        width = (hi - lo) / spacing[cell]
        rise = 4.0 * between[cell] * width**2 + 2.0 * np.abs(fa - fb) * (hi - lo) / np.maximum(b - a, 1e-300)
        keep = top + rise >= worst
        if not keep.any():
            break
        lo, hi, cell = lo[keep], hi[keep], cell[keep]
    return worst


#: The planner's tolerance on the greedy TOPP-RA profile's distance to the optimum, and on
#: the limits' excess between the nodes before a cell is split.
PLANNER_GAP = 1e-3


def hold_between_nodes(
    model: SliderPusher,
    path: FlatPath,
    limits: Limits,
    grid: NDArray[np.float64],
    z: NDArray[np.float64],
    resolve: Callable[[NDArray[np.float64]], NDArray[np.float64] | None],
    max_splits: int = 3,
    tolerance: float = PLANNER_GAP,
    local_passes: int = 3,
) -> tuple[NDArray[np.float64], NDArray[np.float64], PiecewiseZTimeLaw, float]:
    """Make a node-wise timing hold between its nodes too.

    Between the nodes the limits may be exceeded by O(h^2), and by more where an input at
    unit rate changes fast (at a sharp turn, near the ends). The cells whose excess (on 17
    samples) is above ``tolerance`` are split in four and the timing solved again on the
    finer grid by ``resolve``, up to ``max_splits`` times.

    What is left is removed by scaling z down: every input is linear in tau_dot and every
    acceleration linear in (z, z'), so dividing z by ``w^2`` divides every velocity ratio
    by w and every acceleration ratio by ``w^2``.

    * With velocity limits only, cell by cell: each cell whose peak ratio w (estimated
      from its samples, :func:`_sample_peaks`) is above 1 has z at its two nodes divided
      by ``w^2`` (so on the whole cell, z being linear in it). A lower z only lowers the
      velocities of the neighbouring cells. The cells are sampled again after each such
      pass, up to ``local_passes`` times. On the default scenario's two-step path on 1000
      cells, this made the push 1.1e-4 longer than the node-wise optimum, against 1.0e-3
      for the uniform scaling alone.
    * Then everywhere, for whatever remains (and with acceleration limits, where lowering
      single nodes steepens the neighbouring cells' slopes): with w the largest velocity
      ratio or square root of an acceleration ratio between the nodes
      (:func:`peak_limit_ratio` with ``stretch``), z is divided by ``w^2``, for a time w
      times longer. ``tolerance`` bounds that w too.

    Parameters
    ----------
    grid, z : ndarray, shape (K + 1,)
        A node-wise timing (``tau_dot^2`` at the nodes).
    resolve : callable
        ``resolve(finer_grid) -> z`` on that grid, or None when it fails (the last timing
        is then kept).
    local_passes : int
        Rounds of lowering the nodes of the cells that exceed a velocity limit, >= 0
        (0: the uniform scaling alone). Unused with acceleration limits.

    Returns
    -------
    grid, z : ndarray
        The final grid and its node-wise timing.
    law : PiecewiseZTimeLaw
        That timing, lowered where it exceeds a limit between the nodes.
    scale : float
        ``law.T`` over the node-wise timing's duration, >= 1.
    """
    tau, r = _cell_samples(model, path, limits, grid, z, stretch=True)
    for _ in range(max_splits):
        bad = np.flatnonzero(r.max(axis=1) > 1.0 + tolerance)
        if bad.size == 0:
            break
        quarters = grid[bad, None] + np.diff(grid)[bad, None] * np.array([0.25, 0.5, 0.75])[None, :]
        finer = np.union1d(grid, quarters.ravel())
        z_finer = resolve(finer)
        if z_finer is None:
            break
        grid, z = finer, z_finer
        tau, r = _cell_samples(model, path, limits, grid, z, stretch=True)
    held = z
    for _ in range(0 if limits.has_accel_limits else local_passes):
        peaks = _sample_peaks(r)
        over = np.flatnonzero(peaks > 1.0)
        if over.size == 0:
            break
        divide = np.ones_like(held)
        np.maximum.at(divide, np.concatenate([over, over + 1]), np.tile(peaks[over] ** 2, 2))
        held = held / divide
        tau, r = _cell_samples(model, path, limits, grid, held, stretch=True)
    worst = _peak(model, path, limits, grid, held, tau, r, stretch=True)
    law = piecewise_z(grid, held / (1.0 if worst <= 1.0 else worst * (1.0 + 1e-9)) ** 2)
    return grid, z, law, law.T / total_time(np.diff(grid), z)


def check_timing(
    model: SliderPusher,
    path: FlatPath,
    limits: Limits,
    timing: TimingResult | PiecewiseZTimeLaw,
    refine: int = 10,
    rtol: float = 1e-3,
) -> TimingCheck:
    """Check a piecewise-linear-z timing against the limits between its nodes.

    Each cell is sampled at ``refine + 1`` points, ends included; ``z`` is linear in tau on the
    cell and ``tau_ddot`` constant, so the inputs ``sqrt(z) u_geo`` and their rates
    ``tau_ddot u_geo + z du_geo`` are those of the time law, exactly.

    Parameters
    ----------
    model : SliderPusher
    path : FlatPath
    limits : Limits
    timing : TimingResult or PiecewiseZTimeLaw
        A successful result of :func:`~flatpush.planning.timing.optimal.optimal_timing`, or its time law.
    refine : int
        Sub-intervals per cell, >= 1.
    rtol : float
        Relative excess over a limit that counts as a violation, >= 0. Velocity limits are
        exceeded by O(h^2) between nodes where ``zmax`` is convex, so 0 flags nearly any grid.

    Returns
    -------
    TimingCheck

    Examples
    --------
    >>> from flatpush.paths import BSplinePath
    >>> from flatpush.planning.timing.optimal import optimal_timing
    >>> path = BSplinePath.from_waypoints([[0, 0], [0, 1], [1, 2], [2, 2], [3, 3], [3, 4]])
    >>> model, limits = SliderPusher(1.0, 1.0, 0.2), Limits(2.0, 1.5)
    >>> coarse = check_timing(model, path, limits, optimal_timing(model, path, limits, n_grid=20))
    >>> fine = check_timing(model, path, limits, optimal_timing(model, path, limits, n_grid=400))
    >>> bool(coarse.worst > fine.worst > 1.0)
    True
    """
    refine = check_int("refine", refine, 1)
    if not isinstance(rtol, (int, float)) or not rtol >= 0:
        raise InvalidInputError(f"rtol: expected a number >= 0, got {rtol!r}")
    if isinstance(timing, TimingResult):
        if timing.time_law is None:
            raise InvalidInputError(
                f"timing: expected a successful TimingResult, got status {timing.status!r}"
            )
        law = timing.time_law
    elif isinstance(timing, PiecewiseZTimeLaw):
        law = timing
    else:
        raise InvalidInputError(
            f"timing: expected a TimingResult or PiecewiseZTimeLaw, got {type(timing).__name__}"
        )
    nodes, z_nodes = law.grid, law.z
    h = np.diff(nodes)
    frac = np.linspace(0.0, 1.0, refine + 1)
    tau = nodes[:-1, None] + h[:, None] * frac[None, :]  # (K, refine + 1)
    tau[:, -1] = nodes[1:]
    z = z_nodes[:-1, None] + (z_nodes[1:] - z_nodes[:-1])[:, None] * frac[None, :]
    shape = tau.shape
    flat = tau.ravel()
    derivs = path.derivatives(flat, up_to=5 if limits.has_accel_limits else 4)
    if limits.has_accel_limits:
        ends = np.zeros(shape, dtype=bool)
        ends[:, -1] = True  # the end of a cell takes the left limit of zeta'''''
        derivs[5, ends.ravel()] = fifth_from_left(path, flat[ends.ravel()])
    if speed_problem(derivs) is not None:
        raise InvalidInputError("path: expected a nonzero speed |dzeta/dtau| > 0 along the timing")
    geo = stack_inputs(unit_expressions(model, derivs)).reshape(*shape, 4)
    root = np.sqrt(np.maximum(z, 0.0))
    ratios = {
        "speed": root * np.abs(geo[..., V_P]) / limits.max_speed,
        "turn_rate": root * np.abs(geo[..., OMEGA_P]) / limits.max_turn_rate,
    }
    if limits.has_accel_limits:
        rates = input_rates(model, derivs).reshape(*shape, 4)
        u = (0.5 * np.diff(z_nodes) / h)[:, None]
        ratios.update(acceleration_ratios(limits, geo, rates, z, u))
    worst = np.max(np.stack(list(ratios.values())), axis=(0, 2))
    cells = np.flatnonzero(worst > 1.0 + rtol)
    return TimingCheck(
        ok=cells.size == 0,
        tau=tau,
        ratios=ratios,
        max_ratio={name: float(r.max()) for name, r in ratios.items()},
        violating_cells=cells,
        rtol=float(rtol),
    )
