"""Peer 1: direct multiple shooting of the full minimum-time problem (CasADi + IPOPT).

What a user of rockit, or of sliding_pack-style code, would write instead of flatpush: the
slider-pusher driven by the pusher's unicycle inputs (eq. (dk) with ``v_t = -v_p sin phi``,
``v_n = v_p cos phi``, ``phi = theta_p - theta_s``, ``thetadot_p = omega_p``), states

* ``(x_s, y_s, theta_s, c, theta_p)`` and inputs ``(v_p, omega_p)`` with velocity limits only,
* ``(x_s, y_s, theta_s, c, theta_p, v_p, omega_p)`` and inputs ``(dv_p/dt, domega_p/dt)`` when
  an acceleration limit is set (then at rest at both ends),

piecewise-constant inputs on N intervals of length T/N, free final time T, RK4 shooting
(``substeps`` steps per interval). Constraints: ``0 <= v_p <= max_speed``,
``|omega_p| <= max_turn_rate``, the acceleration limits, ``v_n >= 0`` as
``|theta_p - theta_s| <= pi/2``, ``|c| <= (1 - contact_margin) a/2`` (the margin of flatpush's
step 1), start and goal positions (and headings when given), and collision avoidance with the
separating-line formulation of :meth:`flatpush.planning.path.problem.GeometricProblem.build`:
one line per (node, convex piece) pair, the piece's vertices on one side, the slider's corners
(``clearance`` away) and the pusher's centre (``clearance + r`` away) at the node and the next
on the other, ``||n|| <= 1``; the same workspace bounds; pairs activated as flatpush's step 1
activates them (near the initial guess within a window, then where the solution went).

It starts from the planner's own initial guess: the candidate routes and initial B-spline of
:func:`bench.peers.common.candidates`, states from the flat maps along it at a constant slider
speed chosen to respect the pusher's limits (the constant-speed timing), inputs from the same
maps. Candidates are tried in the planner's order with the planner's stopping rule, and a
solution that fails the check between nodes is re-solved with the planner's margins (the
same repair loop); one whose shooting defect exceeds 1e-4 of the slider's size is re-solved
with twice the RK4 steps per interval (what a user would do next). Success is decided by :func:`bench.peers.check.check_samples` on a dense
RK4 integration (16 steps per interval) of each interval.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from flatpush.flatness import states_inputs_along_path
from flatpush.model import SliderPusher, dk_rates, wrap_angle
from flatpush.paths import BSplinePath
from flatpush.planning.obstacles import Obstacles
from flatpush.planning.path.problem import GeometricOptions, ipopt_options
from flatpush.planning.planner import PlannerOptions
from flatpush.planning.verify.checks import Check, VerificationReport
from flatpush.scenario import Scenario
from flatpush.timing import constant_speed

from .check import check_samples
from .common import (
    Candidate,
    body_points,
    candidates,
    footprints,
    near_pairs,
    separating_lines,
    workspace_tuple,
)

__all__ = [
    "DirectOptions",
    "DirectResult",
    "check_direct",
    "flat_path_from",
    "open_loop_error",
    "solve_direct",
]


@dataclass(frozen=True)
class DirectOptions:
    """Settings of the direct transcription.

    Attributes
    ----------
    n_intervals : int or None
        Shooting intervals N; None takes the planner's step-1 grid size for the candidate.
    substeps : int
        RK4 steps per interval.
    contact_margin : float
        Fraction of a/2 kept free (flatpush's step 1 keeps the same).
    regularisation : float
        Weight of ``sum (Delta u / u_max)^2 / N`` added to T (smooths the bang-bang inputs).
    max_iter : int
        IPOPT iterations per solve.
    max_rounds : int
        Solves per candidate while pairs are added where the solution went.
    max_repairs : int
        Re-solves with a larger clearance margin when the dense check fails (as the planner).
    tuned_ipopt : bool
        IPOPT with flatpush's settings (monotone barrier from 1e-4) instead of its defaults.
    n_check : int
        RK4 steps per interval of the dense check.
    """

    n_intervals: int | None = None
    substeps: int = 1
    contact_margin: float = GeometricOptions().contact_margin
    regularisation: float = 1e-4
    max_iter: int = 3000
    max_rounds: int = 4
    max_repairs: int = 3
    tuned_ipopt: bool = True
    n_check: int = 16


@dataclass(frozen=True, eq=False)
class DirectResult:
    """Outcome of :func:`solve_direct`.

    Attributes
    ----------
    success : bool
        IPOPT converged and the dense check passed.
    status : str
        IPOPT's return status of the last solve (or ``'no_route'``).
    message : str
    T : float
        Duration [s] (``inf`` on failure).
    t : ndarray, shape (N + 1,)
    states : ndarray, shape (N + 1, 5 or 7)
    controls : ndarray, shape (N, 2)
    path_length : float
        Slider path length of the dense samples [m].
    iterations : int
        IPOPT iterations over all solves.
    wall_time : float
        Seconds, routes, NLP construction, solves and checks included.
    n_variables, n_constraints, n_pairs, n_intervals : int
        Size of the last NLP.
    report : VerificationReport or None
        The dense check.
    samples : dict
        The dense samples the check used (``t``, ``states``, ``inputs``).
    """

    success: bool
    status: str
    message: str
    T: float
    t: NDArray[np.float64]
    states: NDArray[np.float64]
    controls: NDArray[np.float64]
    path_length: float
    iterations: int
    wall_time: float
    n_variables: int
    n_constraints: int
    n_pairs: int
    n_intervals: int
    accel: bool
    substeps: int = 1
    report: VerificationReport | None = None
    samples: dict[str, NDArray[np.float64]] = field(default_factory=dict, repr=False)


# ---------------------------------------------------------------------------------------------
# the dynamics, once for CasADi and numpy (eq. (dk) via flatpush.model.dk_rates)


def _rates(model: SliderPusher, x: Any, u: Any, accel: bool, ops: Any) -> list[Any]:
    vp, wp = (x[5], x[6]) if accel else (u[0], u[1])
    phi = x[4] - x[2]
    vt, vn = -vp * ops.sin(phi), vp * ops.cos(phi)
    xs, ys, ths, cs = dk_rates(x[2], x[3], vt, vn, model.beta, model.alpha, sin=ops.sin, cos=ops.cos)
    out = [xs, ys, ths, cs, wp]
    if accel:
        out += [u[0], u[1]]
    return out


def _rk4_function(model: SliderPusher, accel: bool, substeps: int) -> ca.Function:
    nx = 7 if accel else 5
    x, u, dt = ca.SX.sym("x", nx), ca.SX.sym("u", 2), ca.SX.sym("dt")

    def f(s: ca.SX) -> ca.SX:
        return ca.vertcat(*_rates(model, s, u, accel, ca))

    h = dt / substeps
    s = x
    for _ in range(substeps):
        k1 = f(s)
        k2 = f(s + 0.5 * h * k1)
        k3 = f(s + 0.5 * h * k2)
        k4 = f(s + h * k3)
        s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("rk4", [x, u, dt], [s])


class _Numpy:
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)


def rollout_intervals(
    model: SliderPusher,
    states: NDArray[np.float64],
    controls: NDArray[np.float64],
    T: float,
    accel: bool,
    steps: int,
) -> NDArray[np.float64]:
    """RK4 with ``steps`` steps in every interval from its node state, shape (N, steps + 1, nx)."""
    n = controls.shape[0]
    h = T / n / steps
    s = states[:-1].T.copy()
    u = controls.T

    def f(v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.array(np.broadcast_arrays(*_rates(model, v, u, accel, _Numpy)))

    out = [s.T]
    for _ in range(steps):
        k1 = f(s)
        k2 = f(s + 0.5 * h * k1)
        k3 = f(s + 0.5 * h * k2)
        k4 = f(s + h * k3)
        s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(s.T)
    return np.stack(out, axis=1)


def dense_samples(
    model: SliderPusher, result: DirectResult, steps: int = 16
) -> tuple[dict[str, NDArray[np.float64]], float]:
    """Dense samples of a solution (t, states, inputs, accelerations) and the largest defect.

    The defect is the distance between the end of an interval's fine integration and the next
    node [m]: the shooting's integration error.
    """
    n = result.controls.shape[0]
    fine = rollout_intervals(model, result.states, result.controls, result.T, result.accel, steps)
    defect = float(np.max(np.hypot(*(fine[:, -1, :2] - result.states[1:, :2]).T)))
    t = (np.arange(n)[:, None] + np.linspace(0.0, 1.0, steps + 1)[None, :]) * (result.T / n)
    st = np.concatenate([fine[:, :-1].reshape(-1, fine.shape[-1]), result.states[-1:]])
    tt = np.concatenate([t[:, :-1].ravel(), [result.T]])
    if result.accel:
        vp, wp = st[:, 5], st[:, 6]
        acc = result.controls
    else:
        u = np.concatenate([np.repeat(result.controls, steps, axis=0), result.controls[-1:]])
        vp, wp = u[:, 0], u[:, 1]
        acc = np.zeros((0, 2))
    phi = st[:, 4] - st[:, 2]
    inputs = np.column_stack([-vp * np.sin(phi), vp * np.cos(phi), vp, wp])
    return {"t": tt, "states": st, "inputs": inputs, "accelerations": acc}, defect


def open_loop_end(model: SliderPusher, result: DirectResult, steps: int = 16) -> NDArray[np.float64]:
    """The state reached by the controls from the start state alone (RK4, ``steps`` per interval).

    Pushing amplifies errors, so this drifts further from the goal than any single interval's
    defect suggests (measured: 300 to 10^4 times the largest defect).
    """
    n = result.controls.shape[0]
    roll = _rk4_function(model, result.accel, steps).mapaccum(n)
    ends = roll(result.states[0], result.controls.T, result.T / n)
    return np.asarray(ends[:, -1]).ravel()


def flat_path_from(scenario: Scenario, result: DirectResult, n_control: int = 60) -> BSplinePath:
    """A degree-5 B-spline through the transcription's slider positions (least squares on the
    dense samples against normalised arc length), with the end points and given headings made
    exact: the transcription's path in flatpush's terms, to time and verify with flatpush."""
    xy = result.samples["states"][:, :2]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    fit = BSplinePath.fit(s / s[-1], xy, n_control)
    P = fit.control_points.copy()
    P[0], P[-1] = (scenario.start.x, scenario.start.y), (scenario.goal.x, scenario.goal.y)
    for k, other, pose in ((1, 0, scenario.start), (-2, -1, scenario.goal)):
        if pose.heading is not None:  # the tangent at a clamped end is along P[1] - P[0]
            e = np.array([-np.sin(pose.heading), np.cos(pose.heading)])
            P[k] = P[other] + np.dot(P[k] - P[other], e) * e
    return BSplinePath(fit.knots, P, fit.degree)


def check_direct(scenario: Scenario, result: DirectResult, steps: int = 16) -> VerificationReport:
    """The dense check of a transcription's solution (see :func:`bench.peers.check.check_samples`).

    The constraints are checked on each interval's fine integration (``steps`` RK4 steps) from
    its node, and the shooting defect (the end of each interval's fine integration against the
    next node) must stay below 1e-4 of the slider's size: the states are then a trajectory of
    eq. (dk) as closely as the check can tell, as a flat plan's are by construction. The
    open-loop goal error (:func:`open_loop_end`) is reported, not checked: open-loop pushing
    amplifies any error, flatpush's included (``bench/compare.py`` reports both).
    """
    model = scenario.model()
    samples, defect = dense_samples(model, result, steps)
    scale = max(model.width, model.length)
    extra = (Check("integration defect", defect, 1e-4 * scale, "max", defect <= 1e-4 * scale, 0.0),)
    acc = samples["accelerations"] if result.accel else None
    return check_samples(scenario, samples["t"], samples["states"], samples["inputs"], acc, extra=extra)


def open_loop_error(scenario: Scenario, result: DirectResult, steps: int = 16) -> float:
    """Distance from the goal of the controls integrated open loop from the start [m]."""
    end = open_loop_end(scenario.model(), result, steps)
    return float(np.hypot(end[0] - scenario.goal.x, end[1] - scenario.goal.y))


# ---------------------------------------------------------------------------------------------
# the NLP


@dataclass(eq=False)
class _Transcription:
    scenario: Scenario
    n: int
    accel: bool
    options: DirectOptions
    margin: float = 0.0

    def __post_init__(self) -> None:
        self.model = self.scenario.model()
        self.obstacles = Obstacles.from_vertices(list(self.scenario.obstacles))
        self.nx = 7 if self.accel else 5
        self.step = _rk4_function(self.model, self.accel, self.options.substeps).map(self.n)

    def guess(self, cand: Candidate) -> NDArray[np.float64]:
        """States, controls and T from the initial spline at the constant feasible slider speed."""
        model, lim, n = self.model, self.scenario.pusher.limits, self.n
        path = cand.initial_path
        tau = np.linspace(0.0, 1.0, 20 * n + 1)
        _, geo = states_inputs_along_path(model, path.derivatives(tau), 1.0)
        speed = path.speed(tau)
        ratio = max(
            float(np.max(geo[:, 2] / speed)) / lim.max_speed,
            float(np.max(np.abs(geo[:, 3]) / speed)) / lim.max_turn_rate,
        )
        T0 = path.length * ratio
        law = constant_speed(path, T=T0)
        t = np.linspace(0.0, T0, n + 1)
        states, inputs = states_inputs_along_path(model, path.derivatives(law.tau(t)), law.tau_dot(t))
        th, thp = np.unwrap(states[:, 2]), np.unwrap(states[:, 6])
        thp = th + np.clip(wrap_angle(thp - th), -0.5 * np.pi, 0.5 * np.pi)
        c_lo, c_hi = model.contact_bounds(self.options.contact_margin)
        X = np.column_stack([states[:, 0], states[:, 1], th, np.clip(states[:, 3], c_lo, c_hi), thp])
        vp = np.minimum(inputs[:, 2], lim.max_speed)
        wp = np.clip(inputs[:, 3], -lim.max_turn_rate, lim.max_turn_rate)
        if self.accel:
            X = np.column_stack([X, vp, wp])
            X[[0, -1], 5:] = 0.0
            U = np.column_stack([np.diff(X[:, 5]), np.diff(X[:, 6])]) / (T0 / n)
        else:
            U = 0.5 * np.column_stack([vp[1:] + vp[:-1], wp[1:] + wp[:-1]])
        return self._pack(X, U, T0)

    def _pack(self, X: NDArray[np.float64], U: NDArray[np.float64], T: float) -> NDArray[np.float64]:
        return np.concatenate([X.T.ravel(order="F"), U.T.ravel(order="F"), [T]])

    def unpack(self, v: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        nx, n = self.nx, self.n
        X = v[: nx * (n + 1)].reshape((nx, n + 1), order="F").T
        U = v[nx * (n + 1) : nx * (n + 1) + 2 * n].reshape((2, n), order="F").T
        return X, U, float(v[nx * (n + 1) + 2 * n])

    def solve(
        self, x0: NDArray[np.float64], pairs: NDArray[np.intp], H0: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], dict[str, Any], int, int]:
        """One IPOPT solve; returns the trajectory variables, the lines, stats and the NLP size."""
        model, sc, n, nx, opts = self.model, self.scenario, self.n, self.nx, self.options
        lim = sc.pusher.limits
        X = ca.SX.sym("X", nx, n + 1)
        U = ca.SX.sym("U", 2, n)
        T = ca.SX.sym("T")
        H = ca.SX.sym("H", pairs.shape[0], 3)
        g: list[ca.SX] = []
        lbg: list[NDArray[np.float64]] = []
        ubg: list[NDArray[np.float64]] = []

        def add(expr: ca.SX, lo: float | NDArray[np.float64], hi: float | NDArray[np.float64]) -> None:
            size = expr.numel()
            g.append(ca.vec(expr))
            lbg.append(np.broadcast_to(np.asarray(lo, dtype=np.float64), (size,)).copy())
            ubg.append(np.broadcast_to(np.asarray(hi, dtype=np.float64), (size,)).copy())

        add(X[:, 1:] - self.step(X[:, :-1], U, T / n), 0.0, 0.0)
        add(X[4, :] - X[2, :], -0.5 * np.pi, 0.5 * np.pi)  # v_n = v_p cos(phi) >= 0
        # variable bounds
        X0, _, T0 = self.unpack(x0)
        inf = np.inf
        c_lo, c_hi = model.contact_bounds(opts.contact_margin)
        lbx_X = np.tile(
            [-inf, -inf, -inf, c_lo, -inf] + ([0.0, -lim.max_turn_rate] if self.accel else []), (n + 1, 1)
        )
        ubx_X = np.tile(
            [inf, inf, inf, c_hi, inf] + ([lim.max_speed, lim.max_turn_rate] if self.accel else []),
            (n + 1, 1),
        )
        for k, pose in ((0, sc.start), (n, sc.goal)):
            lbx_X[k, :2] = ubx_X[k, :2] = (pose.x, pose.y)
            if pose.heading is not None:  # the branch of the unwrapped heading nearest the guess
                h = pose.heading + 2 * np.pi * np.round((X0[k, 2] - pose.heading) / (2 * np.pi))
                lbx_X[k, 2] = ubx_X[k, 2] = h
            if self.accel:
                lbx_X[k, 5:] = ubx_X[k, 5:] = 0.0
        if self.accel:
            amax = np.inf if lim.max_accel is None else lim.max_accel
            wdot = np.inf if lim.max_angular_accel is None else lim.max_angular_accel
            lbu, ubu = [-amax, -wdot], [amax, wdot]
        else:
            lbu, ubu = [0.0, -lim.max_turn_rate], [lim.max_speed, lim.max_turn_rate]
        lbx = np.concatenate([lbx_X.T.ravel(order="F"), np.tile(lbu, n), [1e-3 * T0]])
        ubx = np.concatenate([ubx_X.T.ravel(order="F"), np.tile(ubu, n), [1e3 * T0]])

        # footprint expressions at the nodes
        th, c = X[2, :], X[3, :]
        cos_t, sin_t = ca.cos(th), ca.sin(th)
        px = [X[0, :] + cos_t * qx - sin_t * qy for qx, qy in body_points(model)]
        py = [X[1, :] + sin_t * qx + cos_t * qy for qx, qy in body_points(model)]
        pus_x = X[0, :] + cos_t * c + sin_t * model.alpha
        pus_y = X[1, :] + sin_t * c - cos_t * model.alpha
        clr = sc.clearance + self.margin
        r = model.pusher_radius
        ws = workspace_tuple(sc)
        if ws is not None:
            xmin, xmax, ymin, ymax = ws
            for cx, cy in zip(px, py, strict=True):
                add(cx, xmin + clr, xmax - clr)
                add(cy, ymin + clr, ymax - clr)
            add(pus_x, xmin + clr + r, xmax - clr - r)
            add(pus_y, ymin + clr + r, ymax - clr - r)
        if pairs.shape[0]:
            nxh, nyh, off = H[:, 0], H[:, 1], H[:, 2]
            add(nxh**2 + nyh**2, -np.inf, 1.0)
            for piece_id in np.unique(pairs[:, 1]):
                sel = np.flatnonzero(pairs[:, 1] == piece_id).tolist()
                for vx, vy in self.obstacles.pieces[piece_id].vertices:
                    add(nxh[sel] * vx + nyh[sel] * vy - off[sel], 0.0, np.inf)
            for shift in (0, 1):
                jj = np.minimum(pairs[:, 0] + shift, n)
                if shift and np.all(jj == pairs[:, 0]):
                    continue
                idx = jj.tolist()
                for cx, cy in zip(px, py, strict=True):
                    add(off - nxh * cx[idx].T - nyh * cy[idx].T, clr, np.inf)
                add(off - nxh * pus_x[idx].T - nyh * pus_y[idx].T, clr + r, np.inf)

        scale = np.array(ubu if not self.accel else [ubu[0], ubu[1]], dtype=np.float64)
        scale = np.where(np.isfinite(scale), scale, 1.0)
        dU = (U[:, 1:] - U[:, :-1]) / ca.DM(scale)
        f = T + opts.regularisation * T0 * ca.sumsqr(dU) / n
        x = ca.veccat(X, U, T, H)
        ipopt: dict[str, Any] = (
            ipopt_options(opts.max_iter)
            if opts.tuned_ipopt
            else {
                "print_time": False,
                "ipopt.print_level": 0,
                "ipopt.sb": "yes",
                "ipopt.max_iter": opts.max_iter,
            }
        )
        solver = ca.nlpsol("direct", "ipopt", {"x": x, "f": f, "g": ca.vertcat(*g)}, ipopt)
        lbx = np.concatenate([lbx, np.tile([-inf, -inf, -inf], pairs.shape[0])])
        ubx = np.concatenate([ubx, np.tile([inf, inf, inf], pairs.shape[0])])
        # the line variables are stored column by column of H (n_pairs, 3)
        start = np.concatenate([x0, H0.ravel(order="F")])
        sol = solver(x0=start, lbx=lbx, ubx=ubx, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
        xs = np.asarray(sol["x"]).ravel()
        m = x0.size
        return (
            xs[:m],
            xs[m:].reshape((-1, 3), order="F"),
            solver.stats(),
            int(x.numel()),
            int(sum(e.numel() for e in g)),
        )


def _solve_candidate(
    scenario: Scenario, cand: Candidate, opts: DirectOptions, accel: bool, margin: float, n: int
) -> tuple[DirectResult, _Transcription]:
    t0 = time.perf_counter()
    tr = _Transcription(scenario, n, accel, opts, margin)
    model = tr.model
    x0 = tr.guess(cand)
    X0, _, _ = tr.unpack(x0)
    corners, pusher = footprints(model, X0)
    act = max(model.width, model.length)
    pairs = near_pairs(model, tr.obstacles, corners, pusher, act, max(2, n // 10))
    H = separating_lines(tr.obstacles, corners, pusher, pairs)
    iters, size = 0, [0, 0]
    stats: dict[str, Any] = {}
    xs = x0
    for _ in range(opts.max_rounds):
        xs, H, stats, *size = tr.solve(xs, pairs, H)
        iters += int(stats.get("iter_count", 0))
        X, _, _ = tr.unpack(xs)
        corners, pusher = footprints(model, X)
        near = near_pairs(model, tr.obstacles, corners, pusher, 0.5 * act, 1)
        known = {tuple(p) for p in pairs.tolist()}
        extra = np.array([p for p in near.tolist() if tuple(p) not in known], dtype=np.intp).reshape(-1, 2)
        if extra.shape[0] == 0:
            break
        H = np.vstack([H, separating_lines(tr.obstacles, corners, pusher, extra)])
        pairs = np.vstack([pairs, extra])
    X, U, T = tr.unpack(xs)
    status = str(stats.get("return_status", "unknown"))
    ok = bool(stats.get("success", False)) or status == "Solved_To_Acceptable_Level"
    length = float(np.sum(np.hypot(*np.diff(X[:, :2], axis=0).T)))
    res = DirectResult(
        ok,
        status,
        "converged" if ok else f"IPOPT stopped: {status}",
        T if ok else float("inf"),
        np.linspace(0.0, T, n + 1),
        X,
        U,
        length,
        iters,
        time.perf_counter() - t0,
        size[0],
        size[1],
        int(pairs.shape[0]),
        n,
        accel,
        opts.substeps,
    )
    return res, tr


def _with(result: DirectResult, **changes: Any) -> DirectResult:
    data = {k: getattr(result, k) for k in DirectResult.__dataclass_fields__}
    data.update(changes)
    return DirectResult(**data)


def solve_direct(
    scenario: Scenario,
    options: DirectOptions | None = None,
    planner_options: PlannerOptions | None = None,
) -> DirectResult:
    """Solve the full minimum-time problem by direct multiple shooting from the planner's guess.

    Parameters
    ----------
    scenario : Scenario
    options : DirectOptions, optional
    planner_options : PlannerOptions, optional
        For the candidate routes (as the planner would make them).

    Returns
    -------
    DirectResult
        ``success`` only when IPOPT converged and the dense check passed.
    """
    opts = options or DirectOptions()
    t_start = time.perf_counter()
    accel = (
        scenario.pusher.limits.max_accel is not None or scenario.pusher.limits.max_angular_accel is not None
    )
    cands = candidates(scenario, planner_options)
    empty = np.zeros((0, 2))
    if not cands:
        return DirectResult(
            False,
            "no_route",
            "no candidate route",
            np.inf,
            empty[:, 0],
            empty,
            empty,
            np.nan,
            0,
            0.0,
            0,
            0,
            0,
            0,
            accel,
        )
    best: tuple[DirectResult, Candidate] | None = None
    last: DirectResult | None = None
    iters = 0
    for cand in cands:
        if best is not None and cand.bound >= best[0].path_length:
            break
        n = opts.n_intervals or cand.n_grid
        res, _ = _solve_candidate(scenario, cand, opts, accel, 0.0, n)
        iters += res.iterations
        last = res
        if res.success and (best is None or res.T < best[0].T):
            best = (res, cand)
    if best is None:
        assert last is not None
        return _with(last, iterations=iters, wall_time=time.perf_counter() - t_start)
    res, cand = best
    model = scenario.model()
    report = check_direct(scenario, res, opts.n_check)
    margin, n, substeps = 0.0, res.n_intervals, opts.substeps
    for repair in range(opts.max_repairs):
        misses = [c for c in report.failures if "clearance" in c.name or "contact" in c.name]
        inaccurate = any(c.name == "integration defect" for c in report.failures)
        if report.ok or not (misses or inaccurate):
            break
        if misses:  # the planner's repair: a margin and a finer grid
            deficit = max((c.limit - c.worst for c in misses if c.kind == "min"), default=0.0)
            margin = (repair + 1) * (2.0 * deficit + 1e-3 * max(model.width, model.length))
            n = int((opts.n_intervals or cand.n_grid) * (1.5 + repair))
        if inaccurate:  # what a user would do next: a finer integrator
            substeps *= 2
        res, _ = _solve_candidate(scenario, cand, replace(opts, substeps=substeps), accel, margin, n)
        iters += res.iterations
        if not res.success:
            break
        report = check_direct(scenario, res, opts.n_check)
    samples, _ = dense_samples(model, res, opts.n_check) if res.states.size else ({}, 0.0)
    ok = res.success and report.ok
    msg = (
        res.message
        if ok
        else (res.message if not res.success else f"check failed: {report.failures[0].name}")
    )
    return _with(
        res,
        success=ok,
        message=msg,
        iterations=iters,
        wall_time=time.perf_counter() - t_start,
        report=report,
        samples=samples,
    )
