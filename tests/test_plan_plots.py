"""Tests of the plan drawings: plot_plan, plot_plan_profiles and animate_plan.

One real plan of the default scenario is made per module (about a second); variants that
need other limits or no trajectory are derived from it without planning again.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from PIL import Image, ImageSequence

from flatpush.errors import InvalidInputError
from flatpush.planning.planner import Plan, plan
from flatpush.planning.result import PlanStatus
from flatpush.plotting import (
    LIMIT_COLOR,
    OBSTACLE_GID,
    animate_plan,
    new_figure,
    plot_plan,
    plot_plan_profiles,
    save_figure,
)
from flatpush.scenario import default_scenario

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def real_plan() -> Plan:
    """A successful plan of the default scenario (4 obstacles, a workspace, no accel limits)."""
    result = plan(default_scenario())
    assert result.success, result.message
    return result


@pytest.fixture(scope="module")
def accel_plan(real_plan: Plan) -> Plan:
    """The same plan with acceleration limits in its scenario (only the drawing changes)."""
    limits = dataclasses.replace(real_plan.scenario.pusher.limits, max_accel=3000.0, max_angular_accel=900.0)
    pusher = dataclasses.replace(real_plan.scenario.pusher, limits=limits)
    return dataclasses.replace(real_plan, scenario=dataclasses.replace(real_plan.scenario, pusher=pusher))


def _failed(real_plan: Plan) -> Plan:
    return Plan(False, PlanStatus.NO_ROUTE, "no route is wide enough", float("inf"), real_plan.scenario)


def _obstacle_collection(ax: object) -> PolyCollection:
    found = [c for c in ax.collections if c.get_gid() == OBSTACLE_GID]  # type: ignore[attr-defined]
    assert len(found) == 1
    return found[0]


def test_plot_plan_draws_obstacles_paths_and_bodies(real_plan: Plan, tmp_path: Path) -> None:
    fig, axes = new_figure(figsize=(10, 7))
    ax = plot_plan(real_plan, axes[0, 0], n_snapshots=5)
    assert ax is axes[0, 0]
    # obstacles: one filled polygon each, numbered by index
    assert len(_obstacle_collection(ax).get_paths()) == len(real_plan.scenario.obstacles) == 4
    assert {t.get_text() for t in ax.texts} >= {"0", "1", "2", "3"}
    # workspace boundary
    ws = real_plan.scenario.workspace
    assert ws is not None
    rects = [p for p in ax.patches if isinstance(p, Rectangle)]
    assert len(rects) == 1
    assert rects[0].get_xy() == (ws.xmin, ws.ymin)
    # initial guess, shortest path, pusher path; start and goal markers
    labels = [line.get_label() for line in ax.lines]
    assert "initial guess (start of step 1)" in labels
    assert "slider centroid path (planned)" in labels
    assert "pusher centre path" in labels
    pusher_line = ax.lines[labels.index("pusher centre path")]
    np.testing.assert_allclose(pusher_line.get_xdata(), real_plan.trajectory.x_p)  # type: ignore[union-attr]
    assert any(label.startswith("start") for label in labels)
    assert any(label.startswith("goal") for label in labels)
    # five slider rectangles, to scale (side lengths a and b)
    sliders = [
        c
        for c in ax.collections
        if isinstance(c, PolyCollection) and c.get_gid() != OBSTACLE_GID and len(c.get_paths()) == 5
    ]
    assert len(sliders) == 1
    corners = np.asarray(sliders[0].get_paths()[0].vertices)[:4]
    sides = np.hypot(*np.diff(corners, axis=0).T)
    model = real_plan.scenario.model()
    np.testing.assert_allclose(sorted(sides), sorted([model.width, model.width, model.length]), atol=1e-12)
    assert "T = " in ax.get_title() and "path length" in ax.get_title()
    assert ax.get_legend() is not None
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    out = save_figure(fig, tmp_path / "plan.png")
    assert out.read_bytes()[:8] == PNG_SIGNATURE


def test_plot_plan_new_figure(real_plan: Plan, tmp_path: Path) -> None:
    """Without an Axes, a figure of its own: equal aspect, the whole scene and trajectory in
    view, the planned path drawn from start to goal, and a PNG of the figure's size in
    pixels that is not blank."""
    ax = plot_plan(real_plan)
    fig = ax.get_figure()
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 1
    assert ax.get_aspect() == 1.0
    traj = real_plan.trajectory
    assert traj is not None
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for xs, ys in ((traj.x_s, traj.y_s), (traj.x_p, traj.y_p)):
        assert x0 <= xs.min() and xs.max() <= x1 and y0 <= ys.min() and ys.max() <= y1
    for polygon in real_plan.scenario.obstacles:
        pts = np.asarray(polygon)
        assert x0 <= pts[:, 0].min() and pts[:, 0].max() <= x1
        assert y0 <= pts[:, 1].min() and pts[:, 1].max() <= y1
    labels = [line.get_label() for line in ax.lines]
    path_line = ax.lines[labels.index("slider centroid path (planned)")]
    xy = np.column_stack([path_line.get_xdata(), path_line.get_ydata()])
    start, goal = real_plan.scenario.start, real_plan.scenario.goal
    np.testing.assert_allclose(xy[0], [start.x, start.y], atol=1e-9)
    np.testing.assert_allclose(xy[-1], [goal.x, goal.y], atol=1e-9)
    out = save_figure(fig, tmp_path / "plan.png", dpi=60)
    with Image.open(out) as image:
        width, height = fig.get_size_inches() * 60
        assert image.size == (round(width), round(height))
        colours = image.convert("RGB").getcolors(maxcolors=1 << 16)
    assert colours is None or len(colours) > 50  # drawn, not a blank canvas


def test_plot_plan_failed_plan_draws_the_scenario(real_plan: Plan) -> None:
    ax = plot_plan(_failed(real_plan))
    assert len(_obstacle_collection(ax).get_paths()) == 4
    assert ax.get_title().startswith("Plan failed (no_route)")


def test_plot_plan_rejects_bad_snapshot_count(real_plan: Plan) -> None:
    with pytest.raises(InvalidInputError, match=r"n_snapshots: expected an integer >= 1, got 0"):
        plot_plan(real_plan, new_figure()[1][0, 0], n_snapshots=0)


def test_plot_plan_profiles_axes_and_limits(real_plan: Plan, accel_plan: Plan, tmp_path: Path) -> None:
    fig = plot_plan_profiles(real_plan)
    assert len(fig.axes) == 7  # theta_s, c, theta_p | v_t, v_n, v_p, omega_p
    limits = sorted(
        float(np.asarray(line.get_ydata())[0])
        for ax in fig.axes
        for line in ax.get_lines()
        if line.get_color() == LIMIT_COLOR
    )
    lim = real_plan.scenario.pusher.limits
    expected = [
        -lim.max_speed,
        -lim.max_turn_rate,
        -0.5,
        0.0,
        0.5,
        lim.max_turn_rate,
        lim.max_speed,
    ]
    np.testing.assert_allclose(limits, sorted(expected))
    assert save_figure(fig, tmp_path / "profiles.png", dpi=60).stat().st_size > 10_000

    fig = plot_plan_profiles(accel_plan)
    assert len(fig.axes) == 9  # plus dv_p/dt and domega_p/dt
    accel_axes = fig.axes[-2:]
    levels = [
        sorted(float(np.asarray(line.get_ydata())[0]) for line in ax.get_lines()[1:]) for ax in accel_axes
    ]
    assert levels == [[-3000.0, 3000.0], [-900.0, 900.0]]
    # the panels plot the finite differences of the trajectory's v_p and omega_p
    traj = accel_plan.trajectory
    assert traj is not None
    np.testing.assert_allclose(
        np.asarray(accel_axes[0].get_lines()[0].get_ydata()), np.gradient(traj.v_p, traj.t)
    )
    assert save_figure(fig, tmp_path / "profiles_accel.png", dpi=60).read_bytes()[:8] == PNG_SIGNATURE


def test_plot_plan_profiles_requires_a_trajectory(real_plan: Plan) -> None:
    with pytest.raises(InvalidInputError, match=r"plot_plan_profiles: expected a plan with a trajectory"):
        plot_plan_profiles(_failed(real_plan))


def test_animate_plan_writes_a_small_gif(real_plan: Plan, tmp_path: Path) -> None:
    out = animate_plan(real_plan, tmp_path / "plan.gif")
    assert out == tmp_path / "plan.gif"
    size = out.stat().st_size
    assert 10_000 < size < 2_000_000
    with Image.open(out) as gif:
        assert gif.format == "GIF"
        # the iterator yields one image object, seeked: read each frame's delay as it comes
        durations = [frame.info["duration"] for frame in ImageSequence.Iterator(gif)]
    assert 20 <= len(durations) <= 120
    # T = 0.9 s is slowed down to the 4 s floor of the playback span, plus a 0.5 s hold
    assert real_plan.T < 4.0
    assert sum(durations) / 1000.0 == pytest.approx(4.5, abs=0.15)


def test_animate_plan_duration_and_frame_budget(real_plan: Plan, tmp_path: Path) -> None:
    out = animate_plan(real_plan, tmp_path / "short.gif", fps=10, duration=1.0, dpi=40, max_frames=30)
    with Image.open(out) as gif:
        durations = [frame.info["duration"] for frame in ImageSequence.Iterator(gif)]
    total = sum(durations) / 1000.0
    assert len(durations) <= 30
    assert total == pytest.approx(1.5, abs=0.15)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"path": "plan.png"}, r"path: expected a file name ending in \.gif, got 'plan\.png'"),
        ({"duration": 0.0}, r"duration: expected a number of seconds > 0, got 0\.0"),
        ({"duration": "4"}, r"duration: expected a number of seconds > 0, got '4'"),
        ({"fps": 0}, r"fps: expected an integer >= 1, got 0"),
        ({"max_frames": 3}, r"max_frames: expected an integer >= 4, got 3"),
    ],
)
def test_animate_plan_validation(
    real_plan: Plan, tmp_path: Path, kwargs: dict[str, object], message: str
) -> None:
    args: dict[str, object] = {"path": tmp_path / "x.gif", **kwargs}
    with pytest.raises(InvalidInputError, match=message):
        animate_plan(real_plan, **args)  # type: ignore[arg-type]
    assert not (tmp_path / "x.gif").exists()


def test_animate_plan_requires_a_trajectory(real_plan: Plan, tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError, match=r"animate_plan: expected a plan with a trajectory"):
        animate_plan(_failed(real_plan), tmp_path / "x.gif")
