"""The two passes of step 2: the reachability pass over the controllable sets (TOPP-RA's
setting, in closed form) and the log-barrier polish of the convex discretised problem,
on the unit-rate inputs of a path and their rates."""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.interpolate import BSpline
from scipy.linalg import solveh_banded

from ..._forward import Dual
from ..._forward import ops as dual_ops
from ..._validate import check_array
from ...errors import InvalidInputError
from ...flatness import INPUT_NAMES, flat_expressions, input_expressions
from ...limits import Limits
from ...model import SliderPusher
from ...paths import BSplinePath, FlatPath
from ...timing import cell_durations

__all__ = ["HOLONOMIC_SIDES", "acceleration_ratios", "unit_rate_inputs"]

Scheme = Literal["interpolation", "collocation"]


V_P = INPUT_NAMES.index("v_p")


OMEGA_P = INPUT_NAMES.index("omega_p")


_ROWS = 4  # acceleration rows per cell: 2 limits x (1 collocation or 2 interpolation nodes)


def speed_problem(derivs: NDArray[np.float64]) -> int | None:
    """Index of the first sample where |zeta'| vanishes (relative 1e-10), or None."""
    speed = np.hypot(derivs[1, :, 0], derivs[1, :, 1])
    bad = np.flatnonzero(speed <= 1e-10 * max(1.0, float(np.max(speed, initial=0.0))))
    return int(bad[0]) if bad.size else None


def unit_expressions(model: SliderPusher, derivs: NDArray[np.float64]) -> dict[str, Any]:
    return flat_expressions([(derivs[k, :, 0], derivs[k, :, 1]) for k in range(5)], model.beta, model.alpha)


def stack_inputs(expr: dict[str, Any]) -> NDArray[np.float64]:
    return np.stack([np.asarray(expr[name], dtype=np.float64) for name in INPUT_NAMES], axis=-1)


def input_rates(model: SliderPusher, derivs: NDArray[np.float64]) -> NDArray[np.float64]:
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


def fifth_from_left(path: FlatPath, tau: NDArray[np.float64]) -> NDArray[np.float64]:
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
        derivs[5] = fifth_from_left(path, t)
    bad = speed_problem(derivs)
    if bad is not None:
        raise InvalidInputError(
            f"path: expected a nonzero speed |dzeta/dtau| > 0 (the heading is undefined where it "
            f"is zero), got 0 at tau = {t[bad]:.6g}"
        )
    return stack_inputs(unit_expressions(model, derivs)), input_rates(model, derivs)


#: A holonomic pusher's acceleration vector is held inside the disk ``|a| <= a_max`` by the
#: regular polygon with this many sides inscribed in it: one row per pair of opposite sides.
HOLONOMIC_SIDES = 16


def _row_columns(
    limits: Limits,
    geo: NDArray[np.float64],
    rate_right: NDArray[np.float64],
    rate_left: NDArray[np.float64],
) -> list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]]:
    """The acceleration limits as rows ``|u g + x g'| <= limit`` at the nodes: ``g`` the
    coefficient of ``u = tau_ddot``, ``g'`` that of ``x = tau_dot^2`` (right and left).

    A unicycle has one row per limited rate, ``d v_p / dt`` and ``d omega_p / dt``. A
    holonomic pusher's acceleration has the tangential part ``u v + x v'`` and the normal
    part ``x v omega`` (``v = v_p,geo``, ``omega = omega_p,geo``); each side of the inscribed
    polygon of :data:`HOLONOMIC_SIDES` bounds its projection on the side's normal ``(cos phi,
    sin phi)`` by the polygon's apothem, so that the vector stays within the limit.
    """
    if limits.is_holonomic:
        if limits.max_accel is None:
            return []
        v, w = geo[:, V_P], geo[:, OMEGA_P]
        normal = v * w
        apothem = limits.max_accel * math.cos(math.pi / HOLONOMIC_SIDES)
        half = HOLONOMIC_SIDES // 2
        out = []
        for j in range(half):
            phi = math.pi * (j + 0.5) / half
            c, sn = math.cos(phi), math.sin(phi)
            out.append(
                (c * v, c * rate_right[:, V_P] + sn * normal, c * rate_left[:, V_P] + sn * normal, apothem)
            )
        return out
    return [
        (geo[:, index], rate_right[:, index], rate_left[:, index], lim)
        for index, lim in ((V_P, limits.max_accel), (OMEGA_P, limits.max_angular_accel))
        if lim is not None
    ]


