"""The MuJoCo simulator (execution/mujoco_sim.py): slow pushes against eq. (dk), protocol, contacts.

The bounds are those of the study in ``bench/mujoco_study.py`` (README): at 0.1 m/s a short
push in MuJoCo stays within 0.5% of path length of the exact Coulomb counterpart of its
support grid, and within 2% of eq. (dk) with the grid's limit-surface beta, which fits
better than the least-work beta. Each MuJoCo test runs in about a second.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

import flatpush as fp
from flatpush.errors import InvalidInputError
from flatpush.execution.mujoco_sim import unicycle_step
from flatpush.execution.mujoco_world import MujocoSettings
from flatpush.model import dk_rates
from flatpush.pressure import coulomb_beta, grid_points

if TYPE_CHECKING:  # imported where used at run time (see the fixture mujoco_sim)
    from flatpush.execution.mujoco_sim import MujocoSimulator

MODEL = fp.SliderPusher(1.0, 1.0, 0.2)
# Not pytest.importorskip("mujoco"): importing mujoco here first would fix its GL backend
# before flatpush can choose the headless one (MUJOCO_GL=egl).
needs_mujoco = pytest.mark.skipif(
    importlib.util.find_spec("mujoco") is None, reason="mujoco is not installed"
)
SLOW_PUSH_BOUND_COULOMB = 0.005  # of path length, at 0.1 m/s
SLOW_PUSH_BOUND_DK = 0.02  # of path length, eq. (dk) with the grid's limit-surface beta


def _rollout(beta_of_c: Callable[[float], float], x0: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Eq. (dk) for a pusher moving straight at unit speed, sampled at arc lengths s."""

    def rhs(_: float, y: np.ndarray) -> list[float]:
        phi = y[4] - y[2]
        rates = dk_rates(
            y[2], y[3], -math.sin(phi), math.cos(phi), beta_of_c(y[3]), MODEL.alpha, math.sin, math.cos
        )
        return [*rates, 0.0]

    sol = solve_ivp(rhs, (0.0, s[-1]), [*x0, 0.0], t_eval=s, rtol=1e-10, atol=1e-12, method="DOP853")
    return sol.y.T


# --- no MuJoCo needed --------------------------------------------------------------------


def test_grid_points_centre_and_beta_tend_to_uniform() -> None:
    for n in (3, 7, 15):
        q = grid_points(1.0, 2.0, n)
        assert q.shape == (n * n, 2)
        assert_allclose(q.mean(axis=0), 0.0, atol=1e-15)
    q = grid_points(1.0, 2.0, 15)
    w = np.ones(len(q))
    # midpoint grid: beta_1^2 = (a^2 + b^2)(1 - 1/n^2) / 12
    assert_allclose(
        fp.beta_from_points(q, w, "least_work") ** 2, fp.beta_uniform(1.0, 2.0) ** 2 * (1 - 1 / 225)
    )
    assert abs(fp.beta_from_points(q, w, "limit_surface") / fp.beta_limit_surface(1.0, 2.0) - 1) < 2e-3
    assert grid_points(1.0, 1.0, (2, 3)).shape == (6, 2)


@pytest.mark.parametrize("omega", [0.0, 1e-9, 0.7, -2.0])
def test_unicycle_step_is_exact(omega: float) -> None:
    pose = np.array([0.3, -0.2, 0.4])
    ref = solve_ivp(
        lambda t, y: [-0.8 * math.sin(y[2]), 0.8 * math.cos(y[2]), omega],
        (0, 1.5),
        pose,
        rtol=1e-12,
        atol=1e-13,
    ).y[:, -1]
    assert_allclose(unicycle_step(pose, 0.8, omega, 1.5), ref, atol=1e-9)


def test_coulomb_beta_limits_and_symmetry() -> None:
    q = grid_points(1.0, 0.6, 9)
    w = np.ones(len(q))
    b = coulomb_beta(q, w, [0.0, 1e-7, 0.2, -0.2])
    assert_allclose(b[0], math.sqrt(np.mean(q[:, 1] ** 2)))  # only the spread along the push
    assert_allclose(b[1], b[0], rtol=1e-6)
    assert_allclose(b[2], b[3])
    assert b[0] < fp.beta_from_points(q, w, "limit_surface") < fp.beta_from_points(q, w, "least_work")


def test_coulomb_beta_validation() -> None:
    q = grid_points(1.0, 1.0, 3)
    with pytest.raises(InvalidInputError, match="weights: expected 9 non-negative loads"):
        coulomb_beta(q, -np.ones(9), [0.1])


