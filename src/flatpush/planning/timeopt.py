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
time (measured: 2 to 25 % on 64 cells, 1e-7 to 3e-5 on 1000) or stop dead (``z = 0`` at an
interior node; toppra stalls the same way). The discretised problem is convex (T is the
reciprocal of a positive concave function, the constraints are linear in z), so
``polish=True`` solves it exactly by a log-barrier method with tridiagonal Newton steps; the
polish runs anyway when the greedy pass stalls.

Constraints hold at the nodes only. Between nodes ``z`` is linear but ``v_p,geo^2`` is not, so
the limits may be exceeded by O(h^2); :func:`check_timing` measures that on a finer grid so a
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
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.interpolate import BSpline
from scipy.linalg import solveh_banded

from .._forward import Dual
from .._forward import ops as dual_ops
from .._validate import check_array, check_int, check_positive
from ..errors import InfeasibleError, InvalidInputError
from ..flatness import INPUT_NAMES, flat_expressions, input_expressions
from ..model import SliderPusher, wrap_angle
from ..paths import BSplinePath, FlatPath
from ..timing import PiecewiseZTimeLaw, cell_durations, piecewise_z

__all__ = [
    "ACTIVE_NAMES",
    "TimingCheck",
    "TimingLimits",
    "TimingResult",
    "check_timing",
    "fastest_timing",
    "graded_ends",
    "graded_grid",
    "hold_between_nodes",
    "limit_ratios",
    "optimal_timing",
    "peak_limit_ratio",
    "unit_rate_inputs",
]

#: Labels of :attr:`TimingResult.active`: the constraint that binds at a node.
ACTIVE_NAMES = ("none", "rest", "speed", "turn_rate", "accel", "angular_accel")

Scheme = Literal["interpolation", "collocation"]

_V_P = INPUT_NAMES.index("v_p")
_OMEGA_P = INPUT_NAMES.index("omega_p")
_ACTIVE_TOL = 1e-7  # relative slack under which a constraint counts as binding
_ROWS = 4  # acceleration rows per cell: 2 limits x (1 collocation or 2 interpolation nodes)


@dataclass(frozen=True)
class TimingLimits:
    """Limits on the pusher's unicycle inputs ``(v_p, omega_p)`` and their time rates.

    Parameters
    ----------
    max_speed : float
        ``|v_p| <= max_speed`` [m/s], > 0.
    max_turn_rate : float
        ``|omega_p| <= max_turn_rate`` [rad/s], > 0.
    max_accel : float, optional
        ``|d v_p / dt| <= max_accel`` [m/s^2], > 0; None for no limit.
    max_angular_accel : float, optional
        ``|d omega_p / dt| <= max_angular_accel`` [rad/s^2], > 0; None for no limit.

    Examples
    --------
    >>> TimingLimits(2.0, 1.5).has_accel_limits
    False
    >>> TimingLimits(2.0, 1.5, max_accel=1.0).has_accel_limits
    True
    """

    max_speed: float
    max_turn_rate: float
    max_accel: float | None = None
    max_angular_accel: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "max_speed", check_positive("max_speed", self.max_speed))
        object.__setattr__(self, "max_turn_rate", check_positive("max_turn_rate", self.max_turn_rate))
        for name in ("max_accel", "max_angular_accel"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, check_positive(name, value))

    @property
    def has_accel_limits(self) -> bool:
        """Whether any acceleration limit is set (then the reachability pass is needed)."""
        return self.max_accel is not None or self.max_angular_accel is not None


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


# ---------------------------------------------------------------------------------------------
# unit-rate inputs and their tau-derivatives


def _speed_problem(derivs: NDArray[np.float64]) -> int | None:
    """Index of the first sample where |zeta'| vanishes (relative 1e-10), or None."""
    speed = np.hypot(derivs[1, :, 0], derivs[1, :, 1])
    bad = np.flatnonzero(speed <= 1e-10 * max(1.0, float(np.max(speed, initial=0.0))))
    return int(bad[0]) if bad.size else None


def _unit_expressions(model: SliderPusher, derivs: NDArray[np.float64]) -> dict[str, Any]:
    return flat_expressions([(derivs[k, :, 0], derivs[k, :, 1]) for k in range(5)], model.beta, model.alpha)


