"""Time-optimal timing: flatpush.planning.timing.optimal against toppra on the same path and grid.

toppra gets the path as a 2-dof joint path q = (pusher arc length, theta_p), a
``toppra.SplineInterpolator`` through q sampled on the grid (built once, outside the timed
region), with JointVelocityConstraint and, for the accelerated case, JointAccelerationConstraint
(interpolation scheme, toppra's default), solved by its seidel LP wrapper. flatpush's time
includes evaluating the path and the flat maps on the grid. Durations use the same formula
(toppra's ParametrizeConstAccel is z piecewise linear).

Run: ``.venv/bin/python -m bench.timing_bench [--cells 1000] [--repeats 15]``
"""

from __future__ import annotations

import argparse
import logging
import statistics
import time
from collections.abc import Callable
from functools import partial

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
from scipy.integrate import cumulative_simpson

from flatpush.flatness import states_inputs_along_path
from flatpush.limits import Limits
from flatpush.model import SliderPusher
from flatpush.paths import BSplinePath, FlatPath, figure_eight_path
from flatpush.planning.timing.optimal import optimal_timing


def _median_time(fn: Callable[[], float], repeats: int) -> tuple[float, float]:
    fn()  # warm up (CasADi function construction, imports)
    times, value = [], 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), value


def _joint_path(model: SliderPusher, path: FlatPath, grid: np.ndarray) -> object:
    fine = np.linspace(grid[0], grid[-1], 8 * (grid.size - 1) + 1)
    states, inputs = states_inputs_along_path(model, path.derivatives(fine), 1.0)
    arc = cumulative_simpson(inputs[:, 2], x=fine, initial=0.0)
    return toppra.SplineInterpolator(grid, np.column_stack([arc, np.unwrap(states[:, 6])])[::8])


def _toppra(joint_path: object, grid: np.ndarray, limits: Limits) -> float:
    cons = [toppra.constraint.JointVelocityConstraint(np.array([limits.max_speed, limits.max_turn_rate]))]
    if limits.has_accel_limits:
        acc = np.array([limits.max_accel, limits.max_angular_accel], dtype=float)
        cons.append(toppra.constraint.JointAccelerationConstraint(acc))
    inst = toppra.algorithm.TOPPRA(
        cons, joint_path, gridpoints=grid, solver_wrapper="seidel", parametrizer="ParametrizeConstAccel"
    )
    traj = inst.compute_trajectory(0.0, 0.0)
    return float("inf") if traj is None else float(traj.duration)


def _ours(model: SliderPusher, path: FlatPath, limits: Limits, grid: np.ndarray, polish: bool) -> float:
    return optimal_timing(model, path, limits, grid=grid, polish=polish).T


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    logging.getLogger("toppra").setLevel(logging.ERROR)

    model = SliderPusher(1.0, 1.0, 0.2)
    pts = np.array([[0.0, 0.0], [1.0, 0.3], [2.0, 1.2], [3.0, 1.5], [4.0, 1.0], [5.0, 1.2]])
    chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    paths: dict[str, FlatPath] = {
        "waypoint spline": BSplinePath.from_waypoints(pts, degree=5, tau=chord),
        "figure eight": figure_eight_path(),
    }
    cases = {
        "velocity": Limits(2.0, 1.5),
        "velocity+accel": Limits(2.0, 1.5, max_accel=1.0, max_angular_accel=2.0),
    }
    print(f"{args.cells} cells, median of {args.repeats} runs; ratio = toppra time / flatpush time")
    header = f"{'path':16s} {'limits':15s} {'T flatpush':>12s} {'T toppra':>12s} {'T rel diff':>11s}"
    print(header + f" {'flatpush ms':>12s} {'toppra ms':>10s} {'speed-up':>9s} {'polish ms':>10s}")
    for name, path in paths.items():
        grid = np.linspace(*path.domain, args.cells + 1)
        joint = _joint_path(model, path, grid)
        for label, limits in cases.items():
            ours_s, ours_T = _median_time(partial(_ours, model, path, limits, grid, False), args.repeats)
            peer_s, peer_T = _median_time(partial(_toppra, joint, grid, limits), args.repeats)
            polish = ""
            if limits.has_accel_limits:
                pol_s, _ = _median_time(
                    partial(_ours, model, path, limits, grid, True), max(3, args.repeats // 3)
                )
                polish = f"{1e3 * pol_s:10.2f}"
            print(
                f"{name:16s} {label:15s} {ours_T:12.6f} {peer_T:12.6f} {ours_T / peer_T - 1:+11.2e}"
                f" {1e3 * ours_s:12.2f} {1e3 * peer_s:10.2f} {peer_s / ours_s:9.1f} {polish:>10s}"
            )


if __name__ == "__main__":
    main()
