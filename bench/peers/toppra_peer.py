"""Peer 2: toppra (PyPI) for step 2, on the planner's step-1 path.

As in ``bench/timing_bench.py``: the path becomes a 2-dof joint path ``q(tau) = (s_p(tau),
theta_p(tau))`` (the pusher's arc length and heading along the slider's path, from the flat
maps), a ``toppra.SplineInterpolator`` through q at the grid nodes. The pusher's speed and
turn-rate limits are ``JointVelocityConstraint`` on q, its acceleration limits
``JointAccelerationConstraint`` (interpolation scheme, toppra's default), solved by the seidel
LP wrapper on the same grid as flatpush's step 2 (``PlannerOptions.n_timing`` cells). toppra's
``sd`` is ``tau_dot`` on the nodes, so ``z = sd^2`` is a :class:`flatpush.timing.PiecewiseZTimeLaw`
on the flat path: it is verified with :func:`flatpush.planning.verify.checks.verify`, after the same
post-processing for the limits between nodes as the planner applies to its own timing
(:func:`flatpush.planning.timing.fastest.fastest_timing`): cells where they are exceeded are split and
toppra runs again on the finer grid, up to three times, then the timing is lowered where a
limit is still exceeded (:func:`flatpush.planning.timing.between_nodes.hold_between_nodes`).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
from numpy.typing import NDArray
from scipy.integrate import cumulative_simpson
from toppra.algorithm.algorithm import ParameterizationReturnCode

from flatpush.flatness import states_inputs_along_path
from flatpush.limits import Limits
from flatpush.model import SliderPusher
from flatpush.paths import FlatPath
from flatpush.planning.timing.between_nodes import hold_between_nodes
from flatpush.planning.verify.checks import VerificationReport, verify
from flatpush.scenario import Scenario
from flatpush.timing import PiecewiseZTimeLaw

__all__ = ["ToppraResult", "joint_path", "solve_toppra"]

logging.getLogger("toppra").setLevel(logging.ERROR)


@dataclass(frozen=True, eq=False)
class ToppraResult:
    """toppra's timing of a flat path.

    Attributes
    ----------
    success : bool
        toppra succeeded and the (scaled) timing passed ``verify``.
    status : str
        toppra's return code.
    T : float
        toppra's duration on the grid [s] (before scaling; ``inf`` on failure).
    T_verified : float
        Duration after the post-processing for the limits between nodes [s].
    wall_time : float
        Seconds of toppra's solve (constraints, instance, parameterization).
    wall_time_with_path : float
        Seconds including the construction of the joint path from the flat path.
    grid, z : ndarray, shape (K + 1,)
    time_law : PiecewiseZTimeLaw or None
        The scaled timing.
    report : VerificationReport or None
    """

    success: bool
    status: str
    T: float
    T_verified: float
    wall_time: float
    wall_time_with_path: float
    grid: NDArray[np.float64]
    z: NDArray[np.float64]
    time_law: PiecewiseZTimeLaw | None
    report: VerificationReport | None


def joint_path(model: SliderPusher, path: FlatPath, grid: NDArray[np.float64]) -> toppra.SplineInterpolator:
    """``q(tau) = (pusher arc length, theta_p)`` as toppra's spline through the grid nodes
    (any increasing grid: the arc length is integrated on 8 sub-cells of each cell)."""
    sub = grid[:-1, None] + np.diff(grid)[:, None] * np.linspace(0.0, 1.0, 9)[None, :8]
    fine = np.append(sub.ravel(), grid[-1])
    states, inputs = states_inputs_along_path(model, path.derivatives(fine), 1.0)
    arc = cumulative_simpson(inputs[:, 2], x=fine, initial=0.0)
    q = np.column_stack([arc, np.unwrap(states[:, 6])])[::8]
    return toppra.SplineInterpolator(grid, q)


def _parameterize(
    q: toppra.SplineInterpolator, grid: NDArray[np.float64], limits: Limits
) -> tuple[bool, str, NDArray[np.float64]]:
    cons = [toppra.constraint.JointVelocityConstraint(np.array([limits.max_speed, limits.max_turn_rate]))]
    if limits.has_accel_limits:
        big = 1e9  # toppra needs both bounds; a missing limit is a very large one
        acc = np.array(
            [
                big if limits.max_accel is None else limits.max_accel,
                big if limits.max_angular_accel is None else limits.max_angular_accel,
            ]
        )
        cons.append(toppra.constraint.JointAccelerationConstraint(acc))
    inst = toppra.algorithm.TOPPRA(cons, q, gridpoints=grid, solver_wrapper="seidel")
    inst.compute_parameterization(0.0, 0.0)
    data = inst.problem_data
    ok = data.return_code == ParameterizationReturnCode.Ok and data.sd_vec is not None
    sd = np.asarray(data.sd_vec, dtype=np.float64) if ok else np.zeros(grid.size)
    return bool(ok), str(data.return_code.name), sd


def solve_toppra(
    scenario: Scenario, path: FlatPath, n_cells: int = 1000, n_geometry: int = 1001
) -> ToppraResult:
    """Time ``path`` with toppra on ``n_cells`` uniform cells and verify the result.

    Parameters
    ----------
    scenario : Scenario
    path : FlatPath
        The planner's step-1 path.
    n_cells : int
        Grid cells (the planner's ``n_timing``).
    n_geometry : int
        Path samples of the geometric part of the verification.
    """
    model, limits = scenario.model(), scenario.pusher.limits
    lo, hi = path.domain
    grid = np.linspace(lo, hi, n_cells + 1)
    t0 = time.perf_counter()
    q = joint_path(model, path, grid)
    t1 = time.perf_counter()
    ok, status, sd = _parameterize(q, grid, limits)
    t2 = time.perf_counter()
    denom = sd[:-1] + sd[1:]
    if not ok or not np.all(denom > 0):
        return ToppraResult(False, status, np.inf, np.inf, t2 - t1, t2 - t0, grid, sd**2, None, None)
    T = float(np.sum(2.0 * np.diff(grid) / denom))

    def resolve(finer: NDArray[np.float64]) -> NDArray[np.float64] | None:
        ok, _, sd_finer = _parameterize(joint_path(model, path, finer), finer, limits)
        return sd_finer**2 if ok and np.all(sd_finer[:-1] + sd_finer[1:] > 0) else None

    # the planner's post-processing (step2.fastest_timing), with toppra solving the finer grids
    _, _, law, _ = hold_between_nodes(model, path, limits, grid, sd**2, resolve)
    report = verify(scenario, path, law, n_geometry, 10 * n_cells + 1)
    return ToppraResult(report.ok, status, T, law.T, t2 - t1, t2 - t0, grid, sd**2, law, report)