def _stack_inputs(expr: dict[str, Any]) -> NDArray[np.float64]:
    return np.stack([np.asarray(expr[name], dtype=np.float64) for name in INPUT_NAMES], axis=-1)


def _input_rates(model: SliderPusher, derivs: NDArray[np.float64]) -> NDArray[np.float64]:
    """d u_geo / d tau from derivs of shape (6, n, 2), shape (n, 4): the derivative of
    :func:`~flatpush.flatness.input_expressions` along the path, ``sum_k (du / d zeta^(k))
    zeta^(k+1)``, by forward differentiation with that one direction."""
    n = derivs.shape[1]
    if n == 0:
        return np.zeros((0, 4))
    along = [
        (Dual(derivs[k, :, 0], derivs[k + 1, None, :, 0]), Dual(derivs[k, :, 1], derivs[k + 1, None, :, 1]))
        for k in range(5)
    ]
    expr = input_expressions(along, model.beta, model.alpha, dual_ops)
    return np.column_stack([expr[name].d[0] for name in INPUT_NAMES])


def _fifth_left(path: FlatPath, tau: NDArray[np.float64]) -> NDArray[np.float64]:
    """Left limits of zeta''''' at ``tau``, shape (n, 2).

    For a B-spline the right-continuous evaluation is replaced by that of the mirrored spline
    ``g(y) = zeta(-y)``: ``zeta'''''(x-) = -g'''''(-x+)``, exact at knots. Other paths are
    taken to have a continuous fifth derivative.
    """
    if isinstance(path, BSplinePath) and path.degree >= 5:
        spl = path.spline
        mirrored = BSpline(-spl.t[::-1], spl.c[::-1], spl.k, extrapolate=True).derivative(5)
        return -np.asarray(mirrored(-tau), dtype=np.float64)
    return path(tau, 5)


