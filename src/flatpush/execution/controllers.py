"""Controllers that drive the pusher along a planned push: open loop, TV-LQR, flatness, hybrid.

Every controller sees a :class:`Measurement` (the measured slider pose, the pusher's pose
from odometry, whether the pusher touches the slider) at the control rate and returns the
pusher's unicycle command ``(v_p, omega_p)``, already within the scenario's limits
(:class:`~flatpush.limits.Limits`): ``0 <= v_p <= max_speed`` while pushing (the pusher cannot pull),
``|omega_p| <= max_turn_rate`` and, where the scenario bounds them, the changes of both
over one control period.

* :class:`OpenLoop` replays the plan: the mean of the planned inputs over each control
  period (held constant, so the pusher's heading change per period is exact).
* :class:`TVLQRController` (``'tvlqr'``) is time-varying LQR on eq. (dk) driven by the
  pusher, linearised along the plan at the control instants (CasADi Jacobians of
  :func:`flatpush.model.dk_rates`, exact zero-order-hold discretisation, backward discrete
  Riccati recursion, Bryson weights). It tracks the plan in time and clips its commands.
* :class:`FlatnessController` (``'flatness'``) tracks the flat output ``zeta = (x_s, y_s)``
  as a path-following cascade and re-times the plan online. In eq. (dk) the slider moves
  along its body y-axis at speed ``u = v_n beta^2 / (beta^2 + c^2)`` with curvature
  ``c / beta^2``: a unicycle steered by the contact offset. The cascade is (1) the slider's
  nearest point on the path, the lateral error ``d`` and heading error ``e_theta``; (2) a
  path-following law for the curvature, hence ``c_des = beta^2 kappa_des`` (clipped inside
  the face); (3) ``cdot = v_t - alpha thetadot`` gives ``v_t`` for ``c -> c_des``, and
  ``v_n`` gives the slider speed; (4) ``(v_t, v_n)`` fixes the pusher's heading relative to
  the slider, ``phi = atan2(-v_t, v_n)``, and ``v_p = |(v_t, v_n)|``; ``omega_p`` turns the
  pusher to that heading. All gains are per metre of slider travel, so every command is
  proportional to the slider speed ``u``: where a command would exceed a limit, ``u`` is
  lowered until it does not, and the plan's clock runs slower by the same factor (the time
  law re-timed online: it keeps the path and costs only time).
* :class:`HybridController` (``'hybrid'``) runs TV-LQR and hands over, once,
  to the flatness controller when the time-indexed tracking breaks down.

Why the hybrid: TV-LQR is the most accurate and keeps the planned time, but it has no
contact bound and no re-timing, so where the slider turns worse than planned and the plan
hugs a limit it can lose the slider. The flatness controller keeps the path there, but its
continuous-time cascade needs a bounded travel per control period, which costs time on fast
plans and some accuracy elsewhere. The hybrid keeps both strengths: TV-LQR's accuracy and
time while tracking holds, the path follower's robustness once it breaks down. Plans that
a slider turning much worse than modelled cannot follow at all (curvature beyond
``a / (2 beta^2)``) defeat every controller. ``bench/execution_study.py`` compares them
under noise and mismatched pressure distributions.

Select one by name with :func:`flatpush.execution.registry.make_controller`; the default,
the receding-horizon controller, is in :mod:`flatpush.execution.mpc`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import cache
from typing import Any, ClassVar

import casadi
import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.linalg import expm

from .._validate import check_fraction, check_nonnegative, check_positive
from ..model import dk_rates
from .base import body_coordinates
from .reference import Reference, wrap_angle

__all__ = [
    "Controller",
    "FlatnessController",
    "FlatnessGains",
    "HybridController",
    "LQRWeights",
    "Measurement",
    "OpenLoop",
    "TVLQRController",
]

_TOL = 1e-9


@dataclass(frozen=True)
class Measurement:
    """What a controller sees at one control instant.

    Attributes
    ----------
    t : float
        Time since the start of the execution [s].
    slider_pose : ndarray, shape (3,)
        Measured ``(x_s, y_s, theta_s)`` (possibly noisy).
    pusher_pose : ndarray, shape (3,)
        ``(x_p, y_p, theta_p)`` of the pusher (odometry).
    in_contact : bool
        Whether the pusher touches the pushed face.
    """

    t: float
    slider_pose: NDArray[np.float64]
    pusher_pose: NDArray[np.float64]
    in_contact: bool = True


class Controller(ABC):
    """A feedback (or feedforward) law for the pusher.

    :meth:`start` is called once per execution, then :meth:`command` once per control
    period until :meth:`finished`.
    """

    name: ClassVar[str]

    def start(self, reference: Reference, dt: float) -> None:
        """Prepare to execute ``reference`` with control period ``dt`` [s]."""
        self.reference = reference
        self.dt = check_positive("dt", dt)
        self.limits = reference.limits
        self.previous = np.zeros(2)

    @abstractmethod
    def command(self, measurement: Measurement) -> NDArray[np.float64]:
        """The command ``(v_p, omega_p)``, within the limits, shape (2,)."""

    def finished(self, measurement: Measurement) -> bool:
        """Whether the execution is over (by default: the planned duration has passed)."""
        return measurement.t >= self.reference.T - 1e-9

    def report(self) -> dict[str, Any]:
        """What the controller has to say about its run (solve times, say), for execution.json."""
        return {}

    def _saturate(self, u: npt.ArrayLike, allow_reverse: bool = False) -> NDArray[np.float64]:
        out = self.limits.saturate(u, self.previous, self.dt, allow_reverse)
        self.previous = out
        return out


class OpenLoop(Controller):
    """Replay the plan: the mean planned ``(v_p, omega_p)`` over each control period."""

    name = "open_loop"

    def command(self, measurement: Measurement) -> NDArray[np.float64]:
        t = measurement.t
        return self._saturate(self.reference.mean_inputs(t, t + self.dt))


@dataclass(frozen=True)
class FlatnessGains:
    """Gains of :class:`FlatnessController`, per metre of slider travel unless stated.

    Attributes
    ----------
    lateral : float
        ``k_d`` [1/m]: the desired heading error is ``-atan(k_d d)``.
    heading : float
        ``k_theta`` [1/m]: rate of the heading error's decay.
    contact : float
        ``k_c`` [1/m]: rate of ``c -> c_des``.
    pusher_heading : float
        ``k_phi`` [1/m]: rate at which the pusher turns to its desired relative heading.
    along : float
        ``k_s`` [1/s]: speed correction per metre of along-track lag.
    step_fraction : float
        Largest fraction of an error that one control period may correct (caps the
        product of a gain and the travel per period, which keeps the sampled loop stable).
    contact_margin : float
        ``|c_des| <= contact_margin * a / 2``.
    phase_scale : float
        Typical pusher-heading correction [rad]: under a bound ``alpha_max`` on the pusher's
        angular acceleration the contact loop's rate is held below
        ``sqrt(alpha_max / phase_scale)`` [1/s] (the heading and lateral gains in proportion).
    end_tolerance : float
        The execution ends when the clock has run out and the slider is within this
        distance of the path's end [m].
    max_travel : float or None
        Largest slider travel per control period, in slider lengths (None: no bound). The
        cascade is designed in continuous time; beyond about 0.15 slider lengths per period
        its sampled loops need gains too low to hold the path, so a fast plan is run slower
        instead.
    """

    lateral: float = 1.0
    heading: float = 3.0
    contact: float = 8.0
    pusher_heading: float = 16.0
    along: float = 2.0
    step_fraction: float = 0.7
    contact_margin: float = 0.85
    phase_scale: float = 0.2
    end_tolerance: float = 1e-3
    max_travel: float | None = 0.15

    def __post_init__(self) -> None:
        for name in (
            "lateral",
            "heading",
            "contact",
            "pusher_heading",
            "along",
            "phase_scale",
            "end_tolerance",
        ):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        for name in ("step_fraction", "contact_margin"):
            object.__setattr__(self, name, check_fraction(name, getattr(self, name)))


def _largest_speed(
    u_max: float, turn: float, error: float, gain: float, cap: float, w_lo: float, w_hi: float
) -> float:
    """The largest slider speed ``u <= u_max`` with ``w_lo <= omega(u) <= w_hi``, where
    ``omega(u) = u turn + min(gain u, cap) error``, on the interval of feasible speeds from 0
    (``w_lo <= 0 <= w_hi``).
    """
    if not w_lo <= 0.0 <= w_hi:
        return u_max

    def reach(slope: float, offset: float) -> float:  # largest u >= 0 with offset + slope u in range
        if slope > 0.0:
            return (w_hi - offset) / slope
        if slope < 0.0:
            return (w_lo - offset) / slope
        return math.inf

    knee = cap / gain  # beyond this speed the heading correction stops growing with u
    first = reach(turn + gain * error, 0.0)
    if first < knee:
        return max(0.0, min(u_max, first))
    return max(0.0, min(u_max, reach(turn, cap * error)))


@dataclass(eq=False)
class FlatnessController(Controller):
    """Flat-output path following with the time law re-timed online (see the module notes).

    Parameters
    ----------
    gains : FlatnessGains
    max_duration_factor : float
        The execution stops at ``max_duration_factor * T + 1 s`` at the latest.

    Examples
    --------
    >>> ctrl = FlatnessController()
    >>> ctrl.name, ctrl.gains.heading
    ('flatness', 3.0)
    """

    name: ClassVar[str] = "flatness"
    gains: FlatnessGains = field(default_factory=FlatnessGains)
    max_duration_factor: float = 2.0

    def start(self, reference: Reference, dt: float) -> None:
        super().start(reference, dt)
        self.clock = 0.0  # the plan's re-timed time [s]
        self.sigma = 0.0  # the slider's path coordinate (nearest point)
        self.clock_rates: list[float] = []
        # the plan's largest slider deceleration sets how fast a lag may be made up
        t = np.linspace(0.0, reference.T, 2001)
        tau = reference.tau_at_time(t)
        u = reference.rate_at(tau) * reference._interp(tau, reference.speed)
        self.max_decel = max(float(np.max(np.abs(np.gradient(u, t)))), 1e-6)
        alpha_max = self.limits.max_angular_accel
        self.bandwidth = math.inf if alpha_max is None else math.sqrt(alpha_max / self.gains.phase_scale)

    def finished(self, measurement: Measurement) -> bool:
        ref = self.reference
        if measurement.t >= self.max_duration_factor * ref.T + 1.0:
            return True
        if self.clock < ref.T - 1e-9:
            return False
        tau, _ = ref.project(measurement.slider_pose[:2], self.sigma)
        return bool(ref.length - float(ref.arc_at(tau)) <= self.gains.end_tolerance)

    def command(self, measurement: Measurement) -> NDArray[np.float64]:
        ref, g, m, dt = self.reference, self.gains, self.reference.model, self.dt
        pose, pusher = measurement.slider_pose, measurement.pusher_pose
        q = body_coordinates(pose, pusher[:2])
        if not measurement.in_contact and (
            not m.on_face(q[0]) or -(q[1] + m.alpha) > 0.05 * m.length
        ):  # a small gap closes under the pushing law itself
            self.clock_rates.append(0.0)
            return self._recover(measurement)
        b2 = m.beta**2
        c = float(np.clip(q[0], *m.contact_range))
        phi = float(wrap_angle(pusher[2] - pose[2]))
        # (1) where the slider is along the path, and its errors
        self.sigma, _ = ref.project(pose[:2], self.sigma)
        r = ref.states_at(self.sigma)
        kappa_r = float(ref.curvature_at(self.sigma))
        ds_dtau = max(float(ref._interp(self.sigma, ref.speed)), 1e-12)
        left = np.array([-math.cos(r[2]), -math.sin(r[2])])
        d = float((pose[:2] - r[:2]) @ left)
        e_th = float(wrap_angle(pose[2] - r[2]))
        # speed from the re-timed clock: the plan's mean speed over the next period plus a
        # correction of the along-track lag
        s_me = float(ref.arc_at(self.sigma))
        s_clk = float(ref.arc_at(ref.tau_at_time(self.clock)))
        s_next = float(ref.arc_at(ref.tau_at_time(self.clock + dt)))
        u_ff = (s_next - s_clk) / dt
        lag = s_clk - s_me
        along = min(g.along, g.step_fraction / dt)
        # proportional near the clock, along a braking curve (the plan's deceleration) further
        catch_up = min(along * abs(lag), math.sqrt(self.max_decel * abs(lag)))
        if self.clock >= ref.T - 1e-9:  # the plan is over: reach its end in finite time
            catch_up = min(math.sqrt(self.max_decel * abs(lag)), g.step_fraction * abs(lag) / dt)
        u_des = max(0.0, u_ff + math.copysign(catch_up, lag))
        if g.max_travel is not None:  # the slider moves at most this far per control period
            u_des = min(u_des, g.max_travel * m.length / dt)
        # Under a bound on the pusher's angular acceleration the pusher-heading loop is slow
        # (about sqrt(alpha_max / phi_0) per second): the outer loops, in ratio, stay slower.
        # The sampled contact loop needs k_c u dt < 1 as well (step_fraction).
        scale = 1.0
        if u_des > 0.0:
            scale = min(1.0, self.bandwidth / (g.contact * u_des), g.step_fraction / (g.contact * u_des * dt))
        k_lat, k_head, k_c = g.lateral * scale, g.heading * scale, g.contact * scale
        # (2) curvature and contact offset; per unit slider speed from here on
        psi = -math.atan(k_lat * d)
        kappa_des = (
            kappa_r * math.cos(e_th) / max(1.0 - kappa_r * d, 0.2)
            - k_lat * math.cos(psi) ** 2 * math.sin(e_th)
            - k_head * (e_th - psi)
        )
        c_lo, c_hi = (g.contact_margin * end for end in m.contact_range)
        c_des = float(np.clip(b2 * kappa_des, c_lo, c_hi))
        # (3) v_t from cdot = v_t - alpha thetadot, v_n from the speed
        dkappa_ds = float(ref._interp(self.sigma, ref.curvature_slope)) / ds_dtau
        c_rate = b2 * dkappa_ds + k_c * (c_des - c)  # dc/ds
        v_t = c_rate + m.alpha * c / b2
        v_n = (b2 + c * c) / b2
        # (4) pusher heading relative to the slider, and the turn rate to reach it
        phi_des = math.atan2(-v_t, v_n)
        v_p = math.hypot(v_t, v_n)
        unit = ref.unit_inputs_at(self.sigma)
        phi_rate_ff = float(unit[3]) / ds_dtau - kappa_r  # d phi_ref / ds
        turn = c / b2 + phi_rate_ff
        phase_err = float(wrap_angle(phi_des - phi))
        # Retiming: every term is proportional to u, except the pusher-heading correction,
        # whose per-period gain is capped for the sampled loop's sake.
        lim, prev = self.limits, self.previous
        cap = g.step_fraction / dt
        if lim.max_angular_accel is not None and abs(phase_err) > 1e-12:
            # braking curve: a correction the turn-rate change bound can stop without overshoot
            cap = min(cap, math.sqrt(lim.max_angular_accel * abs(phase_err)) / abs(phase_err))
        u_max = lim.max_speed / v_p
        if lim.max_accel is not None:
            u_max = min(u_max, (prev[0] + lim.max_accel * dt) / v_p)
        w_lo, w_hi = -lim.max_turn_rate, lim.max_turn_rate
        if lim.max_angular_accel is not None:
            w_lo = max(w_lo, prev[1] - lim.max_angular_accel * dt)
            w_hi = min(w_hi, prev[1] + lim.max_angular_accel * dt)
            if not w_lo <= 0.0 <= w_hi:  # the change bound excludes 0: fit the turn rate alone
                w_lo, w_hi = -lim.max_turn_rate, lim.max_turn_rate
        u = min(u_des, _largest_speed(u_max, turn, phase_err, g.pusher_heading, cap, w_lo, w_hi))
        k_phi = min(g.pusher_heading * u, cap)
        cmd = self._saturate([u * v_p, u * turn + k_phi * phase_err])
        u_cmd = cmd[0] / v_p
        rate = 1.0 if u_ff <= 1e-9 else float(np.clip(u_cmd / u_ff, 0.0, 1.0))
        self.clock = min(self.clock + rate * dt, ref.T)
        self.clock_rates.append(rate)
        return cmd

    def _recover(self, measurement: Measurement) -> NDArray[np.float64]:
        """Drive a detached pusher back to the face (the slider is at rest meanwhile)."""
        m, g = self.reference.model, self.gains
        pose, pusher = measurement.slider_pose, measurement.pusher_pose
        q = body_coordinates(pose, pusher[:2])
        lo, hi = m.contact_range
        target_b = np.array([np.clip(q[0], 0.5 * lo, 0.5 * hi), -m.alpha + 1e-3])
        ct, st = math.cos(pose[2]), math.sin(pose[2])
        target = pose[:2] + np.array(
            [ct * target_b[0] - st * target_b[1], st * target_b[0] + ct * target_b[1]]
        )
        gap = target - pusher[:2]
        dist = float(np.hypot(*gap))
        bearing = math.atan2(-gap[0], gap[1])
        err = float(wrap_angle(bearing - pusher[2]))
        sign = 1.0
        if abs(err) > 0.5 * math.pi:  # back up rather than turn around
            err, sign = float(wrap_angle(err - math.pi)), -1.0
        speed = min(0.2 * self.limits.max_speed, 2.0 * dist + 0.02) * math.cos(err)
        omega = min(4.0, g.step_fraction / self.dt) * err
        if dist < 2e-3:  # at the face: turn to the slider's heading and touch it
            sign, speed, omega = (
                1.0,
                0.02,
                min(4.0, g.step_fraction / self.dt) * float(wrap_angle(pose[2] - pusher[2])),
            )
        return self._saturate([sign * speed, omega], allow_reverse=True)


@dataclass(frozen=True)
class LQRWeights:
    """Weights of :class:`TVLQRController` as tolerated deviations (Bryson's rule).

    Attributes
    ----------
    position : float
        Slider position [m].
    heading : float
        Slider heading [rad].
    contact : float
        Contact offset, as a fraction of a/2.
    pusher_heading : float
        Pusher heading [rad].
    input_fraction : float
        Tolerated inputs as a fraction of the limits.
    terminal : float
        Factor on the state weights at the final time.
    """

    position: float = 0.03
    heading: float = 0.05
    contact: float = 0.2
    pusher_heading: float = 0.5
    input_fraction: float = 0.5
    terminal: float = 10.0

    def __post_init__(self) -> None:
        for name in ("position", "heading", "contact", "pusher_heading", "input_fraction", "terminal"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))


@cache
def _jacobians(beta: float, alpha: float) -> Any:
    """CasADi function ``(x, u) -> (A, B)`` of eq. (dk) driven by the pusher."""
    x = casadi.SX.sym("x", 5)
    u = casadi.SX.sym("u", 2)
    phi = x[4] - x[2]
    v_t, v_n = -u[0] * casadi.sin(phi), u[0] * casadi.cos(phi)
    rates = dk_rates(x[2], x[3], v_t, v_n, beta, alpha, sin=casadi.sin, cos=casadi.cos)
    f = casadi.vertcat(*rates, u[1])
    return casadi.Function("dk_jac", [x, u], [casadi.jacobian(f, x), casadi.jacobian(f, u)])


@dataclass(eq=False)
class TVLQRController(Controller):
    """Time-varying LQR along the plan on the pusher-driven model (see the module notes).

    Parameters
    ----------
    weights : LQRWeights

    Examples
    --------
    >>> TVLQRController().name
    'tvlqr'
    """

    name: ClassVar[str] = "tvlqr"
    weights: LQRWeights = field(default_factory=LQRWeights)
    _cache: dict[tuple[int, float], Any] = field(default_factory=dict, repr=False)

    def start(self, reference: Reference, dt: float) -> None:
        super().start(reference, dt)
        key = (id(reference), self.dt)
        if key not in self._cache:
            self._cache.clear()
            self._cache[key] = (reference, *self._design(reference, self.dt))
        _, self.x_ref, self.u_ref, self.gains = self._cache[key]

    def _design(
        self, ref: Reference, dt: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        m, w = ref.model, self.weights
        n = max(1, math.ceil(ref.T / dt - 1e-9))
        t = dt * np.arange(n + 1)
        states = ref.states_at_time(t)
        x_ref = states[:, [0, 1, 2, 3, 6]]
        u_ref = np.array([ref.mean_inputs(tk, tk + dt) for tk in t[:-1]])
        mid = ref.states_at_time(t[:-1] + 0.5 * dt)[:, [0, 1, 2, 3, 6]]
        jac = _jacobians(m.beta, m.alpha).map(n)
        a_c, b_c = jac(mid.T, u_ref.T)
        a_c = np.asarray(a_c).reshape(5, n, 5).transpose(1, 0, 2)
        b_c = np.asarray(b_c).reshape(5, n, 2).transpose(1, 0, 2)
        big = np.zeros((n, 7, 7))
        big[:, :5, :5], big[:, :5, 5:] = a_c * dt, b_c * dt
        phi = expm(big)
        a_d, b_d = phi[:, :5, :5], phi[:, :5, 5:]
        q = np.diag(
            1.0
            / np.array([w.position, w.position, w.heading, w.contact * m.contact_scale, w.pusher_heading])
            ** 2
        )
        lim = ref.limits
        r = np.diag(1.0 / (w.input_fraction * np.array([lim.max_speed, lim.max_turn_rate])) ** 2)
        p = w.terminal * q
        gains = np.empty((n, 2, 5))
        for k in range(n - 1, -1, -1):
            a, b = a_d[k], b_d[k]
            bp = b.T @ p
            gains[k] = np.linalg.solve(r + bp @ b, bp @ a)
            p = q + a.T @ p @ (a - b @ gains[k])
            p = 0.5 * (p + p.T)
        return x_ref, u_ref, gains

    def command(self, measurement: Measurement) -> NDArray[np.float64]:
        k = min(int(measurement.t / self.dt + 1e-6), self.u_ref.shape[0] - 1)
        pose, pusher = measurement.slider_pose, measurement.pusher_pose
        c = float(body_coordinates(pose, pusher[:2])[0])
        x = np.array([pose[0], pose[1], pose[2], c, pusher[2]])
        err = x - self.x_ref[k]
        err[[2, 4]] = wrap_angle(err[[2, 4]])
        return self._saturate(self.u_ref[k] - self.gains[k] @ err)


@dataclass(eq=False)
class HybridController(Controller):
    """TV-LQR while the plan is trackable in time, then flatness-based path following.

    TV-LQR is the more accurate and the faster of the two where its time-indexed reference
    stays within reach; where it does not (a slider heavier to turn than planned, a plan
    that rides an acceleration limit), its errors grow without bound, while the path
    follower re-times the plan and keeps the path. The hand-over happens once, when the
    slider is ``position_tolerance`` slider lengths or ``heading_tolerance`` rad away from
    the reference of the current instant, when that distance exceeds ``clearance_share``
    of the plan's least clearance to the obstacles over the next ``look_ahead`` slider
    lengths, when the contact nears a corner, or when the plan's time is up with the
    slider more than ``goal_tolerance`` metres from its goal. (A momentary detachment,
    e.g. input noise at rest, is no reason: the pusher comes back to the face.)

    The clearance test is there because the path follower, which holds the path and with
    it the plan's clearance, corrects an error over about a metre of travel: it must have
    the slider before a narrow passage, not in it: where a plan's clearance is a few
    centimetres, TV-LQR alone can graze an obstacle that the hand-over avoids.

    Parameters
    ----------
    lqr : TVLQRController
    path_follower : FlatnessController
    position_tolerance : float
        In slider lengths.
    heading_tolerance : float
        [rad].
    contact_tolerance : float
        Hand over when ``|c|`` exceeds this fraction of a/2 (TV-LQR has no contact bound).
    goal_tolerance : float
        [m].
    clearance_share : float
        In (0, 1]; the obstacle test needs a reference with obstacles.
    look_ahead : float
        In slider lengths.

    Examples
    --------
    >>> HybridController().name
    'hybrid'
    """

    name: ClassVar[str] = "hybrid"
    lqr: TVLQRController = field(default_factory=TVLQRController)
    path_follower: FlatnessController = field(default_factory=FlatnessController)
    position_tolerance: float = 0.05
    heading_tolerance: float = 0.15
    contact_tolerance: float = 0.95
    goal_tolerance: float = 0.01
    clearance_share: float = 0.25
    look_ahead: float = 3.0

    def __post_init__(self) -> None:
        self.clearance_share = check_fraction("clearance_share", self.clearance_share)
        self.look_ahead = check_nonnegative("look_ahead", self.look_ahead)

    def start(self, reference: Reference, dt: float) -> None:
        super().start(reference, dt)
        self.lqr.start(reference, dt)
        self.path_follower.start(reference, dt)
        self.switched_at: float | None = None

    def _should_switch(self, measurement: Measurement) -> bool:
        ref, pose = self.reference, measurement.slider_pose
        k = min(int(measurement.t / self.dt + 1e-6), self.lqr.x_ref.shape[0] - 1)
        x_ref = self.lqr.x_ref[k]
        c = float(body_coordinates(pose, measurement.pusher_pose[:2])[0])
        if measurement.in_contact and not ref.model.on_face(c, self.contact_tolerance):
            return True  # TV-LQR knows no contact bound: the path follower keeps c inside
        if measurement.t >= ref.T - 1e-9:
            return bool(np.hypot(*(pose[:2] - ref.states[-1, :2])) > self.goal_tolerance)
        gap = float(np.hypot(*(pose[:2] - x_ref[:2])))
        if ref.obstacles and gap > self.clearance_share * self._clearance_ahead(measurement.t):
            return True
        far = gap > self.position_tolerance * ref.model.length
        return bool(far or abs(float(wrap_angle(pose[2] - x_ref[2]))) > self.heading_tolerance)

    def _clearance_ahead(self, t: float) -> float:
        """The plan's least clearance [m] from its pose at ``t`` to ``look_ahead`` slider lengths on."""
        ref = self.reference
        tau = float(ref.tau_at_time(t))
        s0 = float(ref.arc_at(tau))
        lo = int(np.searchsorted(ref.tau, tau))
        hi = int(np.searchsorted(ref.arc, s0 + self.look_ahead * ref.model.length, side="right"))
        window = ref.clearance[max(lo - 1, 0) : max(hi, lo + 1)]
        return float(window.min())

    def finished(self, measurement: Measurement) -> bool:
        if self.switched_at is None and measurement.t >= self.reference.T - 1e-9:
            if not self._should_switch(measurement):
                return True
            self._hand_over(measurement)
        if self.switched_at is None:
            return False
        return self.path_follower.finished(measurement)

    def _hand_over(self, measurement: Measurement) -> None:
        follower = self.path_follower
        follower.clock = min(measurement.t, self.reference.T)
        follower.sigma, _ = self.reference.project(measurement.slider_pose[:2])
        follower.previous = self.previous.copy()
        self.switched_at = measurement.t

    def command(self, measurement: Measurement) -> NDArray[np.float64]:
        if self.switched_at is None and self._should_switch(measurement):
            self._hand_over(measurement)
        active: Controller = self.lqr if self.switched_at is None else self.path_follower
        active.previous = self.previous
        out = active.command(measurement)
        self.previous = active.previous
        return out
