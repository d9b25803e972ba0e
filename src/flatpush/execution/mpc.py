"""Receding-horizon control of a planned push: a constrained QP on the next seconds of the plan.

At every solve the controller

1. locates the measured slider on the plan: the nearest point of the path (searched near
   the last one, never going back), whose planned time ``t_0`` starts the horizon. The
   plan is thus re-timed by the slider's progress, not by the clock: a slider that lags
   is not chased by a reference running away from it;
2. linearises eq. (dk) driven by the pusher along the remaining plan over ``N`` steps of
   length ``h`` (CasADi Jacobians with the slider's current beta estimate, exact
   zero-order-hold discretisation), from the measured state
   ``(x_s, y_s, theta_s, c, theta_p)``;
3. solves a dense QP (DAQP, warm-started on the last active set) for the input deviations
   from the plan: Bryson-weighted state errors over the horizon, ten times at its end,
   input deviations and their changes; subject to the pusher's limits (``0 <= v_p``: the
   pusher cannot pull), the bounds on their changes where the scenario has them, the
   contact offset within ``contact_share * a/2`` and the slider within the plan's
   clearance to the obstacles sideways; the state bounds are soft (an exact penalty), so
   every QP is feasible;
4. applies the first input; between solves (every ``solve_every`` control periods, once
   per period by default) it plays the optimised sequence on.

The flat output enters through the reference: by Theorem 2 the states along the path do
not depend on the timing, so the horizon's reference is the plan's states at the
progress-shifted times. :class:`MPCController` also hands its measurements to a
:class:`~flatpush.execution.adaptation.BetaEstimator` and linearises each step of the horizon with
the estimate at its planned contact offset.

When the pusher has left the face (detached and off the face line for two control
periods), the controller replans from the resting slider to the goal with the estimated
beta, drives the pusher around the slider back to the replanned contact offset
(:mod:`flatpush.execution.recovery`) and tracks the new plan from there.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cache
from typing import Any, ClassVar

import casadi
import daqp
import numpy as np
from numpy.typing import NDArray
from scipy.linalg import expm

from .._rk4 import rk4
from .._validate import check_fraction, check_int, check_nonnegative, check_positive
from ..errors import InvalidInputError
from ..model import dk_rates
from ..planning.options import PlannerOptions
from .adaptation import BetaEstimator
from .base import body_coordinates
from .controllers import Controller, Measurement
from .recovery import TransitFollower, plan_transit
from .reference import Reference, wrap_angle

__all__ = ["MPCController", "MPCSettings"]

_ACTIVE = 1  # DAQP's flag of a constraint in the starting working set
_BIG = 1e30
_N_SOFT = 4  # soft bound families: c above, c below, sideways left, right


@dataclass(frozen=True)
class MPCSettings:
    """Settings of :class:`MPCController`.

    Attributes
    ----------
    steps : int
        Steps ``N`` of the horizon.
    horizon : float
        Length of the horizon in slider lengths of planned travel (at the plan's mean
        speed), long enough to reverse the turn rate (and the speed) under their rate
        bounds, at least ``steps`` control periods and at most the plan's duration.
    solve_every : int
        Control periods per solve; between solves the optimised inputs are played.
    position, heading, contact, pusher_heading : float
        Tolerated state errors (Bryson's rule): position in slider lengths, headings [rad],
        contact as a share of a/2.
    input_share : float
        Tolerated input deviations, as a share of the limits.
    smoothness : float
        Weight of input changes relative to input deviations.
    terminal : float
        Factor on the state weights at the horizon's end.
    lead : float
        The horizon starts at most this many slider lengths of planned travel ahead of
        the slider's progress along the path (see :meth:`MPCController._locate`).
    contact_share : float
        ``c`` within ``contact_share`` times the face's ends (``|c| <= contact_share * a/2`` on a
        rectangle) over the horizon (soft).
    penalty : float
        Exact-penalty weight of the soft bounds, per unit of violation in tolerated units.
    lost_gap : float
        A detached pusher farther than this from the face line, in slider lengths (or
        beside the face), has lost the contact.
    end_tolerance : float
        The execution ends once the plan's end is reached and the slider is this close to
        the goal, in slider lengths (or has passed it).
    settle_time : float
        After the plan's end, the execution ends once the slider has come no closer to
        the goal for this long [s].
    max_duration_factor : float
        The execution stops at ``max_duration_factor * T + 1 s`` at the latest.
    """

    steps: int = 15
    horizon: float = 1.5
    solve_every: int = 1
    position: float = 0.01
    heading: float = 0.03
    contact: float = 1.0
    pusher_heading: float = 0.5
    input_share: float = 0.3
    smoothness: float = 0.1
    terminal: float = 10.0
    lead: float = 0.1
    contact_share: float = 0.95
    penalty: float = 1e3
    lost_gap: float = 0.02
    end_tolerance: float = 0.005
    settle_time: float = 0.5
    max_duration_factor: float = 2.0

    def __post_init__(self) -> None:
        check_int("steps", self.steps, 2)
        check_int("solve_every", self.solve_every, 1)
        for name in (
            "horizon",
            "position",
            "heading",
            "contact",
            "pusher_heading",
            "input_share",
            "terminal",
            "lead",
            "penalty",
            "lost_gap",
            "end_tolerance",
            "settle_time",
            "max_duration_factor",
        ):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        object.__setattr__(self, "contact_share", check_fraction("contact_share", self.contact_share))
        object.__setattr__(self, "smoothness", check_nonnegative("smoothness", self.smoothness))


@cache
def _linearisation(alpha: float) -> Any:
    """CasADi function ``(x, u, beta) -> (A, B)`` of eq. (dk) driven by the pusher."""
    x = casadi.SX.sym("x", 5)
    u = casadi.SX.sym("u", 2)
    beta = casadi.SX.sym("beta")
    phi = x[4] - x[2]
    v_t, v_n = -u[0] * casadi.sin(phi), u[0] * casadi.cos(phi)
    rates = dk_rates(x[2], x[3], v_t, v_n, beta, alpha, sin=casadi.sin, cos=casadi.cos)
    f = casadi.vertcat(*rates, u[1])
    return casadi.Function("dk_lin", [x, u, beta], [casadi.jacobian(f, x), casadi.jacobian(f, u)])


def _pusher_driven_rates(x: NDArray[np.float64], u: NDArray[np.float64], beta: Any, alpha: float) -> Any:
    """Eq. (dk) driven by the pusher, ``(x_s, y_s, theta_s, c, theta_p)`` rates, shape (n, 5)."""
    phi = x[:, 4] - x[:, 2]
    rates = dk_rates(x[:, 2], x[:, 3], -u[:, 0] * np.sin(phi), u[:, 0] * np.cos(phi), beta, alpha)
    return np.column_stack([*rates, u[:, 1]])


def _step(x: NDArray[np.float64], u: NDArray[np.float64], beta: Any, alpha: float, h: float) -> Any:
    """States after ``h`` [s] of constant inputs from each row of ``x`` (RK4, 4 substeps)."""
    return rk4(lambda y, _s: _pusher_driven_rates(y, u, beta, alpha), x, h, 4)


def _changes(n: int) -> NDArray[np.float64]:
    """The differences of consecutive inputs ``(v_p, omega_p)`` over ``n`` steps, (2n, 2n)."""
    return np.eye(2 * n) - np.eye(2 * n, k=-2)


@dataclass(frozen=True, eq=False)
class _Horizon:
    """The plan over one horizon: times, reference states and inputs, and its matrices."""

    times: NDArray[np.float64]  # (N + 1,) planned times of the nodes [s]
    x_ref: NDArray[np.float64]  # (N + 1, 5)
    u_ref: NDArray[np.float64]  # (N, 2)
    a_d: NDArray[np.float64]  # (N, 5, 5)
    b_d: NDArray[np.float64]  # (N, 5, 2)
    drift: NDArray[np.float64]  # (N, 5) the model's step from each node under u_ref, less the plan's
    normals: NDArray[np.float64]  # (N + 1, 2) left normals of the path
    clearance: NDArray[np.float64]  # (N + 1,) the plan's clearance [m]


def _prediction(hz: _Horizon, err0: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The errors over the horizon as ``free + G du``: ``e_{k+1} = A_k e_k + B_k du_k + d_k``.

    Returns
    -------
    free : ndarray, shape (N, 5)
        The errors at nodes 1..N without corrections (from ``err0``, with the drift).
    G : ndarray, shape (N, 5, 2N)
        Their sensitivity to the input corrections ``du``.
    """
    n = hz.u_ref.shape[0]
    free = np.empty((n, 5))
    G = np.zeros((n, 5, 2 * n))
    e = err0
    for k in range(n):
        e = hz.a_d[k] @ e + hz.drift[k]
        free[k] = e
        if k > 0:
            G[k] = hz.a_d[k] @ G[k - 1]
        G[k, :, 2 * k : 2 * k + 2] = hz.b_d[k]
    return free, G