def unit_rate_inputs(
    model: SliderPusher, path: FlatPath, tau: npt.ArrayLike, side: Literal["right", "left"] = "right"
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Inputs at unit rate ``tau_dot = 1`` along a path, and their derivatives in tau.

    ``u_geo`` equals ``states_inputs_along_path(model, path.derivatives(tau), 1.0)[1]``; the
    rates ``du_geo = d u_geo / d tau`` are exact (forward differentiation of
    :func:`~flatpush.flatness.input_expressions`) and use ``zeta'''''``. With them,
    ``d u / dt = tau_ddot u_geo + tau_dot^2 du_geo``.

    Parameters
    ----------
    model : SliderPusher
    path : FlatPath
        Must provide derivatives up to order 5.
    tau : array_like, shape (n,)
        Path coordinates inside ``path.domain``.
    side : {'right', 'left'}
        Which one-sided fifth derivative to use where it jumps (B-spline knots).

    Returns
    -------
    u_geo : ndarray, shape (n, 4)
        ``(v_t, v_n, v_p, omega_p)`` at unit rate [m, m, m, rad per unit tau].
    du_geo : ndarray, shape (n, 4)
        Their derivatives with respect to tau.

    Raises
    ------
    InvalidInputError
        Where ``zeta' = 0`` (the heading is undefined) or ``side`` is unknown.

    Examples
    --------
    >>> from flatpush.paths import TrigonometricPath
    >>> circle = TrigonometricPath(np.array([1.0]), np.array([[1.0, 0.0]]),
    ...                            np.array([[0.0, 1.0]]), np.zeros(2), (0.0, 6.0))
    >>> u, du = unit_rate_inputs(SliderPusher(1.0, 1.0, 0.2), circle, [0.5, 1.0])
    >>> bool(np.allclose(du, 0.0, atol=1e-12))  # a circle at unit rate: constant inputs
    True
    """
    t = check_array("tau", tau).ravel()
    if side not in ("right", "left"):
        raise InvalidInputError(f"side: expected 'right' or 'left', got {side!r}")
    derivs = path.derivatives(t, up_to=5)
    if side == "left":
        derivs[5] = _fifth_left(path, t)
    bad = _speed_problem(derivs)
    if bad is not None:
        raise InvalidInputError(
            f"path: expected a nonzero speed |dzeta/dtau| > 0 (the heading is undefined where it "
            f"is zero), got 0 at tau = {t[bad]:.6g}"
        )
    return _stack_inputs(_unit_expressions(model, derivs)), _input_rates(model, derivs)


# ---------------------------------------------------------------------------------------------
# the reachability passes


def _acceleration_rows(
    limits: TimingLimits,
    geo: NDArray[np.float64],
    rate_right: NDArray[np.float64],
    rate_left: NDArray[np.float64],
    h: NDArray[np.float64],
    scheme: Scheme,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Rows ``|A u + B x| <= L`` of each cell k in ``(u_k, x_k)``, shapes (K, m), A >= 0.

    Collocation: the rate at node k. Interpolation adds the rate at node k + 1 reached with the
    same ``u_k``: ``u g_{k+1} + (x + 2 h u) g'_{k+1}``.
    """
    cols: list[tuple[NDArray[np.float64], NDArray[np.float64], float]] = []
    for index, lim in ((_V_P, limits.max_accel), (_OMEGA_P, limits.max_angular_accel)):
        if lim is None:
            continue
        g, dg_r, dg_l = geo[:, index], rate_right[:, index], rate_left[:, index]
        cols.append((g[:-1], dg_r[:-1], lim))
        if scheme == "interpolation":
            cols.append((g[1:] + 2.0 * h * dg_l[1:], dg_l[1:], lim))
    a = np.stack([c[0] for c in cols], axis=1)
    b = np.stack([c[1] for c in cols], axis=1)
    lim_arr = np.broadcast_to(np.array([c[2] for c in cols]), a.shape).copy()
    sign = np.where(a < 0.0, -1.0, 1.0)
    return a * sign, b * sign, lim_arr


def _reachability(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    lim: NDArray[np.float64],
    h: NDArray[np.float64],
    z_max: NDArray[np.float64],
) -> tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64], NDArray[np.float64]
]:
    """TOPP-RA on the rows ``|a u + b x| <= lim`` (a >= 0): controllable sets and the greedy x.

    Each row is an upper bound ``a u + b x <= lim`` and a lower bound ``-a u - b x <= lim`` on
    u; with ``0 <= x + 2 h u <= X`` (X the top of the next controllable set) a state x is
    controllable iff every lower bound on u is below every upper bound. Each pair gives a
    linear inequality ``coef x <= rhs`` with ``rhs >= 0`` (u = x = 0 is always feasible), so the
    controllable set is ``[0, xmax]`` with ``xmax`` the least ``rhs / coef`` over pairs with
    ``coef > 0``. Only the pairs (row lower bound, next-set upper bound) depend on X.

    The forward pass takes ``x_{k+1} = R_k(x_k)``, the largest next state reachable from
    ``x_k``: a concave, piecewise-linear function. Where ``R_k`` decreases at ``x_k`` (rows with
    ``2 h b > a``, near points where a unit-rate input crosses zero: the dynamic singularities of
    TOPP) a smaller ``x_k`` would reach farther, and the greedy choice may be suboptimal or even
    stall at ``x = 0``. The third output flags the cells where ``R_k`` is nondecreasing at
    ``x_k``; if all are, the greedy profile is optimal.

    Returns
    -------
    x_top : ndarray, shape (K + 1,)
    x : ndarray, shape (K + 1,)
    certified : ndarray of bool, shape (K,)
    f, g : ndarray, shape (K, 4)
        The rows of ``R_k(x) = min(f x + g)`` (padded), for :func:`_reachable_bound`.
    """
    n_cells, m = a.shape
    h2 = 2.0 * h[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        # static: row r lower vs row s upper: (a_r b_s - a_s b_r) x <= a_r lim_s + a_s lim_r
        coef = a[:, :, None] * b[:, None, :] - a[:, None, :] * b[:, :, None]
        rhs = a[:, :, None] * lim[:, None, :] + a[:, None, :] * lim[:, :, None]
        pair = np.where(coef > 0.0, rhs / coef, np.inf).reshape(n_cells, m * m)
        # static: row s upper vs x + 2 h u >= 0: (2 h b_s - a_s) x <= 2 h lim_s
        coef_up = h2 * b - a
        up = np.where(coef_up > 0.0, h2 * lim / coef_up, np.inf)
        static = np.minimum(z_max[:-1], np.minimum(pair.min(axis=1), up.min(axis=1)))
        # dynamic: row r lower vs x + 2 h u <= X: (a_r - 2 h b_r) x <= a_r X + 2 h lim_r
        coef_dn = a - h2 * b
        positive = coef_dn > 0.0
        p = np.where(positive, h2 * lim / coef_dn, np.inf)
        q = np.where(positive, a / coef_dn, 0.0)
        # forward: u <= (lim - b x) / a, so x + 2 h u <= (1 - 2 h b / a) x + 2 h lim / a
        upper = a > 1e-12 * (a + h2 * np.abs(b))
        f = np.where(upper, 1.0 - h2 * b / a, 0.0)
        g = np.where(upper, h2 * lim / a, np.inf)

    # the passes are sequential: plain float loops over rows padded to _ROWS columns
    pad = ((0, 0), (0, _ROWS - m))
    p = np.pad(p, pad, constant_values=np.inf)
    q = np.pad(q, pad)
    f = np.pad(f, pad)
    g = np.pad(g, pad, constant_values=np.inf)
    x_top = [0.0] * (n_cells + 1)
    top = 0.0  # K_K = {0}: at rest at the end
    back = zip(
        range(n_cells - 1, -1, -1),
        static[::-1].tolist(),
        *p[::-1].T.tolist(),
        *q[::-1].T.tolist(),
        strict=False,
    )
    for k, s, p0, p1, p2, p3, q0, q1, q2, q3 in back:
        top = min(s, p0 + q0 * top, p1 + q1 * top, p2 + q2 * top, p3 + q3 * top)
        x_top[k] = top

    x = [0.0] * (n_cells + 1)
    cur = 0.0  # at rest at the start
    ahead = zip(range(1, n_cells + 1), x_top[1:], *f.T.tolist(), *g.T.tolist(), strict=False)
    for k, nxt, f0, f1, f2, f3, g0, g1, g2, g3 in ahead:
        cur = max(0.0, min(nxt, f0 * cur + g0, f1 * cur + g1, f2 * cur + g2, f3 * cur + g3))
        x[k] = cur
    x[-1] = 0.0
    tops, xs = np.array(x_top), np.array(x)
    # certificate: the best next state is nondecreasing in the current one at every step, so
    # by induction the greedy x dominates every feasible x (T decreases in every x_k)
    reach = f * xs[:-1, None] + g
    best = np.minimum(tops[1:], reach.min(axis=1))
    tol = 1e-9 * np.maximum(1.0, best)
    slope = np.where(reach <= (best + tol)[:, None], f, -np.inf).max(axis=1)
    certified = (tops[1:] <= best + tol) | (slope >= 0.0)
    return tops, xs, certified, f, g


def _reachable_bound(
    f: NDArray[np.float64],
    g: NDArray[np.float64],
    tops: NDArray[np.float64],
    x: NDArray[np.float64],
    certified: NDArray[np.bool_],
) -> NDArray[np.float64]:
    """An upper bound on every feasible profile: ``U_{k+1} = max over 0 <= x <= U_k of R_k(x)``.

    ``R_k(x) = min(X_{k+1}, min_r f_r x + g_r)`` is the largest next state reachable from x
    (concave and piecewise linear), so by induction every feasible ``x_k <= U_k``, and T
    decreasing in every ``x_k`` makes ``T(U)`` a lower bound on the optimal T. Where ``R_k``
    is nondecreasing the maximum is at ``U_k`` (the greedy step); elsewhere it is at 0 or at a
    crossing of two rows inside the interval. Up to the first uncertified cell that is the
    greedy profile ``x`` itself, so the pass starts there.
    """
    start = int(np.argmin(certified)) if not np.all(certified) else certified.size
    bound = x[: start + 1].tolist() + [0.0] * (f.shape[0] - start)
    cur = bound[start]
    rows = zip(f[start:].tolist(), g[start:].tolist(), tops[start + 1 :].tolist(), strict=True)
    for k, (fk, gk, nxt) in enumerate(rows, start):
        vals = [fr * cur + gr for fr, gr in zip(fk, gk, strict=True)]
        j = min(range(len(vals)), key=vals.__getitem__)
        best = vals[j]
        if fk[j] < 0.0:  # decreasing at cur: the envelope peaks to the left
            candidates = [0.0]
            for r in range(len(fk)):
                for q in range(r + 1, len(fk)):
                    if fk[r] != fk[q] and math.isfinite(gk[r]) and math.isfinite(gk[q]):
                        cross = (gk[q] - gk[r]) / (fk[r] - fk[q])
                        if 0.0 < cross < cur:
                            candidates.append(cross)
            for xc in candidates:
                best = max(best, min(fr * xc + gr for fr, gr in zip(fk, gk, strict=True)))
        cur = max(0.0, min(nxt, best))
        bound[k + 1] = cur
    return np.array(bound)


def _total_time(h: NDArray[np.float64], x: NDArray[np.float64]) -> float:
    with np.errstate(divide="ignore"):
        return float(np.sum(cell_durations(h, np.sqrt(x))))


def _barrier(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    lim: NDArray[np.float64],
    h: NDArray[np.float64],
    z_max: NDArray[np.float64],
    x_start: NDArray[np.float64],
    rtol: float = 1e-8,
) -> tuple[NDArray[np.float64], float, int]:
    """The exact optimum of the discretised problem by a primal log-barrier method.

    ``T(x) = sum 2 h_k / (sqrt x_k + sqrt x_{k+1})`` is convex (the reciprocal of a positive
    concave function) and the rows ``|a u_k + b x_k| <= lim`` with ``u_k = (x_{k+1} - x_k) /
    (2 h_k)`` are linear in ``(x_k, x_{k+1})``, so the problem is convex with a tridiagonal
    Hessian: each Newton step is one banded solve. It starts strictly inside, from the greedy
    profile shrunk towards a small feasible one.

    Returns
    -------
    x : ndarray, shape (K + 1,)
    gap : float
        The duality-gap bound ``m / t`` relative to T: ``T(x) - T* <~ gap T(x)``.
    steps : int
        Newton steps taken.
    """
    n = h.size - 1
    h2 = 2.0 * h[:, None]
    al = b - a / h2  # coefficient of x_k in row (k, r)
    be = a / h2  # coefficient of x_{k+1}
    al[0] = 0.0  # x_0 = 0
    be[-1] = 0.0  # x_K = 0
    zi = z_max[1:-1]
    load = (
        np.abs(al) * np.concatenate([[0.0], zi])[:, None] + np.abs(be) * np.concatenate([zi, [0.0]])[:, None]
    )
    with np.errstate(divide="ignore"):
        small = min(0.5, 0.5 * float(np.min(np.where(load > 0, lim / load, np.inf))))
    x = 0.9 * np.clip(x_start[1:-1], 0.0, zi) + 0.1 * small * zi
    m_total = 2 * a.size + 2 * n
    zero = np.zeros(1)

    def full(v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.concatenate([zero, v, zero])

    t = 10.0 * m_total / _total_time(h, full(x))
    steps = 0
    while True:
        for _ in range(50):  # centring; stops at the rounding floor of the decrement
            xf = full(x)
            y = al * xf[:-1, None] + be * xf[1:, None]
            root = np.sqrt(xf)
            d = root[:-1] + root[1:]
            inv = np.zeros_like(root)
            inv[1:-1] = 1.0 / root[1:-1]
            w = h / (d * d)
            grad_t = -w * inv[:-1], -w * inv[1:]  # d c_k / d x_k, d c_k / d x_{k+1}
            hess_kk = w * (inv[:-1] ** 2 / d + 0.5 * inv[:-1] ** 3)
            hess_k1 = w * (inv[1:] ** 2 / d + 0.5 * inv[1:] ** 3)
            hess_x = w * inv[:-1] * inv[1:] / d
            up, dn = lim - y, lim + y
            d1 = 1.0 / up - 1.0 / dn
            d2 = 1.0 / up**2 + 1.0 / dn**2
            lo_s, hi_s = x, zi - x
            grad = (
                t * (grad_t[0][1:] + grad_t[1][:-1])
                + (al * d1).sum(axis=1)[1:]
                + (be * d1).sum(axis=1)[:-1]
                - 1.0 / lo_s
                + 1.0 / hi_s
            )
            band = np.empty((2, n))
            band[0, 0] = 0.0
            band[0, 1:] = t * hess_x[1:-1] + (al * be * d2).sum(axis=1)[1:-1]
            band[1] = (
                t * (hess_kk[1:] + hess_k1[:-1])
                + (al * al * d2).sum(axis=1)[1:]
                + (be * be * d2).sum(axis=1)[:-1]
                + 1.0 / lo_s**2
                + 1.0 / hi_s**2
            )
            step = solveh_banded(band, -grad, check_finite=False)
            dec = float(-grad @ step)
            steps += 1
            if dec < 1e-5:
                break
            sf = full(step)
            dy = al * sf[:-1, None] + be * sf[1:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                room = min(
                    float(np.min(np.where(dy > 0, up / dy, np.inf), initial=np.inf)),
                    float(np.min(np.where(dy < 0, -dn / dy, np.inf), initial=np.inf)),
                    float(np.min(np.where(step < 0, -lo_s / step, np.inf), initial=np.inf)),
                    float(np.min(np.where(step > 0, hi_s / step, np.inf), initial=np.inf)),
                )
            lam = min(1.0, 0.99 * room)
            while lam > 1e-12:  # Armijo on a cancellation-free difference of the barrier function
                new = x + lam * step
                root_new = np.sqrt(full(new))
                droot = lam * sf / np.where(root_new + root > 0, root_new + root, 1.0)
                d_time = -np.sum(2.0 * h * (droot[:-1] + droot[1:]) / (d * (root_new[:-1] + root_new[1:])))
                d_log = (
                    np.sum(np.log1p(-lam * dy / up))
                    + np.sum(np.log1p(lam * dy / dn))
                    + np.sum(np.log1p(lam * step / lo_s))
                    + np.sum(np.log1p(-lam * step / hi_s))
                )
                if t * d_time - d_log <= -0.01 * lam * dec:
                    break
                lam *= 0.5
            if lam <= 1e-12:
                break  # no further progress at this precision
            x = new
        total = _total_time(h, full(x))
        if m_total / t <= rtol * total:
            return full(x), m_total / (t * total), steps
        t *= 100.0


# ---------------------------------------------------------------------------------------------
# the public solver


def _make_grid(path: FlatPath, n_grid: int, grid: npt.ArrayLike | None) -> NDArray[np.float64]:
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
    limits: TimingLimits,
    geo: NDArray[np.float64],
    rate_right: NDArray[np.float64],
    rate_left: NDArray[np.float64],
    z: NDArray[np.float64],
    u: NDArray[np.float64],
) -> NDArray[np.str_]:
    """The constraint with the least relative slack at each node (accelerations both sides)."""
    n = z.size
    ratios = [
        z * geo[:, _V_P] ** 2 / limits.max_speed**2,
        z * geo[:, _OMEGA_P] ** 2 / limits.max_turn_rate**2,
    ]
    names = ["speed", "turn_rate"]
    for index, lim, name in (
        (_V_P, limits.max_accel, "accel"),
        (_OMEGA_P, limits.max_angular_accel, "angular_accel"),
    ):
        if lim is None:
            continue
        right = np.zeros(n)
        left = np.zeros(n)
        right[:-1] = np.abs(u * geo[:-1, index] + z[:-1] * rate_right[:-1, index]) / lim
        left[1:] = np.abs(u * geo[1:, index] + z[1:] * rate_left[1:, index]) / lim
        ratios.append(np.maximum(right, left))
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
        wall_time=time.perf_counter() - start,
    )


def optimal_timing(
    model: SliderPusher,
    path: FlatPath,
    limits: TimingLimits,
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
    limits : TimingLimits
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
        ``omega_p`` at unit rate crosses zero; the loss shrinks with the grid (measured: up to
        25 % with 64 cells, about 1e-3 with 256, 1e-5 to 1e-7 with 1000). It is applied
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
    >>> fast = optimal_timing(model, path, TimingLimits(2.0, 1.5), n_grid=200)
    >>> slow = optimal_timing(model, path, TimingLimits(2.0, 1.5, 1.0, 2.0), n_grid=200)
    >>> fast.success, slow.success, bool(slow.T > fast.T), float(slow.z[0]), float(slow.z[-1])
    (True, True, True, 0.0, 0.0)
    """
    start = time.perf_counter()
    if not isinstance(limits, TimingLimits):
        raise InvalidInputError(f"limits: expected a TimingLimits, got {type(limits).__name__}")
    if scheme not in ("interpolation", "collocation"):
        raise InvalidInputError(f"scheme: expected 'interpolation' or 'collocation', got {scheme!r}")
    nodes = _make_grid(path, n_grid, grid)
    h = np.diff(nodes)
    accel = limits.has_accel_limits
    method = "reachability" if accel else "closed_form"
    steps = 0

    derivs = path.derivatives(nodes, up_to=5 if accel else 4)
    bad = _speed_problem(derivs)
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
    expr = _unit_expressions(model, derivs)
    geo = _stack_inputs(expr)
    cusp = _reversal(expr, h)
    if cusp is not None:
        return _failure(
            "requires_pulling",
            f"the path reverses direction between tau = {nodes[cusp]:.6g} and {nodes[cusp + 1]:.6g} "
            "(the heading flips by pi): following it needs v_n < 0, a pull the pusher cannot exert",
            nodes,
            start,
            method,
            scheme,
            geo,
        )
    v_n_min = float(np.min(geo[:, INPUT_NAMES.index("v_n")]))
    if v_n_min < 0.0:  # cannot happen with v_n = (1 + beta^2 kappa^2) |zeta'| (correction 3)
        k = int(np.argmin(geo[:, INPUT_NAMES.index("v_n")]))
        return _failure(
            "requires_pulling",
            f"v_n at unit rate is {v_n_min:.3g} < 0 at tau = {nodes[k]:.6g}: the pusher would pull",
            nodes,
            start,
            method,
            scheme,
            geo,
        )

    with np.errstate(divide="ignore"):
        z_max = np.minimum(
            limits.max_speed**2 / geo[:, _V_P] ** 2,
            limits.max_turn_rate**2 / geo[:, _OMEGA_P] ** 2,
        )
    if accel:
        rate_right = _input_rates(model, derivs)
        rate_left = rate_right.copy()
        fifth_left = _fifth_left(path, nodes)
        scale = float(np.max(np.abs(derivs[5]), initial=0.0))
        jumps = np.flatnonzero(np.any(np.abs(fifth_left - derivs[5]) > 1e-10 * scale, axis=-1))
        if jumps.size:  # the two sides differ only where zeta''''' jumps (B-spline knots)
            left = derivs[:, jumps].copy()
            left[5] = fifth_left[jumps]
            rate_left[jumps] = _input_rates(model, left)
        a, b, lim = _acceleration_rows(limits, geo, rate_right, rate_left, h, scheme)
        z_top, z, cells_ok, f_rows, g_rows = _reachability(a, b, lim, h, z_max)
        certified = bool(np.all(cells_ok))
        gap = 0.0
        stalled = bool(np.any(z[1:-1] <= 1e-9 * float(np.max(z))))
        if not certified and not stalled:  # how far from optimal the greedy profile can be
            lower = _total_time(h, _reachable_bound(f_rows, g_rows, z_top, z, cells_ok))
            gap = 1.0 - lower / _total_time(h, z)
        if not certified and (stalled or (polish and not gap <= gap_tolerance)):
            z_exact, gap, steps = _barrier(a, b, lim, h, z_max, z)
            method = "reachability+barrier"
            if _total_time(h, z_exact) < _total_time(h, z):  # else the greedy one is as good
                z = z_exact
    else:
        rate_right = rate_left = np.zeros_like(geo)
        z = z_max.copy()
        z[0] = z[-1] = 0.0
        z_top = z.copy()
        cells_ok = np.ones(h.size, dtype=bool)
        certified, gap = True, 0.0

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
            method,
            scheme,
            geo,
        )
    law = piecewise_z(nodes, z)
    tau_ddot = 0.5 * np.diff(z) / h
    active = _active_labels(limits, geo, rate_right, rate_left, z, tau_ddot)
    how = {
        "closed_form": "closed form, velocity limits only",
        "reachability": "TOPP-RA reachability",
        "reachability+barrier": f"TOPP-RA and a barrier method, optimal within {gap:.1e}",
    }[method]
    note = ""
    proven = certified or method == "reachability+barrier" or gap <= gap_tolerance
    if proven and method == "reachability" and not certified:
        how += f", within {gap:.1e} of the optimum by the reachable sets"
    if not proven:
        k = int(np.flatnonzero(~cells_ok)[0])
        note = (
            f"; the greedy pass is not certified optimal (first at tau = {nodes[k]:.6g}): refine the "
            "grid or pass polish=True"
        )
    return TimingResult(
        success=True,
        status="optimal" if proven else "uncertified",
        message=f"time-optimal timing on {nodes.size} nodes ({how}): T = {law.T:.6g} s{note}",
        grid=nodes,
        z=z,
        tau_ddot=tau_ddot,
        T=law.T,
        time_law=law,
        active=active,
        z_max=z_max,
        z_controllable=z_top,
        unit_inputs=geo,
        method=method,
        scheme=scheme,
        certified=certified,
        optimality_gap=gap,
        newton_steps=steps,
        wall_time=time.perf_counter() - start,
    )