def test_settings_validation() -> None:
    with pytest.raises(InvalidInputError, match=r"grid: expected an integer >= 1, got 0"):
        MujocoSettings(grid=0)
    with pytest.raises(InvalidInputError, match=r"grid: expected an integer or a pair \(nx, ny\)"):
        MujocoSettings(grid=(3, 3, 3))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="timestep: expected a finite number > 0"):
        MujocoSettings(timestep=0.0)
    with pytest.raises(InvalidInputError, match="cone: expected 'elliptic' or 'pyramidal'"):
        MujocoSettings(cone="round")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="pusher: expected 'joint' or 'mocap'"):
        MujocoSettings(pusher="robot")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="support: expected 'sprung' or 'rigid'"):
        MujocoSettings(support="glued")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="noslip_iterations: expected an integer >= 0"):
        MujocoSettings(noslip_iterations=-1)


# --- MuJoCo --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def mujoco_sim() -> MujocoSimulator:
    from flatpush.execution.mujoco_sim import MujocoSimulator

    return MujocoSimulator(MODEL, grid=5)


@needs_mujoco
@pytest.mark.mujoco
def test_slow_push_error_below_bound(mujoco_sim: MujocoSimulator) -> None:
    """A 0.5 m straight push at 0.1 m/s from c = 0.05: MuJoCo against the models."""
    sim = mujoco_sim
    x0 = np.array([0.0, 0.0, 0.0, 0.05])
    sim.reset(x0, [*MODEL.pusher_position(x0), 0.0])
    assert sim.contact() == pytest.approx(0.05, abs=1e-9)
    speed, dt, length = 0.1, 0.01, 0.5
    poses = [sim.slider_pose()]
    for _ in range(round(length / speed / dt)):
        sim.step(speed, 0.0, dt)
        poses.append(sim.slider_pose())
        assert sim.contact() is not None
    poses_arr = np.array(poses)
    s = np.linspace(0.0, length, len(poses))
    q = sim.grid_points()
    w = np.ones(len(q))
    cs = np.linspace(0.0, 0.5, 101)
    bc = coulomb_beta(q, w, cs)
    errors = {}
    for name, beta in (
        ("coulomb", lambda c: float(np.interp(abs(c), cs, bc))),
        ("limit_surface", lambda c: sim.grid_beta("limit_surface")),
        ("least_work", lambda c: sim.grid_beta("least_work")),
    ):
        ref = _rollout(beta, x0, s)
        errors[name] = np.hypot(*(poses_arr[:, :2] - ref[:, :2]).T).max() / length
    assert errors["coulomb"] < SLOW_PUSH_BOUND_COULOMB, errors
    assert errors["limit_surface"] < SLOW_PUSH_BOUND_DK, errors
    assert errors["limit_surface"] < errors["least_work"], errors
    assert sim.obstacle_contacts() == 0


@needs_mujoco
@pytest.mark.mujoco
def test_protocol_and_kinematic_pusher(mujoco_sim: MujocoSimulator) -> None:
    from flatpush.execution.base import PushSimulator

    sim = mujoco_sim
    assert isinstance(sim, PushSimulator)
    q = sim.grid_points()
    assert sim.grid_beta("least_work") == fp.beta_from_points(q, np.ones(len(q)), "least_work")
    x0 = np.array([1.0, 2.0, 0.3, 0.0])
    p0 = np.array([*MODEL.pusher_position(x0), 0.3])
    sim.reset(x0, p0)
    assert_allclose(sim.slider_pose(), x0[:3], atol=1e-12)
    assert_allclose(sim.pusher_pose(), p0)
    for _ in range(20):
        sim.step(0.05, 0.2, 0.02)
    assert_allclose(sim.pusher_pose(), unicycle_step(p0, 0.05, 0.2, 0.4), atol=1e-12)
    assert sim.time == pytest.approx(0.4)
    assert sim.tilt() < 1e-3
    assert sim.history().shape == (21, 7)
    # detached: the pusher backs away, the slider stays put (friction holds it)
    sim.step(-0.2, 0.0, 0.2)
    pose = sim.slider_pose()
    assert sim.contact() is None
    sim.step(0.0, 0.0, 0.2)
    assert_allclose(sim.slider_pose(), pose, atol=1e-5)
    with pytest.raises(InvalidInputError, match=r"slider_state: expected shape \(4,\)"):
        sim.reset([0.0, 0.0, 0.0], p0)
    with pytest.raises(InvalidInputError, match=r"pusher_pose: expected shape \(3,\)"):
        sim.reset(x0, [0.0, 0.0])


@needs_mujoco
@pytest.mark.mujoco
def test_obstacle_contacts_are_counted() -> None:
    from flatpush.execution.mujoco_sim import MujocoSimulator

    wall = np.array([[-1.0, 0.8], [1.0, 0.8], [1.0, 1.2], [-1.0, 1.2]])
    sim = MujocoSimulator(MODEL, obstacles=[wall], grid=3)
    x0 = np.zeros(4)
    sim.reset(x0, [*MODEL.pusher_position(x0), 0.0])
    for _ in range(20):  # 0.2 m: the slider's front face (y = 0.5) stays clear of the wall
        sim.step(0.2, 0.0, 0.05)
    assert sim.obstacle_contacts() == 0
    for _ in range(20):  # another 0.2 m: into the wall at y = 0.8
        sim.step(0.2, 0.0, 0.05)
    assert sim.obstacle_contacts() > 0
    assert sim.obstacle_contact_log()[0][1] == "slider"
    assert sim.slider_pose()[1] < 0.31  # the static wall stops it
    with pytest.raises(InvalidInputError, match="unknown setting"):
        MujocoSimulator(MODEL, grids=3)