@dataclass(eq=False)
class MPCController(Controller):
    """Receding-horizon QP control along the plan, re-timed by progress (see the module notes).

    Parameters
    ----------
    settings : MPCSettings
    adapt : bool
        Estimate beta online (:class:`~flatpush.execution.adaptation.BetaEstimator`) and
        linearise (and replan) with the estimate.
    recover : bool
        When the pusher has left the face, drive it around the resting slider back into
        contact (:mod:`flatpush.execution.recovery`).
    replan : bool
        Before a recovery, replan from the slider's pose to the goal
        (:func:`flatpush.planning.replan.replan`, warm-started from the plan); without
        it (or where it fails) the old plan is taken up where the slider left it.
    replan_time : float
        Wall-clock budget of a replan [s], a safety net far above what a replan takes:
        where it stops one, the run depends on the machine.

    Attributes
    ----------
    solve_times : list of float
        Wall time of every solve [s]: the linearisation, the QP and its set-up.
    beta_history : list of float
        The beta used at every solve [m].
    recoveries : list of dict
        Every recovery: its time, reason, whether it replanned, the replan's wall time
        (reported, not simulated) and the transit's length.

    Examples
    --------
    >>> MPCController().name
    'mpc'
    """

    name: ClassVar[str] = "mpc"
    settings: MPCSettings = field(default_factory=MPCSettings)
    adapt: bool = True
    recover: bool = True
    replan: bool = True
    replan_time: float = 60.0

    def start(self, reference: Reference, dt: float) -> None:
        super().start(reference, dt)
        lo, hi = reference.model.contact_range  # the estimator's bands cover |c| on either side
        self.estimator = BetaEstimator(reference.model.beta, max(-lo, hi), reference.model.length)
        self.solve_times: list[float] = []
        self.beta_history: list[float] = []
        self.failures = 0  # QPs DAQP did not solve (the plan's inputs were applied)
        self.slack = np.zeros(4)  # the soft bounds' violations at the last solve (tolerated units)
        self.recoveries: list[dict[str, Any]] = []
        self.finish_reason = ""
        self._transit: TransitFollower | None = None
        self._pending: Reference | None = None  # the replanned reference, once in contact
        self._detached = 0  # control periods detached beyond the face
        self._given_up = False
        self._time_cap = self.settings.max_duration_factor * reference.T + 1.0
        self._follow(reference)

    def _follow(self, reference: Reference) -> None:
        """Track ``reference`` from its start: the tables and weights of its horizon."""
        self.reference = reference
        ref, s, dt = reference, self.settings, self.dt
        self.sigma = float(ref.tau[0])
        self.progress = 0.0  # planned time at the slider's progress [s]
        self.clock = -dt  # planned time of the horizon's start [s]
        self._best_end, self._best_end_t = math.inf, math.inf  # closest to the goal after the end
        self.plan_u: NDArray[np.float64] = np.zeros((0, 2))
        self.plan_k = 0
        self._warm: NDArray[np.int32] | None = None
        t = np.linspace(0.0, ref.T, max(4001, ref.tau.size))
        tau_t = ref.tau_at_time(t)
        keep = np.concatenate([[True], np.diff(tau_t) > 0.0])
        self._t_of_tau = (tau_t[keep], t[keep])
        mean_speed = max(ref.length / max(ref.T, 1e-9), 1e-9)
        span = s.horizon * ref.model.length / mean_speed
        # under bounds on the input rates, the horizon sees a turn rate (a speed) reversed
        if self.limits.max_angular_accel is not None:
            span = max(span, 2.0 * self.limits.max_turn_rate / self.limits.max_angular_accel)
        if self.limits.max_accel is not None:
            span = max(span, self.limits.max_speed / self.limits.max_accel)
        self.h = float(np.clip(span / s.steps, dt, max(ref.T / s.steps, dt)))
        m, lim, length = ref.model, self.limits, ref.model.length
        tol_x = np.array(
            [
                s.position * length,
                s.position * length,
                s.heading,
                s.contact * m.contact_scale,
                s.pusher_heading,
            ]
        )
        self.q = 1.0 / tol_x**2
        tol_u = s.input_share * np.array([lim.max_speed, lim.max_turn_rate])
        self.r = 1.0 / tol_u**2

    # -- progress along the plan -----------------------------------------------------------
    def _locate(self, pose: NDArray[np.float64]) -> float:
        """The planned time that starts the horizon [s].

        It is the clock, held between the slider's progress (the planned time at its
        nearest point of the path) and ``lead`` slider lengths of planned travel ahead of
        it: a lagging slider is not chased by a reference running away, and a slider that
        stops still sees the plan move on.
        """
        ref = self.reference
        tau, _ = ref.project(pose[:2], self.sigma)
        self.sigma = max(self.sigma, tau)
        tau_k, t_k = self._t_of_tau
        self.progress = max(self.progress, float(np.interp(self.sigma, tau_k, t_k)))
        ahead_arc = float(ref.arc_at(self.sigma)) + self.settings.lead * ref.model.length
        ahead_tau = float(np.interp(ahead_arc, ref.arc, ref.tau))
        ahead = float(np.interp(ahead_tau, tau_k, t_k))
        self.clock = float(np.clip(self.clock + self.dt, self.progress, max(self.progress, ahead)))
        return self.clock

    def finished(self, measurement: Measurement) -> bool:
        ref, s = self.reference, self.settings
        if self._given_up:
            return True
        if measurement.t >= self._time_cap:
            self.finish_reason = "time cap"
            return True
        if self.clock < ref.T - self.dt:
            return False
        goal = ref.states[-1]
        gap = measurement.slider_pose[:2] - goal[:2]
        tangent = np.array([-math.sin(goal[2]), math.cos(goal[2])])
        if float(np.hypot(*gap)) <= s.end_tolerance * ref.model.length:
            self.finish_reason = "at the goal"
            return True
        if float(gap @ tangent) >= 0.0:
            self.finish_reason = "past the goal"
            return True
        # the plan is over and the slider comes no closer: stop where it is
        error = float(np.hypot(*gap))
        if error < self._best_end - 0.1 * s.end_tolerance * ref.model.length:
            self._best_end, self._best_end_t = error, measurement.t
        if measurement.t - self._best_end_t >= s.settle_time:
            self.finish_reason = "settled"
            return True
        return False

    # -- the horizon -----------------------------------------------------------------------
    def _horizon(
        self, t0: float, beta: float | Callable[[NDArray[np.float64]], NDArray[np.float64]]
    ) -> _Horizon:
        """The plan over the horizon from planned time ``t0``, linearised with ``beta``: a
        number, or a function of the contact offset (the estimate), evaluated at each
        step's planned offset."""
        ref, n, h = self.reference, self.settings.steps, self.h
        times = t0 + h * np.arange(n + 1)
        states = ref.states_at_time(np.minimum(times, ref.T))
        x_ref = states[:, [0, 1, 2, 3, 6]]
        # the mean planned inputs over each step (Simpson), zero past the plan's end
        sub = times[:-1, None] + h * np.linspace(0.0, 1.0, 5)[None, :]
        w = np.array([1.0, 4.0, 2.0, 4.0, 1.0]) / 12.0
        inputs = ref.inputs_at_time(np.minimum(sub, ref.T))[..., 2:]
        inputs[sub >= ref.T] = 0.0
        u_ref = np.einsum("j,kjc->kc", w, inputs)
        mid = ref.states_at_time(np.minimum(times[:-1] + 0.5 * h, ref.T))[:, [0, 1, 2, 3, 6]]
        betas = beta(mid[:, 3]) if callable(beta) else np.full(n, beta)
        jac = _linearisation(ref.model.alpha).map(n)
        a_c, b_c = jac(mid.T, u_ref.T, betas[None, :])
        a_c = np.asarray(a_c).reshape(5, n, 5).transpose(1, 0, 2)
        b_c = np.asarray(b_c).reshape(5, n, 2).transpose(1, 0, 2)
        big = np.zeros((n, 7, 7))
        big[:, :5, :5], big[:, :5, 5:] = a_c * h, b_c * h
        phi = expm(big)
        heading = x_ref[:, 2]
        normals = np.column_stack([-np.cos(heading), -np.sin(heading)])
        tau = ref.tau_at_time(np.minimum(times, ref.T))
        clearance = np.interp(tau, ref.tau, ref.clearance)
        # where the estimate differs from the plan's beta, the plan is no trajectory of the
        # model any more: the prediction carries the difference
        drift = _step(x_ref[:-1], u_ref, betas, ref.model.alpha, h) - x_ref[1:]
        return _Horizon(times, x_ref, u_ref, phi[:, :5, :5], phi[:, :5, 5:], drift, normals, clearance)

    # -- the QP ----------------------------------------------------------------------------
    def _solve(self, x0: NDArray[np.float64], hz: _Horizon) -> NDArray[np.float64]:
        """The optimised inputs over the horizon, shape (N, 2)."""
        lim, n = self.limits, self.settings.steps
        err0 = x0 - hz.x_ref[0]
        err0[[2, 4]] = wrap_angle(err0[[2, 4]])
        free, G = _prediction(hz, err0)
        H, f = self._objective(hz, free, G)
        A, upper, lower = self._constraints(hz, free, G)
        sense = np.zeros(upper.size, dtype=np.int32)
        if self._warm is not None and self._warm.size == sense.size:
            sense[:] = self._warm
        for eps in (0.0, 1e-6):  # DAQP's proximal iterations where the active set cycles
            x, _, flag, info = daqp.solve(H, f, A, upper, lower, sense, eps_prox=eps)
            if flag in (1, 2) and np.all(np.isfinite(x)):
                break
            sense[:] = 0
        else:
            self._warm = None
            self.failures += 1
            return np.clip(hz.u_ref, [0.0, -lim.max_turn_rate], [lim.max_speed, lim.max_turn_rate])
        self._warm = np.where(np.asarray(info["lam"]) != 0.0, _ACTIVE, 0).astype(np.int32)
        self.slack = x[2 * n :]
        return hz.u_ref + x[: 2 * n].reshape(n, 2)

    def _objective(
        self, hz: _Horizon, free: NDArray[np.float64], G: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``H, f`` of the QP over ``(du, slacks)``: the weighted errors, the corrections and
        their changes (the first against the last command), and the slacks' exact penalty."""
        s = self.settings
        n, nu = s.steps, 2 * s.steps
        weights = np.tile(self.q, (n, 1))
        weights[-1] *= s.terminal
        Gw = G * weights[:, :, None]
        r = np.tile(self.r, n)
        D = _changes(n)
        prev_dev = np.zeros(nu)
        prev_dev[:2] = self.previous - hz.u_ref[0]
        H = np.zeros((nu + _N_SOFT, nu + _N_SOFT))
        H[:nu, :nu] = np.einsum("kia,kib->ab", Gw, G) + (np.diag(r) + s.smoothness * (D.T * r) @ D)
        H[nu:, nu:] = 1e-6 * np.eye(_N_SOFT)  # the slacks' cost is linear: a little curvature
        f = np.concatenate(
            [
                np.einsum("kia,ki->a", Gw, free) - s.smoothness * (D.T * r) @ prev_dev,
                np.full(_N_SOFT, s.penalty),
            ]
        )
        return H, f

    def _constraints(
        self, hz: _Horizon, free: NDArray[np.float64], G: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """DAQP's ``A, upper, lower``: simple bounds on the inputs (as corrections of the
        plan's) and the slacks; soft rows on the contact offset and the sideways error per
        node, one slack per family; the bounds on the input changes where the scenario
        has them."""
        s, lim, m = self.settings, self.limits, self.reference.model
        n, nu = s.steps, 2 * s.steps
        c_row, c_free = G[:, 3, :], hz.x_ref[1:, 3] + free[:, 3]
        c_lo, c_hi = (s.contact_share * c for c in m.contact_range)  # the face's own ends
        lat_row = np.einsum("kj,kja->ka", hz.normals[1:], G[:, :2, :])
        lat_free = np.einsum("kj,kj->k", hz.normals[1:], free[:, :2])
        room = np.where(np.isfinite(hz.clearance[1:]), np.maximum(hz.clearance[1:], 0.0), _BIG)
        soft = (
            (c_row, c_hi - c_free, 1.0 / (s.contact * m.contact_scale)),
            (-c_row, c_free - c_lo, 1.0 / (s.contact * m.contact_scale)),
            (lat_row, room - lat_free, 1.0 / (s.position * m.length)),
            (-lat_row, room + lat_free, 1.0 / (s.position * m.length)),
        )
        A = np.zeros((n * _N_SOFT, nu + _N_SOFT))
        upper = np.empty(n * _N_SOFT)
        for i, (row, bound, per_unit) in enumerate(soft):
            A[i * n : (i + 1) * n, :nu] = row
            A[i * n : (i + 1) * n, nu + i] = -1.0 / per_unit  # a slack counts in tolerated units
            upper[i * n : (i + 1) * n] = bound
        rows, ups, los = [A], [upper], [np.full(upper.size, -_BIG)]
        D = _changes(n)
        for j, bound in enumerate((lim.max_accel, lim.max_angular_accel)):
            if bound is None:
                continue
            step = np.zeros((n, nu + _N_SOFT))
            step[:, j:nu:2] = D[j::2, j::2]
            delta_ref = np.diff(np.concatenate([[self.previous[j]], hz.u_ref[:, j]]))
            room_k = np.full(n, bound * self.h)
            room_k[0] = bound * self.dt
            rows.append(step)
            ups.append(room_k - delta_ref)
            los.append(-room_k - delta_ref)
        u_lo = np.column_stack([np.zeros(n), np.full(n, -lim.max_turn_rate)]) - hz.u_ref
        u_hi = np.column_stack([np.full(n, lim.max_speed), np.full(n, lim.max_turn_rate)]) - hz.u_ref
        upper_all = np.concatenate([u_hi.ravel(), np.full(_N_SOFT, _BIG), *ups])
        lower_all = np.concatenate([u_lo.ravel(), np.zeros(_N_SOFT), *los])
        return np.vstack(rows), upper_all, lower_all

    # -- the control law -------------------------------------------------------------------
    def command(self, measurement: Measurement) -> NDArray[np.float64]:
        pose, pusher = measurement.slider_pose, measurement.pusher_pose
        q = body_coordinates(pose, pusher[:2])
        m = self.reference.model
        if self._transit is not None:
            if not (measurement.in_contact and self._transit.touching):
                return self._saturate(self._transit.command(pusher, self.dt), allow_reverse=True)
            self._transit = None  # back in contact: on with the replanned push
            self._follow(self._pending or self.reference)
            self._pending = None
            cap = measurement.t + self.settings.max_duration_factor * self.reference.T + 1.0
            self._time_cap = max(self._time_cap, cap)
        gap = -(q[1] + m.alpha)
        off_face = not m.on_face(q[0]) or gap > self.settings.lost_gap * m.length
        self._detached = self._detached + 1 if (not measurement.in_contact and off_face) else 0
        far = not m.on_face(q[0], reach=m.pusher_radius) or gap > 5.0 * self.settings.lost_gap * m.length
        if self.recover and (self._detached >= 2 or (self._detached and far)):
            self._recover(measurement, "contact lost")
            return self._saturate([0.0, 0.0], allow_reverse=True)
        c = float(q[0])
        if self.adapt:
            self.estimator.update(measurement.t, pose, c, measurement.in_contact)
        if self.plan_k % self.settings.solve_every == 0 or self.plan_u.size == 0:
            t_wall = time.perf_counter()
            t0 = self._locate(pose)
            beta = self.estimator.beta_at if self.adapt else self.reference.model.beta
            hz = self._horizon(t0, beta)
            x0 = np.array([pose[0], pose[1], pose[2], c, pusher[2]])
            self.plan_u = self._solve(x0, hz)
            self.plan_k = 0
            self.solve_times.append(time.perf_counter() - t_wall)
            self.beta_history.append(self.estimator.beta if self.adapt else self.reference.model.beta)
        else:
            self._locate(pose)
        node = min(int(self.plan_k * self.dt / self.h + 1e-9), self.plan_u.shape[0] - 1)
        u = self.plan_u[node]
        self.plan_k += 1
        return self._saturate(u)

    # -- recovery --------------------------------------------------------------------------
    def _recover(self, measurement: Measurement, reason: str) -> None:
        """Replan from the resting slider, then drive the pusher around it into contact.

        The replan's wall time is reported, not simulated: the slider rests meanwhile
        (quasi-static), and a run's record does not depend on the machine's speed.
        """
        pose, pusher = measurement.slider_pose, measurement.pusher_pose
        t_wall = time.perf_counter()
        fresh = self._replanned(pose)
        wall = time.perf_counter() - t_wall
        ref = fresh or self.reference
        # back to the new plan's start, or onto the old plan where the slider left it
        target = fresh.states[0] if fresh is not None else ref.states_at(self.sigma)
        heading = float(pose[2] + (target[6] - target[2]))  # the plan's pusher heading, relatively
        transit = plan_transit(ref.model, pose, pusher[:2], float(target[3]), ref.obstacles, heading=heading)
        self.recoveries.append(
            {
                "t": measurement.t,
                "reason": reason,
                "replanned": fresh is not None,
                "replan_wall_time": wall,
                "transit_length": None if transit is None else transit.length,
            }
        )
        self._detached = 0
        if transit is None:
            self.finish_reason = "no transit back to the face"
            self._transit = None
            self._given_up = True
            return
        self._transit = TransitFollower(transit, self.limits)
        self._pending = fresh
        # the way back gets three times what it should take, turns on the spot included
        self._time_cap = max(self._time_cap, measurement.t + 3.0 * self._transit.duration() + 1.0)

    def _replanned(self, pose: NDArray[np.float64]) -> Reference | None:
        """A plan from the slider's pose to the goal (with the estimated beta), or None."""
        plan = self.reference.source
        if not self.replan or plan is None:
            return None
        from ..planning.replan import replan
        from ..scenario import Pose

        scenario = plan.scenario
        if self.adapt and abs(self.estimator.beta / self.reference.model.beta - 1.0) > 0.02:
            spec = replace(scenario.slider, beta=self.estimator.beta)  # its shape and face kept
            scenario = replace(scenario, slider=spec, raw={})
        start = Pose(float(pose[0]), float(pose[1]), float(pose[2]))
        try:
            fresh = replan(
                replace(plan, scenario=scenario),
                start,
                PlannerOptions(time_limit=self.replan_time, face_switching=False),
            )
        except InvalidInputError:  # e.g. the slider already at the goal
            return None
        if not fresh.success:
            return None
        return Reference.from_plan(fresh, self.reference.n_table).retimed(self.reference.time_scale)

    def report(self) -> dict[str, Any]:
        """Solve times [s], QP failures, the beta estimate [m], recoveries, why it ended."""
        return {
            "solve_time": self.solve_time_stats(),
            "qp_failures": self.failures,
            "beta_plan": self.reference.model.beta,
            "beta_estimate": self.estimator.beta,
            "recoveries": self.recoveries,
            "finish": self.finish_reason,
        }

    def solve_time_stats(self) -> dict[str, float]:
        """Median, 95th percentile and maximum of the solve times [s], and their count."""
        t = np.asarray(self.solve_times)
        if t.size == 0:
            return {"solves": 0, "median": math.nan, "p95": math.nan, "max": math.nan}
        return {
            "solves": int(t.size),
            "median": float(np.median(t)),
            "p95": float(np.percentile(t, 95)),
            "max": float(np.max(t)),
        }
