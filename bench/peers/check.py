"""An independent check of a sampled push, for peers whose result is not a flat path.

:func:`check_samples` takes states and inputs sampled densely in time, whatever produced
them, and checks what :func:`flatpush.planning.verify.checks.verify` checks on a flat plan, with
the same relative tolerance (1e-6): clearance of the slider's rectangle and the pusher's disk
to every obstacle (shapely, all obstacles, not only those a solver constrained) and to the
workspace, ``|c| <= a/2``, ``|v_p| <= max_speed``, ``|omega_p| <= max_turn_rate``,
``v_n >= 0``, the acceleration limits when given, and the start and goal poses.

It runs on flatpush's own trajectories too (:func:`check_plan`), so every method in
``bench/compare.py`` passes or fails the same test.
"""

from __future__ import annotations

import numpy as np
import shapely
from numpy.typing import NDArray

from flatpush.geometry import slider_outline
from flatpush.model import wrap_angle
from flatpush.planning.verify.checks import RTOL, Check, VerificationReport
from flatpush.scenario import Scenario

__all__ = ["check_plan", "check_samples", "plan_open_loop_error"]


def _check(
    name: str, values: NDArray[np.float64], t: NDArray[np.float64], limit: float, kind: str, scale: float
) -> Check:
    k = int(np.argmax(values) if kind == "max" else np.argmin(values))
    v = float(values[k])
    ok = v <= limit + RTOL * scale if kind == "max" else v >= limit - RTOL * scale
    return Check(name, v, float(limit), kind, bool(ok), float(t[k]))