@needs_mujoco
@pytest.mark.mujoco
def test_render_gif_reports_its_backend(tmp_path: Path) -> None:
    from flatpush.execution.mujoco_render import render_gif
    from flatpush.execution.mujoco_sim import MujocoSimulator

    sim = MujocoSimulator(MODEL, grid=3)
    x0 = np.zeros(4)
    sim.reset(x0, [*MODEL.pusher_position(x0), 0.0])
    for _ in range(5):
        sim.step(0.1, 0.0, 0.1)
    drawn = render_gif(sim, tmp_path / "drawn.gif", fps=4, size=(160, 120), backend="matplotlib")
    assert drawn.backend == "matplotlib" and drawn.path.stat().st_size > 0 and drawn.frames == 3
    auto = render_gif(sim, tmp_path / "auto.gif", fps=4, size=(160, 120))
    assert auto.backend in ("mujoco", "matplotlib") and auto.path.stat().st_size > 0
    poses = np.column_stack([[0.0, 1.0], np.zeros((2, 3)), [[0.0, -0.7, 0.0], [0.0, -0.7, 0.0]]])
    given = render_gif(
        sim, tmp_path / "given.gif", fps=2, size=(160, 120), backend="matplotlib", history=poses
    )
    assert given.frames == 3
    with pytest.raises(InvalidInputError, match=r"history: expected rows \(t, x_s"):
        render_gif(sim, tmp_path / "bad.gif", history=poses[::-1])
    with pytest.raises(InvalidInputError, match=r"path: expected a \.gif file"):
        render_gif(sim, tmp_path / "run.mp4", backend="matplotlib")


_SHORT = (
    "slider: {width: 1.0, length: 1.0, beta: uniform}\n"
    "pusher: {radius: 0.2, max_speed: 2.0, max_turn_rate: 2.0}\n"
    "start: {x: 0.0, y: 0.0, heading: 0.0}\ngoal: {x: 1.5, y: 0.0, heading: 0.0}\n"
    "obstacles:\n  - [[0.5, 1.5], [1.0, 1.5], [1.0, 2.0], [0.5, 2.0]]\n"
)


@pytest.mark.mujoco
@pytest.mark.slow
def test_cli_execute_in_mujoco_reaches_the_goal(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The default run in MuJoCo: planned with margins, capped at the quasi-static speed
    (and saying so), executed by the receding-horizon controller, it reaches the goal
    without touching the obstacle, within 1.5 times the margined plan's duration."""
    import json

    from flatpush.cli import main
    from flatpush.execution.setup import quasi_static_speed

    scenario = tmp_path / "short.yaml"
    scenario.write_text(_SHORT)
    out = tmp_path / "run"
    assert main(["execute", str(scenario), "-o", str(out), "--sim", "mujoco"]) == 0
    captured = capsys.readouterr()
    assert f"pusher speed capped at {quasi_static_speed(1.0):.3g} m/s" in captured.out
    doc = json.loads((out / "execution.json").read_text())
    assert doc["controller"] == "mpc" and doc["status"] == "reached"
    assert "status: reached: " in captured.err
    assert doc["goal_position_error"] <= doc["goal_tolerance"]
    assert doc["mujoco_obstacle_contact_steps"] == 0 and doc["obstacle_contacts"] == 0
    assert doc["duration"] <= 1.5 * doc["settings"]["plan_T"]
    assert doc["settings"]["margins"] == {"contact": 0.45, "limits": 0.2}
    assert doc["controller_report"]["solve_time"]["solves"] > 0


@pytest.mark.mujoco
def test_cli_execute_in_mujoco_slows_a_fast_saved_plan(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A plan saved at full speed runs in MuJoCo slowed into the quasi-static range, and says so."""
    from flatpush.cli import main

    scenario = tmp_path / "short.yaml"
    scenario.write_text(_SHORT)
    assert main(["plan", str(scenario), "-o", str(tmp_path / "plan"), "--no-plots"]) == 0
    capsys.readouterr()
    run = ["execute", "--plan", str(tmp_path / "plan"), "-o", str(tmp_path / "run"), "--sim", "mujoco"]
    code = main([*run, "--controller", "open_loop"])
    assert code in (0, 4)
    assert "so that the pusher stays below 0.26 m/s" in capsys.readouterr().out
