"""Step 2 of the planner: the fastest timing tau(t) of a given geometric path (paper 4.3).

Every input is ``tau_dot`` times its unit-rate value along the path (correction 4),
``u(t) = tau_dot u_geo(tau)`` with ``u_geo = (v_t, v_n, v_p, omega_p)`` at ``tau_dot = 1``.
With ``x = z = tau_dot^2 >= 0`` on the nodes ``tau_0 < ... < tau_K`` (correction 10) and
``z_0 = z_K = 0`` (rest at both ends):

* the velocity limits ``|v_p| <= v_max`` and ``|omega_p| <= w_max`` are pointwise bounds
  ``z_k <= zmax_k = min(v_max^2 / v_p,geo^2, w_max^2 / omega_p,geo^2)``; ``v_n >= 0`` is
  geometric (``v_n,geo = (1 + beta^2 kappa^2) |zeta'| > 0``, correction 3). The time
  ``T = sum_k 2 h_k / (sqrt z_k + sqrt z_{k+1})`` (exact for ``z`` linear in tau between nodes)
  decreases in every ``z_k``, so ``z = zmax`` (with the end zeros) is the exact optimum of the
  discretised problem under velocity limits alone (correction 4);
* the acceleration limits ``|d v_p / dt| <= a_max``, ``|d omega_p / dt| <= alpha_max`` read
  ``|u g + x g'| <= limit`` with ``u = tau_ddot = z'/2``, ``g`` the unit-rate input and ``g' =
  dg/dtau``: linear in ``(u, x)``. With ``u`` constant on each cell, ``x_{k+1} = x_k + 2 h_k u_k``
  (so ``z`` is piecewise linear, as in :class:`flatpush.timing.PiecewiseZTimeLaw`), this is the
  setting of TOPP-RA (Pham and Pham, "A new approach to time-optimal path parameterization based
  on reachability analysis", IEEE T-RO 2018). A backward pass computes the controllable sets
  ``K_k = [0, xmax_k]``, each a two-variable LP solved in closed form, and a greedy forward pass
  takes the largest admissible ``u_k``. It gives the same profile as toppra (to its 1e-4
  back-off), in a few ms for 1000 cells.

The greedy profile is optimal for the discretised problem when the largest next state is
nondecreasing in the current one at every step; the solver checks this
(:attr:`TimingResult.certified`). It fails near points where ``omega_p`` at unit rate crosses
zero with a nonzero rate (the dynamic singularities of TOPP): there the greedy pass can lose
time (much of it on a coarse grid, little on a fine one) or stop dead (``z = 0`` at an
interior node; toppra stalls the same way). The discretised problem is convex (T is the
reciprocal of a positive concave function, the constraints are linear in z), so
``polish=True`` solves it exactly by a log-barrier method with tridiagonal Newton steps; the
polish runs anyway when the greedy pass stalls.

Constraints hold at the nodes only. Between nodes ``z`` is linear but ``v_p,geo^2`` is not, so
the limits may be exceeded by O(h^2); :func:`~flatpush.planning.timing.between_nodes.check_timing` measures that on a finer grid so a
caller can refine the grid where needed.

The rates ``g'`` come from exact forward differentiation (dual numbers,
:mod:`flatpush._forward`) of :func:`flatpush.flatness.input_expressions` along the path;
``omega_p`` depends on ``zeta''''``, so ``g'`` needs
the fifth path derivative. A degree-5 :class:`~flatpush.paths.BSplinePath` has a piecewise
constant fifth derivative that jumps at the knots: a constraint of the cell that starts at a
node uses the right limit, one of the cell that ends at the node the left limit, both exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ..._validate import check_array, check_int
from ...errors import InfeasibleError, InvalidInputError
from ...flatness import INPUT_NAMES
from ...limits import Limits
from ...model import SliderPusher, wrap_angle
from ...paths import FlatPath
from ...timing import PiecewiseZTimeLaw, piecewise_z
from .. import clock
from .reachability import (
    OMEGA_P,
    V_P,
    Scheme,
    acceleration_ratios,
    acceleration_rows,
    barrier,
    fifth_from_left,
    input_rates,
    reachability,
    reachable_bound,
    speed_problem,
    stack_inputs,
    total_time,
    unit_expressions,
)

__all__ = ["ACTIVE_NAMES", "TimingResult", "optimal_timing"]

#: Labels of :attr:`TimingResult.active`: the constraint that binds at a node.
ACTIVE_NAMES = ("none", "rest", "speed", "turn_rate", "accel", "angular_accel")


_ACTIVE_TOL = 1e-7  # relative slack under which a constraint counts as binding


@dataclass(frozen=True, eq=False)
class TimingResult:
    """The fastest timing of a path on a grid, or why there is none.

    Attributes
    ----------
    success : bool
    status : str
        ``'optimal'`` (certified or polished), ``'uncertified'`` (the greedy TOPP-RA profile,
        feasible but not proven optimal: see ``polish``), ``'singular_path'`` (zeta' = 0 at a
        node: the heading is undefined),
        ``'requires_pulling'`` (the path reverses, so following it needs ``v_n < 0``) or
        ``'infeasible'`` (no motion satisfies the limits on this grid).
    message : str
        What happened, with the offending location on failure.
    grid : ndarray, shape (K + 1,)
        Path coordinates of the nodes.
    z : ndarray, shape (K + 1,)
        ``tau_dot^2`` at the nodes [1/s^2]; ``z_0 = z_K = 0``. Zeros on failure.
    tau_ddot : ndarray, shape (K,)
        ``d^2 tau / dt^2 = z'/2`` on each cell [1/s^2].
    T : float
        Total time [s]; ``inf`` on failure.
    time_law : PiecewiseZTimeLaw or None
        The timing as a time law; None on failure.
    active : ndarray of str, shape (K + 1,)
        The binding constraint at each node, one of :data:`ACTIVE_NAMES` (``'rest'`` at the
        two end nodes, ``'none'`` where nothing is within 1e-7 relative of its limit).
    z_max : ndarray, shape (K + 1,)
        The velocity-limit bound on z at each node [1/s^2].
    z_controllable : ndarray, shape (K + 1,)
        Upper ends of the controllable sets (equal to ``z_max`` inside without acceleration
        limits).
    unit_inputs : ndarray, shape (K + 1, 4)
        ``(v_t, v_n, v_p, omega_p)`` at unit rate [m, m, m, rad per unit tau].
    method : str
        ``'closed_form'`` (velocity limits only), ``'reachability'`` (TOPP-RA) or
        ``'reachability+barrier'`` (TOPP-RA polished to the exact optimum).
    scheme : str
        How acceleration limits were discretised (``'interpolation'`` or ``'collocation'``).
    certified : bool
        Whether the greedy TOPP-RA profile is provably optimal on this grid (always true
        without acceleration limits).
    optimality_gap : float
        Bound on ``(T - T*) / T`` with T* the optimum of the discretised problem: 0 when
        certified, the barrier's duality gap when polished, otherwise the bound from the
        reachable sets (see ``gap_tolerance`` of :func:`optimal_timing`).
    newton_steps : int
        Newton steps of the barrier method (0 if it did not run).
    wall_time : float
        Seconds spent in :func:`optimal_timing`.
    """

    success: bool
    status: str
    message: str
    grid: NDArray[np.float64]
    z: NDArray[np.float64]
    tau_ddot: NDArray[np.float64]
    T: float
    time_law: PiecewiseZTimeLaw | None
    active: NDArray[np.str_]
    z_max: NDArray[np.float64]
    z_controllable: NDArray[np.float64]
    unit_inputs: NDArray[np.float64]
    method: str
    scheme: str
    certified: bool
    optimality_gap: float
    newton_steps: int
    wall_time: float

    @property
    def n_cells(self) -> int:
        """Number of grid cells K."""
        return int(self.grid.size - 1)

    def raise_if_failed(self) -> TimingResult:
        """Return ``self`` if it succeeded, else raise :class:`~flatpush.errors.InfeasibleError`."""
        if not self.success:
            raise InfeasibleError(f"timing failed ({self.status}): {self.message}")
        return self


def make_grid(path: FlatPath, n_grid: int, grid: npt.ArrayLike | None) -> NDArray[np.float64]:
    lo, hi = path.domain
    if grid is None:
        return np.linspace(lo, hi, check_int("n_grid", n_grid, 2) + 1)
    g = check_array("grid", grid)
    tol = 1e-9 * max(1.0, hi - lo)
    if g.ndim != 1 or g.size < 3 or np.any(np.diff(g) <= 0):
        raise InvalidInputError(f"grid: expected at least 3 increasing nodes, got shape {g.shape}")
    if abs(g[0] - lo) > tol or abs(g[-1] - hi) > tol:
        raise InvalidInputError(
            f"grid: expected nodes from {lo:.6g} to {hi:.6g} (the path's domain), got "
            f"{g[0]:.6g} to {g[-1]:.6g}"
        )
    g = g.copy()
    g[0], g[-1] = lo, hi
    return g


def _reversal(expr: dict[str, Any], h: NDArray[np.float64]) -> int | None:
    """First cell where the heading jumps by more than its rate explains (a cusp), or None.

    Where zeta' passes through zero the heading ``atan2(-x', y')`` flips by pi while
    ``thetadot_s`` stays bounded: the slider would have to be pulled back (``v_n < 0``).
    """
    theta = np.asarray(expr["theta_s"], dtype=np.float64)
    rate = np.asarray(expr["thetadot_s"], dtype=np.float64)
    jump = np.diff(theta) - 0.5 * h * (rate[:-1] + rate[1:])
    wrapped = np.abs(wrap_angle(jump))
    bad = np.flatnonzero(wrapped > 0.5 * np.pi)
    return int(bad[0]) if bad.size else None


def _active_labels(
    limits: Limits,
    geo: NDArray[np.float64],
    rate_right: NDArray[np.float64],
    rate_left: NDArray[np.float64],
    z: NDArray[np.float64],
    u: NDArray[np.float64],
) -> NDArray[np.str_]:
    """The constraint with the least relative slack at each node (accelerations both sides)."""
    n = z.size
    ratios = [
        z * geo[:, V_P] ** 2 / limits.max_speed**2,
        z * geo[:, OMEGA_P] ** 2 / limits.max_turn_rate**2,
    ]
    names = ["speed", "turn_rate"]
    right = acceleration_ratios(limits, geo[:-1], rate_right[:-1], z[:-1], u)
    left = acceleration_ratios(limits, geo[1:], rate_left[1:], z[1:], u)
    for name in right:
        both = np.zeros((2, n))
        both[0, :-1], both[1, 1:] = right[name], left[name]
        ratios.append(np.maximum(both[0], both[1]))
        names.append(name)
    stacked = np.stack(ratios)
    best = np.argmax(stacked, axis=0)
    labels = np.where(stacked[best, np.arange(n)] >= 1.0 - _ACTIVE_TOL, np.array(names)[best], "none")
    labels[0] = labels[-1] = "rest"
    return labels.astype(np.str_)


def _failure(
    status: str,
    message: str,
    grid: NDArray[np.float64],
    start: float,
    method: str,
    scheme: str,
    unit_inputs: NDArray[np.float64] | None = None,
) -> TimingResult:
    n = grid.size
    return TimingResult(
        success=False,
        status=status,
        message=message,
        grid=grid,
        z=np.zeros(n),
        tau_ddot=np.zeros(n - 1),
        T=math.inf,
        time_law=None,
        active=np.full(n, "none"),
        z_max=np.zeros(n),
        z_controllable=np.zeros(n),
        unit_inputs=np.full((n, 4), np.nan) if unit_inputs is None else unit_inputs,
        method=method,
        scheme=scheme,
        certified=False,
        optimality_gap=math.nan,
        newton_steps=0,
        wall_time=clock.now() - start,
    )


def optimal_timing(
    model: SliderPusher,
    path: FlatPath,
    limits: Limits,
    n_grid: int = 1000,
    grid: npt.ArrayLike | None = None,
    scheme: Scheme = "interpolation",
    polish: bool = False,
    gap_tolerance: float = 0.0,
) -> TimingResult:
    """The time-optimal rest-to-rest timing of a path under the pusher's limits.

    Parameters
    ----------
    model : SliderPusher
    path : FlatPath
        The geometric path zeta(tau); derivatives to order 5 are needed with acceleration
        limits.
    limits : Limits
    n_grid : int
        Number of grid cells K (K + 1 equidistant nodes), >= 2; ignored if ``grid`` is given.
    grid : array_like, shape (K + 1,), optional
        Increasing nodes from ``path.domain[0]`` to ``path.domain[1]``.
    scheme : {'interpolation', 'collocation'}
        Acceleration limits at the start node of each cell only (collocation) or at both ends
        with the cell's ``tau_ddot`` (interpolation, toppra's default, tighter between nodes).
    polish : bool
        With acceleration limits, replace the greedy TOPP-RA profile by the exact optimum of the
        discretised (convex) problem, found by a log-barrier method, wherever the greedy pass is
        not certified optimal. The greedy pass can be suboptimal near points where ``v_p`` or
        ``omega_p`` at unit rate crosses zero; the loss shrinks quickly as the grid is refined. It is applied
        regardless when the greedy pass stalls (z = 0 at an interior node).
    gap_tolerance : float
        With ``polish``, keep the greedy profile where it is provably within this fraction of
        the optimal T: ``T(U)``, with ``U`` the largest state reachable at each node by any
        feasible profile, bounds the optimum from below (``optimality_gap`` reports the bound).

    Returns
    -------
    TimingResult
        ``success=False`` with a status and message if the path cannot be timed (a cusp that
        would need pulling, ``zeta' = 0`` at a node); never None.

    Raises
    ------
    InvalidInputError
        For malformed arguments.

    Examples
    --------
    >>> from flatpush.paths import BSplinePath
    >>> path = BSplinePath.from_waypoints([[0, 0], [0, 1], [1, 2], [2, 2], [3, 3], [3, 4]])
    >>> model = SliderPusher(1.0, 1.0, 0.2)
    >>> fast = optimal_timing(model, path, Limits(2.0, 1.5), n_grid=200)
    >>> slow = optimal_timing(model, path, Limits(2.0, 1.5, 1.0, 2.0), n_grid=200)
    >>> fast.success, slow.success, bool(slow.T > fast.T), float(slow.z[0]), float(slow.z[-1])
    (True, True, True, 0.0, 0.0)
    """
    start = clock.now()
    if not isinstance(limits, Limits):
        raise InvalidInputError(f"limits: expected a Limits, got {type(limits).__name__}")
    if scheme not in ("interpolation", "collocation"):
        raise InvalidInputError(f"scheme: expected 'interpolation' or 'collocation', got {scheme!r}")
    nodes = make_grid(path, n_grid, grid)
    h = np.diff(nodes)
    accel = limits.has_accel_limits
    derivs = path.derivatives(nodes, up_to=5 if accel else 4)
    method = "reachability" if accel else "closed_form"
    bad = speed_problem(derivs)
    if bad is not None:
        return _failure(
            "singular_path",
            f"zeta' = 0 at node {bad} (tau = {nodes[bad]:.6g}): the slider's heading is undefined "
            "there (a stop or a cusp of the path)",
            nodes,
            start,
            method,
            scheme,
        )
    expr = unit_expressions(model, derivs)
    geo = stack_inputs(expr)
    pulling = _pulling(expr, geo, nodes)
    if pulling is not None:
        return _failure("requires_pulling", pulling, nodes, start, method, scheme, geo)
    with np.errstate(divide="ignore"):
        z_max = np.minimum(
            limits.max_speed**2 / geo[:, V_P] ** 2,
            limits.max_turn_rate**2 / geo[:, OMEGA_P] ** 2,
        )
    if accel:
        profile = _accelerated(model, path, limits, nodes, derivs, geo, z_max, scheme, polish, gap_tolerance)
    else:
        profile = _velocity_limited(geo, z_max)
    z = profile.z
    root = np.sqrt(z)
    stall = np.flatnonzero(root[:-1] + root[1:] <= 0.0)
    if stall.size or not np.all(np.isfinite(z)):
        k = int(stall[0]) if stall.size else 0
        return _failure(
            "infeasible",
            f"no motion satisfies the limits on this grid: z = 0 on the cell starting at tau = "
            f"{nodes[k]:.6g}",
            nodes,
            start,
            profile.method,
            scheme,
            geo,
        )
    law = piecewise_z(nodes, z)
    tau_ddot = 0.5 * np.diff(z) / h
    proven = profile.certified or profile.method == "reachability+barrier" or profile.gap <= gap_tolerance
    note = ""
    if not proven:
        k = int(np.flatnonzero(~profile.cells_ok)[0])
        note = (
            f"; the greedy pass is not certified optimal (first at tau = {nodes[k]:.6g}): refine the "
            "grid or pass polish=True"
        )
    return TimingResult(
        success=True,
        status="optimal" if proven else "uncertified",
        message=f"time-optimal timing on {nodes.size} nodes ({profile.how(proven)}): T = {law.T:.6g} s{note}",
        grid=nodes,
        z=z,
        tau_ddot=tau_ddot,
        T=law.T,
        time_law=law,
        active=_active_labels(limits, geo, profile.rate_right, profile.rate_left, z, tau_ddot),
        z_max=z_max,
        z_controllable=profile.z_top,
        unit_inputs=geo,
        method=profile.method,
        scheme=scheme,
        certified=profile.certified,
        optimality_gap=profile.gap,
        newton_steps=profile.steps,
        wall_time=clock.now() - start,
    )


def _pulling(expr: dict[str, Any], geo: NDArray[np.float64], nodes: NDArray[np.float64]) -> str | None:
    """Why following the path needs the pusher to pull (``v_n < 0``), or None."""
    cusp = _reversal(expr, np.diff(nodes))
    if cusp is not None:
        return (
            f"the path reverses direction between tau = {nodes[cusp]:.6g} and {nodes[cusp + 1]:.6g} "
            "(the heading flips by pi): following it needs v_n < 0, a pull the pusher cannot exert"
        )
    v_n = geo[:, INPUT_NAMES.index("v_n")]
    v_n_min = float(np.min(v_n))
    if v_n_min < 0.0:  # cannot happen with v_n = (1 + beta^2 kappa^2) |zeta'| (correction 3)
        k = int(np.argmin(v_n))
        return f"v_n at unit rate is {v_n_min:.3g} < 0 at tau = {nodes[k]:.6g}: the pusher would pull"
    return None


@dataclass(frozen=True, eq=False)
class _Profile:
    """A node-wise profile ``z`` [1/s^2] with what it took: the upper ends of the
    controllable sets, the cells where the greedy pass is certified, the optimality gap,
    the barrier's Newton steps, the method, and the input rates at unit rate from the right
    and from the left of each node."""

    z: NDArray[np.float64]
    z_top: NDArray[np.float64]
    cells_ok: NDArray[np.bool_]
    certified: bool
    gap: float
    steps: int
    method: str
    rate_right: NDArray[np.float64]
    rate_left: NDArray[np.float64]

    def how(self, proven: bool) -> str:
        """How the profile was found, for the result's message."""
        how = {
            "closed_form": "closed form, velocity limits only",
            "reachability": "TOPP-RA reachability",
            "reachability+barrier": f"TOPP-RA and a barrier method, optimal within {self.gap:.1e}",
        }[self.method]
        if proven and self.method == "reachability" and not self.certified:
            how += f", within {self.gap:.1e} of the optimum by the reachable sets"
        return how


def _velocity_limited(geo: NDArray[np.float64], z_max: NDArray[np.float64]) -> _Profile:
    """The profile under velocity limits alone: ``z_max`` inside, rest at both ends."""
    z = z_max.copy()
    z[0] = z[-1] = 0.0
    rates = np.zeros_like(geo)
    return _Profile(z, z.copy(), np.ones(z.size - 1, dtype=bool), True, 0.0, 0, "closed_form", rates, rates)


def _accelerated(
    model: SliderPusher,
    path: FlatPath,
    limits: Limits,
    nodes: NDArray[np.float64],
    derivs: NDArray[np.float64],
    geo: NDArray[np.float64],
    z_max: NDArray[np.float64],
    scheme: Scheme,
    polish: bool,
    gap_tolerance: float,
) -> _Profile:
    """The profile under acceleration limits: TOPP-RA's greedy pass, its optimality gap
    from the reachable sets, and the barrier method where the pass is not certified and
    stalls, or where ``polish`` asks for it and the gap exceeds ``gap_tolerance``."""
    h = np.diff(nodes)
    rate_right = input_rates(model, derivs)
    rate_left = rate_right.copy()
    fifth_left = fifth_from_left(path, nodes)
    scale = float(np.max(np.abs(derivs[5]), initial=0.0))
    jumps = np.flatnonzero(np.any(np.abs(fifth_left - derivs[5]) > 1e-10 * scale, axis=-1))
    if jumps.size:  # the two sides differ only where zeta''''' jumps (B-spline knots)
        left = derivs[:, jumps].copy()
        left[5] = fifth_left[jumps]
        rate_left[jumps] = input_rates(model, left)
    a, b, lim = acceleration_rows(limits, geo, rate_right, rate_left, h, scheme)
    z_top, z, cells_ok, f_rows, g_rows = reachability(a, b, lim, h, z_max)
    certified = bool(np.all(cells_ok))
    gap, steps, method = 0.0, 0, "reachability"
    stalled = bool(np.any(z[1:-1] <= 1e-9 * float(np.max(z))))
    if not certified and not stalled:  # how far from optimal the greedy profile can be
        lower = total_time(h, reachable_bound(f_rows, g_rows, z_top, z, cells_ok))
        gap = 1.0 - lower / total_time(h, z)
    if not certified and (stalled or (polish and not gap <= gap_tolerance)):
        z_exact, gap, steps = barrier(a, b, lim, h, z_max, z)
        method = "reachability+barrier"
        if total_time(h, z_exact) < total_time(h, z):  # else the greedy one is as good
            z = z_exact
    return _Profile(z, z_top, cells_ok, certified, gap, steps, method, rate_right, rate_left)