def acceleration_rows(
    limits: Limits,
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
    for g, dg_r, dg_l, lim in _row_columns(limits, geo, rate_right, rate_left):
        cols.append((g[:-1], dg_r[:-1], lim))
        if scheme == "interpolation":
            cols.append((g[1:] + 2.0 * h * dg_l[1:], dg_l[1:], lim))
    a = np.stack([c[0] for c in cols], axis=1)
    b = np.stack([c[1] for c in cols], axis=1)
    lim_arr = np.broadcast_to(np.array([c[2] for c in cols]), a.shape).copy()
    sign = np.where(a < 0.0, -1.0, 1.0)
    return a * sign, b * sign, lim_arr


def acceleration_ratios(
    limits: Limits,
    geo: NDArray[np.float64],
    rate: NDArray[np.float64],
    z: NDArray[np.float64],
    u: NDArray[np.float64],
) -> dict[str, NDArray[np.float64]]:
    """Each limited acceleration as a share of its limit, by name: ``'accel'`` and
    ``'angular_accel'`` for a unicycle, ``|u g + z g'| / limit`` of ``v_p`` and ``omega_p``;
    ``'accel'`` for a holonomic pusher, the length of its acceleration vector (tangential
    ``u v + z v'``, normal ``z v omega``) over ``max_accel``.

    Parameters
    ----------
    limits : Limits
    geo, rate : ndarray, shape (..., 4)
        Unit-rate inputs and their tau-derivatives (one side).
    z, u : ndarray, broadcastable to ``geo.shape[:-1]``
        ``tau_dot^2`` and ``tau_ddot``.
    """
    if limits.is_holonomic:
        if limits.max_accel is None:
            return {}
        tangential = u * geo[..., V_P] + z * rate[..., V_P]
        normal = z * geo[..., V_P] * geo[..., OMEGA_P]
        return {"accel": np.asarray(np.hypot(tangential, normal) / limits.max_accel)}
    return {
        name: np.abs(u * geo[..., index] + z * rate[..., index]) / lim
        for index, lim, name in (
            (V_P, limits.max_accel, "accel"),
            (OMEGA_P, limits.max_angular_accel, "angular_accel"),
        )
        if lim is not None
    }


def reachability(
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
    f, g : ndarray, shape (K, max(m, 4))
        The rows of ``R_k(x) = min(f x + g)`` (padded to 4 rows), for :func:`reachable_bound`.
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

    x_top = [0.0] * (n_cells + 1)
    x = [0.0] * (n_cells + 1)
    if m <= _ROWS:
        # the passes are sequential: plain float loops over rows padded to _ROWS columns
        pad = ((0, 0), (0, _ROWS - m))
        p = np.pad(p, pad, constant_values=np.inf)
        q = np.pad(q, pad)
        f = np.pad(f, pad)
        g = np.pad(g, pad, constant_values=np.inf)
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
        cur = 0.0  # at rest at the start
        ahead = zip(range(1, n_cells + 1), x_top[1:], *f.T.tolist(), *g.T.tolist(), strict=False)
        for k, nxt, f0, f1, f2, f3, g0, g1, g2, g3 in ahead:
            cur = max(0.0, min(nxt, f0 * cur + g0, f1 * cur + g1, f2 * cur + g2, f3 * cur + g3))
            x[k] = cur
    else:  # the same passes over any number of rows
        top, cur = 0.0, 0.0
        for k, s, pk, qk in zip(
            range(n_cells - 1, -1, -1), static[::-1].tolist(), p[::-1].tolist(), q[::-1].tolist(), strict=True
        ):
            top = min(s, *(pr + qr * top for pr, qr in zip(pk, qk, strict=True)))
            x_top[k] = top
        for k, nxt, fk, gk in zip(range(1, n_cells + 1), x_top[1:], f.tolist(), g.tolist(), strict=True):
            cur = max(0.0, min(nxt, *(fr * cur + gr for fr, gr in zip(fk, gk, strict=True))))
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


def reachable_bound(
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


def total_time(h: NDArray[np.float64], x: NDArray[np.float64]) -> float:
    with np.errstate(divide="ignore"):
        return float(np.sum(cell_durations(h, np.sqrt(x))))


def barrier(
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

    t = 10.0 * m_total / total_time(h, full(x))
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
        total = total_time(h, full(x))
        if m_total / t <= rtol * total:
            return full(x), m_total / (t * total), steps
        t *= 100.0
