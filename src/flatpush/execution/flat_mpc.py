"""Receding-horizon control that re-optimises the flat output's spline over the next seconds.

Neve et al. 2023 (arXiv 2302.11860) control a differentially flat system by optimising, over
a receding horizon, the control points of a B-spline of its flat output. Here the flat output
is the slider's centre zeta (paper section 3). At every solve the controller

1. locates the slider on the plan, as :class:`~flatpush.execution.mpc.MPCController` does:
   its projection ``sigma`` on the path, and the clock that starts the horizon;
2. writes the flat output over the horizon as ``zeta(tau) = zeta_plan(tau) + delta(tau)``,
   with ``delta`` a clamped B-spline of degree 5 in the path coordinate over the horizon's
   span from ``sigma``, whose ``M`` control points are the unknowns. The nodes advance at
   the plan's rate ``tau_dot``: the clock's, or the plan's own at the node where the slider
   lags behind a clock that has run out;
3. linearises the flat map (``theta_s``, ``c``, ``theta_p`` and the unit-rate ``v_p``,
   ``omega_p``, which depend on zeta's first four tau-derivatives) at the plan's path with
   the current beta estimate (CasADi), so that every state and input over the horizon is
   affine in the control points;
4. solves a dense QP (DAQP, warm-started on the last active set): the spline starts at the
   measured state (five equalities: position, heading, contact offset, pusher heading),
   the deviations from the plan's flat output and their states are weighted by Bryson's
   rule (ten times at the horizon's end), as are the input deviations and their changes;
   the contact offset within ``contact_share * a/2``, the corridor of the plan's
   clearance, the pusher's limits and their rates are soft (an exact penalty), so that
   every QP is feasible; the command is saturated on the limits in any case;
5. applies the optimised spline's inputs over the first control period (their mean there).

The spline is written in the path coordinate, not in time, because the flat map is singular
where the slider rests (``zeta dot = 0``, the heading is undefined): along a regular path
every state is a function of the path alone (Theorem 2) and every input is ``tau_dot`` times
its unit-rate value (correction 4 in ``docs/corrections.md``), so the plan's start and end
at rest are no special case.

Progress, recovery and the beta estimate are those of
:class:`~flatpush.execution.mpc.MPCController`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from typing import Any, ClassVar

import casadi
import daqp
import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import BSpline

from .._validate import check_int
from ..flatness import flat_expressions
from ..paths import clamped_uniform_knots
from .mpc import MPCController, MPCSettings
from .reference import wrap_angle

__all__ = ["FlatMPCController"]

_DEGREE = 5
_ACTIVE, _EQUALITY = 1, 5  # DAQP's flags: in the starting working set; an equality
_BIG = 1e30
_N_SOFT = 8  # soft bound families: c above, below; sideways left, right; input rates; limits
_FLAT = ("theta_s", "c", "theta_p", "v_p", "omega_p")


@cache
def _flat_map(alpha: float) -> Any:
    """CasADi function ``(zeta', ..., zeta'''', beta) -> (y, dy/dd)`` of :data:`_FLAT`.

    ``d`` stacks the tau-derivatives of orders 1 to 4, ``(x, y)`` each (8 entries); ``y``
    holds the headings, the contact offset and the unit-rate pusher inputs.
    """
    d = casadi.SX.sym("d", 8)
    beta = casadi.SX.sym("beta")
    pairs = [(0.0, 0.0)] + [(d[2 * j], d[2 * j + 1]) for j in range(4)]
    expr = flat_expressions(pairs, beta, alpha, ops=casadi)
    y = casadi.vertcat(*(expr[k] for k in _FLAT))
    return casadi.Function("flat_map", [d, beta], [y, casadi.jacobian(y, d)])


@dataclass(frozen=True, eq=False)
class _SplineHorizon:
    """The plan over one horizon, with every state and input affine in the control points."""

    rate: NDArray[np.float64]  # (N + 1,) tau_dot at the nodes [1/s]
    position: NDArray[np.float64]  # (N + 1, 2, 2M) position corrections per unknown
    flat: NDArray[np.float64]  # (N + 1, 5) the flat map of the plan's path at the nodes
    flat_gain: NDArray[np.float64]  # (N + 1, 5, 2M) its sensitivity to the unknowns
    inputs: NDArray[np.float64]  # (N + 1, 2) the plan's (v_p, omega_p) at the nodes' rates
    input_gain: NDArray[np.float64]  # (N + 1, 2, 2M) their sensitivity to the unknowns
    zeta: NDArray[np.float64]  # (N + 1, 2) the plan's flat output at the nodes [m]
    target: NDArray[np.float64]  # (N + 1, 2) the plan's flat output at the nodes' times [m]
    normals: NDArray[np.float64]  # (N + 1, 2) left normals of the path
    clearance: NDArray[np.float64]  # (N + 1,) the plan's clearance [m]


def _flat_settings() -> MPCSettings:
    """The defaults of :class:`FlatMPCController`: a looser heading and input deviations,
    and little weight on input changes, as the spline's smoothness already holds them."""
    return MPCSettings(heading=0.1, input_share=1.0, smoothness=0.01)


def _basis(knots: NDArray[np.float64], tau: NDArray[np.float64], n_control: int) -> NDArray[np.float64]:
    """The B-spline basis and its tau-derivatives of orders 0 to 4 at ``tau``, (5, n, M)."""
    spline = BSpline(knots, np.eye(n_control), _DEGREE, extrapolate=False)
    out = [spline(tau)]
    for _ in range(4):
        spline = spline.derivative()
        out.append(spline(tau))
    return np.nan_to_num(np.stack(out))


@dataclass(eq=False)
class FlatMPCController(MPCController):
    """Receding-horizon control on the flat output's B-spline (see the module notes).

    Parameters
    ----------
    settings : MPCSettings
        As for :class:`~flatpush.execution.mpc.MPCController`; ``steps`` nodes over
        ``horizon`` slider lengths of planned travel. The defaults tolerate heading errors
        of 0.1 rad and input deviations of the full limits, with a weight of 0.01 on input
        changes.
    control_points : int
        Control points ``M`` of the correction spline per coordinate (at least 6).
    adapt, recover, replan, replan_time
        As for :class:`~flatpush.execution.mpc.MPCController`.

    Examples
    --------
    >>> FlatMPCController().name
    'flat_mpc'
    """

    name: ClassVar[str] = "flat_mpc"
    settings: MPCSettings = field(default_factory=_flat_settings)
    control_points: int = 9

    def __post_init__(self) -> None:
        check_int("control_points", self.control_points, _DEGREE + 1)

    # -- the horizon -----------------------------------------------------------------------
    def _node_path(self, t0: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Path coordinates and rates ``tau_dot`` of the nodes, from the slider's projection on.

        A node advances at the clock's rate (over the first control period its mean there,
        as the command is held), or at the plan's own rate where it is higher (a slider
        lagging behind a clock that has reached the plan's end), and then fast enough to
        reach the path's end by the horizon's end. The push ends at the path's end: the
        step that reaches it slows to land there, and the rate is 0 after.
        """
        ref, n, h, dt = self.reference, self.settings.steps, self.h, self.dt
        lo, hi = ref.domain
        times = t0 + h * np.arange(n + 1)
        clock_rate = np.where(times < ref.T, np.asarray(ref.time_law.tau_dot(np.minimum(times, ref.T))), 0.0)
        first = ref.tau_at_time(np.array([t0, t0 + dt]))
        clock_rate[0] = (first[1] - first[0]) / dt
        tau = np.empty(n + 1)
        rate = np.zeros(n + 1)
        tau[0] = min(max(self.sigma, lo), hi)
        # once the clock has reached the plan's end, the nodes reach the path's end by the
        # horizon's end at the least: the plan's rate vanishes towards a rest at the goal,
        # which a lagging slider has not reached yet
        floor = (hi - tau[0]) / (n * h) if t0 >= ref.T - dt else 0.0
        rate[0] = min(max(float(clock_rate[0]), float(ref.rate_at(tau[0])), floor), (hi - tau[0]) / dt)
        for k in range(n):
            if k > 0:
                rate[k] = min(max(float(clock_rate[k]), float(ref.rate_at(tau[k])), floor), (hi - tau[k]) / h)
            tau[k + 1] = min(tau[k] + h * rate[k], hi)
        return tau, rate

    def _horizon(  # type: ignore[override]
        self, t0: float, beta: float | Callable[[NDArray[np.float64]], NDArray[np.float64]]
    ) -> _SplineHorizon:
        """The spline horizon from planned time ``t0``, mapped with ``beta``: a number, or
        a function of the contact offset (the estimate) at each node's planned offset."""
        ref, n, m = self.reference, self.settings.steps, self.control_points
        tau, rate = self._node_path(t0)
        # the spline spans the nodes, and at least half a slider length of travel (past the
        # path's end too), so that its derivatives stay in scale
        least = 0.5 * ref.model.length / max(float(ref.path.speed(tau[0])), 1e-12)
        span_end = max(float(tau[-1]), float(tau[0]) + least)
        knots = clamped_uniform_knots(m, _DEGREE, (float(tau[0]), float(span_end)))
        basis = _basis(np.asarray(knots), tau, m)
        derivs = ref.path.derivatives(tau)  # (5, N + 1, 2)
        d = derivs[1:].transpose(0, 2, 1).reshape(8, n + 1)
        betas = beta(ref.states_at(tau)[:, 3]) if callable(beta) else np.full(n + 1, beta)
        flat, gain = _flat_map(ref.model.alpha).map(n + 1)(d, betas[None, :])
        flat = np.asarray(flat).T  # (N + 1, 5)
        gain = np.asarray(gain).reshape(5, n + 1, 8).transpose(1, 0, 2)
        # d (8 entries: orders 1..4, x and y) per unknown (control point i, axis a) -> 2i + a
        per_axis = np.zeros((n + 1, 4, 2, m, 2))
        position = np.zeros((n + 1, 2, m, 2))
        for a in range(2):
            per_axis[:, :, a, :, a] = basis[1:].transpose(1, 0, 2)
            position[:, a, :, a] = basis[0]
        select = per_axis.reshape(n + 1, 8, 2 * m)
        flat_gain = np.einsum("kyd,kdz->kyz", gain, select)
        heading = flat[:, 0]
        normals = np.column_stack([-np.cos(heading), -np.sin(heading)])
        return _SplineHorizon(
            rate=rate,
            position=position.reshape(n + 1, 2, 2 * m),
            flat=flat,
            flat_gain=flat_gain,
            inputs=flat[:, 3:] * rate[:, None],
            input_gain=flat_gain[:, 3:, :] * rate[:, None, None],
            zeta=derivs[0],
            target=ref.states_at_time(np.minimum(t0 + self.h * np.arange(n + 1), ref.T))[:, :2],
            normals=normals,
            clearance=np.interp(tau, ref.tau, ref.clearance),
        )

    # -- the QP ----------------------------------------------------------------------------
    def _solve(self, x0: NDArray[np.float64], hz: _SplineHorizon) -> NDArray[np.float64]:  # type: ignore[override]
        """The optimised inputs ``(v_p, omega_p)`` at the nodes, shape (N, 2)."""
        lim, n, nz = self.limits, self.settings.steps, 2 * self.control_points
        H, f = self._spline_objective(hz)
        A, upper, lower, sense = self._spline_constraints(x0, hz)
        # Jacobi scaling of the control points: their effects differ by orders of magnitude
        # (positions against fourth derivatives), which DAQP's factorisation does not bear
        scale = np.ones(H.shape[0])
        scale[:nz] = 1.0 / np.sqrt(np.maximum(np.diag(H)[:nz], 1e-300))
        H = H * scale[:, None] * scale[None, :] + 1e-10 * np.eye(H.shape[0])
        f, A = f * scale, A * scale[None, :]
        if self._warm is not None and self._warm.size == sense.size:
            sense = np.where(sense == _EQUALITY, _EQUALITY, self._warm).astype(np.int32)
        plain = np.where(sense == _EQUALITY, _EQUALITY, 0).astype(np.int32)
        for eps, start in ((0.0, sense), (1e-6, plain)):  # proximal iterations where it cycles
            z, _, flag, info = daqp.solve(H, f, A, upper, lower, start.copy(), eps_prox=eps)
            if flag in (1, 2) and np.all(np.isfinite(z)):
                break
        else:
            self._warm = None
            self.failures += 1
            return np.clip(hz.inputs[:n], [0.0, -lim.max_turn_rate], [lim.max_speed, lim.max_turn_rate])
        z = z * scale
        lam = np.asarray(info["lam"])
        self._warm = np.where(lam != 0.0, _ACTIVE, 0).astype(np.int32)
        self.slack = z[nz:]
        u = hz.inputs + hz.input_gain @ z[:nz]
        # the command held over the first control period: at the mean rate there (node 0's),
        # the unit-rate inputs half-way, which vary linearly from node to node
        u[0] += (u[1] / max(hz.rate[1], 1e-12) * hz.rate[0] - u[0]) * min(self.dt / (2.0 * self.h), 0.5)
        return u[:n]

    def _input_changes(self, hz: _SplineHorizon) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The input changes ``u_0 - previous, u_1 - u_0, ...`` over the horizon as
        ``base + rows z``: ``rows`` (N, 2, 2M), ``base`` (N, 2)."""
        n, nz = self.settings.steps, 2 * self.control_points
        rows = hz.input_gain[:n] - np.concatenate([np.zeros((1, 2, nz)), hz.input_gain[: n - 1]])
        base = hz.inputs[:n] - np.concatenate([self.previous[None, :], hz.inputs[: n - 1]])
        return rows, base

    def _spline_objective(self, hz: _SplineHorizon) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``H, f`` over ``(z, slacks)``: the weighted state deviations at nodes 1..N, the
        input deviations and their changes (the first against the last command)."""
        s, n, nz = self.settings, self.settings.steps, 2 * self.control_points
        # state deviations: position (2), heading, contact offset, pusher heading
        rows = np.concatenate([hz.position[1:], hz.flat_gain[1:, [0, 1, 2], :]], axis=1)  # (N, 5, nz)
        weights = np.tile(self.q, (n, 1))
        weights[-1] *= s.terminal
        H = np.zeros((nz + _N_SOFT, nz + _N_SOFT))
        H[:nz, :nz] = np.einsum("kia,ki,kib->ab", rows, weights, rows)
        du = hz.input_gain[:n]  # input deviations
        H[:nz, :nz] += np.einsum("kia,i,kib->ab", du, self.r, du)
        change_rows, change_base = self._input_changes(hz)
        H[:nz, :nz] += s.smoothness * np.einsum("kia,i,kib->ab", change_rows, self.r, change_rows)
        H[nz:, nz:] = 1e-6 * np.eye(_N_SOFT)
        # the nodes' positions lag (or lead) the plan at their times by ``offset``
        offset = np.zeros((n, 5))
        offset[:, :2] = hz.zeta[1:] - hz.target[1:]
        f = np.concatenate(
            [
                np.einsum("kia,ki,ki->a", rows, weights, offset)
                + s.smoothness * np.einsum("kia,i,ki->a", change_rows, self.r, change_base),
                np.full(_N_SOFT, s.penalty),
            ]
        )
        return H, f

    def _spline_constraints(
        self, x0: NDArray[np.float64], hz: _SplineHorizon
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int32]]:
        """DAQP's ``A, upper, lower, sense``: the measured start (equalities); soft rows on
        the contact offset, the corridor, the limits where the pusher moves and the rates."""
        s, lim, m = self.settings, self.limits, self.reference.model
        n, nz = s.steps, 2 * self.control_points
        width = nz + _N_SOFT
        # the spline starts at the measured state
        start = np.zeros((5, width))
        start[:, :nz] = np.concatenate([hz.position[0], hz.flat_gain[0, [0, 1, 2], :]])
        gap = np.concatenate(
            [
                x0[:2] - hz.zeta[0],
                [wrap_angle(x0[2] - hz.flat[0, 0]), x0[3] - hz.flat[0, 1], wrap_angle(x0[4] - hz.flat[0, 2])],
            ]
        )
        blocks = [(start, gap, gap, _EQUALITY)]
        du, base = hz.input_gain, hz.inputs

        def soft(family: int, rows: NDArray[np.float64], bound: NDArray[np.float64], tol: float) -> None:
            """``rows z <= bound + tol * slack[family]``."""
            full = np.zeros((rows.shape[0], width))
            full[:, :nz] = rows
            full[:, nz + family] = -tol  # a slack counts in tolerated units
            blocks.append((full, bound, np.full(rows.shape[0], -_BIG), 0))

        # soft: the contact offset within the face, the slider within the corridor
        c_lo, c_hi = (s.contact_share * c for c in m.contact_range)  # the face's own ends
        c_rows, c_base = hz.flat_gain[1:, 1, :], hz.flat[1:, 1]
        lat_rows = np.einsum("kj,kja->ka", hz.normals[1:], hz.position[1:])  # off the plan's path
        room = np.where(np.isfinite(hz.clearance[1:]), np.maximum(hz.clearance[1:], 0.0), _BIG)
        tol_c, tol_p = s.contact * m.contact_scale, s.position * m.length
        soft(0, c_rows, c_hi - c_base, tol_c)
        soft(1, -c_rows, c_base - c_lo, tol_c)
        soft(2, lat_rows, room, tol_p)
        soft(3, -lat_rows, room, tol_p)
        # soft too, so that every QP is feasible (the command is saturated in any case): the
        # pusher's limits where it moves, and the input rates
        moving = np.flatnonzero(hz.rate[:n] > 0.0)
        soft(6, du[moving, 0], lim.max_speed - base[moving, 0], s.input_share * lim.max_speed)
        soft(6, -du[moving, 0], base[moving, 0], s.input_share * lim.max_speed)
        soft(7, du[moving, 1], lim.max_turn_rate - base[moving, 1], s.input_share * lim.max_turn_rate)
        soft(7, -du[moving, 1], lim.max_turn_rate + base[moving, 1], s.input_share * lim.max_turn_rate)
        change_rows, change_base = self._input_changes(hz)
        for j, bound in enumerate((lim.max_accel, lim.max_angular_accel)):
            if bound is None:
                continue
            step = np.full(n, bound * self.h)
            step[0] = bound * self.dt
            soft(4 + j, change_rows[:, j], step - change_base[:, j], bound * self.h)
            soft(4 + j, -change_rows[:, j], step + change_base[:, j], bound * self.h)
        A = np.vstack([b[0] for b in blocks])
        upper = np.concatenate([np.full(nz, _BIG), np.full(_N_SOFT, _BIG), *(b[1] for b in blocks)])
        lower = np.concatenate([np.full(nz, -_BIG), np.zeros(_N_SOFT), *(b[2] for b in blocks)])
        sense = np.concatenate(
            [np.zeros(width, dtype=np.int32), *(np.full(b[0].shape[0], b[3], dtype=np.int32) for b in blocks)]
        )
        return A, upper, lower, sense