def check_samples(
    scenario: Scenario,
    t: NDArray[np.float64],
    states: NDArray[np.float64],
    inputs: NDArray[np.float64],
    accelerations: NDArray[np.float64] | None = None,
    end_tolerance: float = 1e-6,
    extra: tuple[Check, ...] = (),
) -> VerificationReport:
    """Check a push sampled at times ``t``.

    Parameters
    ----------
    scenario : Scenario
    t : ndarray, shape (n,)
        Sample times [s], increasing.
    states : ndarray, shape (n, >=4)
        ``x_s, y_s, theta_s, c`` [m, m, rad, m] (further columns are ignored).
    inputs : ndarray, shape (n, 4)
        ``v_t, v_n, v_p, omega_p`` [m/s, m/s, m/s, rad/s].
    accelerations : ndarray, shape (m, 2), optional
        ``(dv_p/dt, domega_p/dt)`` [m/s^2, rad/s^2] where they are known exactly (e.g. a
        transcription's piecewise-constant controls); by default central differences of the
        sampled ``v_p`` and ``omega_p``, as :func:`flatpush.planning.verify.checks.verify` does.
    end_tolerance : float
        Tolerance on the start and goal position errors, relative to the slider's size
        (1e-6 as in ``verify``).
    extra : tuple of Check
        Further checks to include in the report (e.g. a transcription's integration error).

    Returns
    -------
    VerificationReport
    """
    model = scenario.model()
    x, y, th, c = states[:, 0], states[:, 1], states[:, 2], states[:, 3]
    pusher = model.pusher_position(states[:, :4])
    scale = max(model.width, model.length)
    lo, hi = model.contact_range
    checks = [
        _check("contact c <= c_max", c, t, hi, "max", model.contact_scale),
        _check("contact c >= c_min", c, t, lo, "min", model.contact_scale),
    ]
    corners = slider_outline(x, y, th, model.width, model.length)
    sliders = shapely.polygons(corners)
    disks = shapely.points(pusher)
    clr, r = scenario.clearance, model.pusher_radius
    for i, vertices in enumerate(scenario.obstacles):
        obstacle = shapely.Polygon(vertices)
        shapely.prepare(obstacle)
        d_slider = np.asarray(shapely.distance(sliders, obstacle), dtype=np.float64)
        d_pusher = np.asarray(shapely.distance(disks, obstacle), dtype=np.float64) - r
        checks.append(_check(f"obstacle {i}: slider clearance", d_slider, t, clr, "min", scale))
        checks.append(_check(f"obstacle {i}: pusher clearance", d_pusher, t, clr, "min", scale))
    if scenario.workspace is not None:
        w = scenario.workspace
        margin = np.minimum.reduce(
            [
                corners[..., 0].min(1) - w.xmin,
                w.xmax - corners[..., 0].max(1),
                corners[..., 1].min(1) - w.ymin,
                w.ymax - corners[..., 1].max(1),
                pusher[:, 0] - r - w.xmin,
                w.xmax - pusher[:, 0] - r,
                pusher[:, 1] - r - w.ymin,
                w.ymax - pusher[:, 1] - r,
            ]
        )
        checks.append(_check("workspace clearance", margin, t, clr, "min", scale))
    lim = scenario.pusher.limits
    v_n, v_p, w_p = inputs[:, 1], inputs[:, 2], inputs[:, 3]
    checks += [
        _check("pusher speed |v_p|", np.abs(v_p), t, lim.max_speed, "max", lim.max_speed),
        _check("pusher turn rate |omega_p|", np.abs(w_p), t, lim.max_turn_rate, "max", lim.max_turn_rate),
        _check("pushing v_n >= 0", v_n, t, 0.0, "min", lim.max_speed),
    ]
    if accelerations is None:
        mid = 0.5 * (t[1:] + t[:-1])
        acc = np.column_stack([np.diff(v_p), np.diff(w_p)]) / np.diff(t)[:, None]
    else:
        acc = np.asarray(accelerations, dtype=np.float64)
        mid = np.linspace(t[0], t[-1], acc.shape[0])
    for k, (name, bound) in enumerate(
        (
            ("pusher acceleration |dv_p/dt|", lim.max_accel),
            ("pusher angular acceleration |domega_p/dt|", lim.max_angular_accel),
        )
    ):
        if bound is not None:
            checks.append(_check(name, np.abs(acc[:, k]), mid, bound, "max", bound))
    if lim.max_accel is not None:  # with bounded accelerations, rest at the ends is a constraint
        ends = np.abs(v_p[[0, -1]])
        checks.append(_check("at rest at the ends", ends, t[[0, -1]], 0.0, "max", lim.max_speed))
    for name, pose, k in (("start", scenario.start, 0), ("goal", scenario.goal, -1)):
        err = float(np.hypot(x[k] - pose.x, y[k] - pose.y))
        checks.append(Check(f"{name} position error", err, 0.0, "max", err <= end_tolerance * scale, t[k]))
        if pose.heading is not None:
            herr = float(abs(wrap_angle(th[k] - pose.heading)))
            checks.append(Check(f"{name} heading error", herr, 0.0, "max", herr <= 1e-6, t[k]))
    checks += list(extra)
    return VerificationReport(all(ch.ok for ch in checks), tuple(checks), t.size, t.size)


def check_plan(plan: object) -> VerificationReport:
    """:func:`check_samples` on a :class:`flatpush.planning.planner.Plan`'s trajectory."""
    traj = plan.trajectory  # type: ignore[attr-defined]
    return check_samples(plan.scenario, traj.t, traj.states, traj.inputs)  # type: ignore[attr-defined]


def plan_open_loop_error(plan: object) -> float:
    """Distance from the goal [m] of a plan's pusher inputs replayed open loop (solve_ivp, 1e-10).

    The inputs ``(v_p, omega_p)`` are evaluated exactly at each time the integrator asks for
    (flat maps at ``tau(t)``), from the plan's initial state and pusher heading.
    """
    from flatpush.flatness import states_inputs_along_path
    from flatpush.simulate import simulate_pusher

    sc, path, law = plan.scenario, plan.path, plan.time_law  # type: ignore[attr-defined]
    model = sc.model()

    def inputs(t: float) -> NDArray[np.float64]:
        ts = np.array([t])
        _, u = states_inputs_along_path(model, path.derivatives(law.tau(ts)), law.tau_dot(ts))
        return u[0, 2:4]

    first = plan.trajectory.states[0]  # type: ignore[attr-defined]
    result = simulate_pusher(model, first[:4], float(first[6]), inputs, (0.0, law.T))
    end = result.states[-1]
    return float(np.hypot(end[0] - sc.goal.x, end[1] - sc.goal.y))