def limit_ratios(
    model: SliderPusher,
    path: FlatPath,
    limits: TimingLimits,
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
        for col, bound in ((2, limits.max_accel), (3, limits.max_angular_accel)):
            if bound is not None:
                ratio = np.abs(tau_ddot * u[:, col] + zt * du[:, col]) / bound
                ratios.append(np.sqrt(ratio) if stretch else ratio)
    return np.max(ratios, axis=0)


def peak_limit_ratio(
    model: SliderPusher,
    path: FlatPath,
    limits: TimingLimits,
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
    limits: TimingLimits,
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
    limits: TimingLimits,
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
    limits: TimingLimits,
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
    return grid, z, law, law.T / _total_time(np.diff(grid), z)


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
    return graded_ends(_make_grid(path, n_grid, None), halvings)


def graded_ends(nodes: NDArray[np.float64], halvings: int = END_HALVINGS) -> NDArray[np.float64]:
    """Increasing ``nodes`` with nodes added at ``2^-j`` of the first cell from the start and
    of the last cell from the end (j = 1..``halvings``), shape ``(nodes.size + 2 halvings,)``."""
    near = 0.5 ** np.arange(1, halvings + 1)
    first, last = nodes[1] - nodes[0], nodes[-1] - nodes[-2]
    return np.unique(np.concatenate([nodes, nodes[0] + first * near, nodes[-1] - last * near]))


def fastest_timing(
    model: SliderPusher,
    path: FlatPath,
    limits: TimingLimits,
    n_grid: int = 1000,
    max_splits: int = 3,
    tolerance: float = PLANNER_GAP,
) -> tuple[TimingResult, PiecewiseZTimeLaw | None, float]:
    """The optimal timing on ``n_grid`` cells, made to hold between the nodes too
    (:func:`hold_between_nodes`, re-solving with :func:`optimal_timing`).

    The cells are equal, except the first and last, which are halved ``END_HALVINGS``
    times towards the ends (:func:`graded_grid`): the push starts and ends at rest, and
    with z linear in a cell a whole cell at each end would be spent getting up to speed,
    about a percent of T on a thousand cells. The greedy TOPP-RA
    profile is polished only where it is not provably within ``tolerance`` of the
    optimum (``gap_tolerance`` of :func:`optimal_timing`).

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


def check_timing(
    model: SliderPusher,
    path: FlatPath,
    limits: TimingLimits,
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
    limits : TimingLimits
    timing : TimingResult or PiecewiseZTimeLaw
        A successful result of :func:`optimal_timing`, or its time law.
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
    >>> path = BSplinePath.from_waypoints([[0, 0], [0, 1], [1, 2], [2, 2], [3, 3], [3, 4]])
    >>> model, limits = SliderPusher(1.0, 1.0, 0.2), TimingLimits(2.0, 1.5)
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
        derivs[5, ends.ravel()] = _fifth_left(path, flat[ends.ravel()])
    if _speed_problem(derivs) is not None:
        raise InvalidInputError("path: expected a nonzero speed |dzeta/dtau| > 0 along the timing")
    geo = _stack_inputs(_unit_expressions(model, derivs)).reshape(*shape, 4)
    root = np.sqrt(np.maximum(z, 0.0))
    ratios = {
        "speed": root * np.abs(geo[..., _V_P]) / limits.max_speed,
        "turn_rate": root * np.abs(geo[..., _OMEGA_P]) / limits.max_turn_rate,
    }
    if limits.has_accel_limits:
        rates = _input_rates(model, derivs).reshape(*shape, 4)
        u = (0.5 * np.diff(z_nodes) / h)[:, None]
        for index, lim, name in (
            (_V_P, limits.max_accel, "accel"),
            (_OMEGA_P, limits.max_angular_accel, "angular_accel"),
        ):
            if lim is not None:
                ratios[name] = np.abs(u * geo[..., index] + z * rates[..., index]) / lim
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
