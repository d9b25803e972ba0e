"""The scene of a plan: obstacles, workspace, start and goal, the initial guess and the
path, with the slider and pusher along it."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .._validate import check_int
from ..errors import InvalidInputError
from ..model import SliderPusher

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes

    from ..planning.planner import Plan
    from ..trajectory import Trajectory
from .primitives import (
    _equal_aspect,
    _rgba,
    draw_faces,
    draw_flat_path,
    draw_polygons,
    draw_pusher,
    draw_slider,
    legend_handle,
    new_figure,
    snapshot_indices,
)

__all__ = ["OBSTACLE_GID", "plot_plan"]

_SLIDER_COLOR = "C0"


_PUSHER_COLOR = "C3"


_INITIAL_COLOR = "0.45"


_START_COLOR = "tab:green"


_GOAL_COLOR = "tab:purple"


_WORKSPACE_COLOR = "0.2"


#: gid of the obstacle collection drawn by :func:`plot_plan` and :func:`animate_plan`.
OBSTACLE_GID = "flatpush-obstacles"


def _plan_trajectory(plan: Plan, who: str) -> Trajectory:
    if plan.trajectory is None:
        raise InvalidInputError(
            f"{who}: expected a plan with a trajectory, got one with status '{plan.status}' ({plan.message})"
        )
    return plan.trajectory


def _heading_vector(heading: float) -> NDArray[np.float64]:
    # the paper's heading: the body y-axis, (-sin theta, cos theta)
    return np.array([-np.sin(heading), np.cos(heading)])


def _draw_scene(ax: Axes, plan: Plan, model: SliderPusher, *, numbers: bool = True) -> None:
    """Obstacles (numbered by index), workspace boundary, start and goal with their headings."""
    from matplotlib.patches import Rectangle

    scenario = plan.scenario
    if scenario.obstacles:
        before = len(ax.collections)
        draw_polygons(
            scenario.obstacles,
            ax,
            facecolor="0.72",
            edgecolor="0.25",
            label="obstacle (number: its index)" if numbers else "obstacle",
            zorder=1.0,
        )
        for coll in ax.collections[before:]:
            coll.set_gid(OBSTACLE_GID)
        if numbers:
            import shapely
            from shapely.ops import polylabel

            for i, vertices in enumerate(scenario.obstacles):
                poly = shapely.Polygon(vertices)
                spot = poly.centroid
                if not poly.contains(spot):  # e.g. an L-shape: the pole of inaccessibility
                    spot = polylabel(poly, tolerance=1e-3 * max(poly.length, 1e-9))
                ax.text(
                    spot.x,
                    spot.y,
                    str(i),
                    ha="center",
                    va="center",
                    fontsize="small",
                    fontweight="bold",
                    color="0.15",
                    zorder=1.1,
                )
    ws = scenario.workspace
    if ws is not None:
        ax.add_patch(
            Rectangle(
                (ws.xmin, ws.ymin),
                ws.xmax - ws.xmin,
                ws.ymax - ws.ymin,
                fill=False,
                edgecolor=_WORKSPACE_COLOR,
                linestyle="-.",
                linewidth=1.2,
                label="workspace boundary",
                zorder=1.0,
            )
        )
    reach = max(model.width, model.length)
    for name, pose, color, marker in (
        ("start", scenario.start, _START_COLOR, "o"),
        ("goal", scenario.goal, _GOAL_COLOR, "*"),
    ):
        note = "heading free" if pose.heading is None else "arrow: fixed heading"
        ax.plot(
            pose.x,
            pose.y,
            marker=marker,
            markersize=11 if marker == "*" else 8,
            linestyle="none",
            color=color,
            markeredgecolor="k",
            markeredgewidth=0.6,
            label=f"{name} ({note})",
            zorder=6.0,
        )
        if pose.heading is not None:
            tip = pose.position + reach * _heading_vector(pose.heading)
            ax.annotate(
                "",
                xy=(float(tip[0]), float(tip[1])),
                xytext=(pose.x, pose.y),
                arrowprops={
                    "arrowstyle": "-|>",
                    "color": color,
                    "linewidth": 1.8,
                    "shrinkA": 0,
                    "shrinkB": 0,
                },
                zorder=6.0,
            )
            ax.update_datalim([tip])


def _scene_limits(
    plan: Plan, model: SliderPusher, margin: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Lower-left and upper-right corners [m] of everything a plan drawing shows."""
    scenario = plan.scenario
    pts = [scenario.start.position[None, :], scenario.goal.position[None, :]]
    for pose in (scenario.start, scenario.goal):  # heading arrows, as drawn by _draw_scene
        if pose.heading is not None:
            tip = pose.position + max(model.width, model.length) * _heading_vector(pose.heading)
            pts.append(tip[None, :])
    pts.extend(np.asarray(v, dtype=np.float64) for v in scenario.obstacles)
    ws = scenario.workspace
    if ws is not None:
        pts.append(np.array([[ws.xmin, ws.ymin], [ws.xmax, ws.ymax]]))
    reach = max(model.circumradius, model.alpha + model.pusher_radius)
    if plan.trajectory is not None:
        xy = plan.trajectory.states[:, :2]
        pts.extend([xy - reach, xy + reach])
    for path in (plan.path, plan.initial_path):
        if path is not None:
            pts.append(path(np.linspace(*path.domain, 200)))
    allpts = np.concatenate(pts)
    return allpts.min(axis=0) - margin, allpts.max(axis=0) + margin


def _default_snapshot_count(plan: Plan, model: SliderPusher) -> int:
    length = plan.path_length
    if not np.isfinite(length):
        return 8
    return int(np.clip(round(length / (1.2 * max(model.width, model.length))), 6, 24))


def plot_plan(plan: Plan, ax: Axes | None = None, *, n_snapshots: int | None = None) -> Axes:
    """Draw a plan in the plane, after the paper's Fig. flatPathOpt.

    Shows the obstacles (filled, numbered by their index in ``scenario.obstacles``, as in
    the planner's messages), the workspace boundary if any, start and goal (with an arrow
    along a fixed heading), the initial guess of step 1 (dashed), the planned path, which
    the slider's centroid follows (by default the joint stage's), and the path of the
    pusher's centre (dotted). The slider rectangle and the pusher disk are drawn to scale at times
    equidistant on ``[0, T]`` (earlier ones lighter), so their spacing shows the timing of
    step 2: close together where the push is slow.

    Parameters
    ----------
    plan : Plan
        From :func:`flatpush.planning.planner.plan`. A failed plan is drawn with whatever
        it holds (at least the scenario) and its status in the title.
    ax : matplotlib Axes, optional
        Target. By default a new figure (without pyplot) sized to the scene, so that
        repeated calls do not draw over each other; get it with ``ax.get_figure()``.
    n_snapshots : int, optional
        Number of body snapshots; by default about one per 1.2 slider lengths of path,
        between 6 and 24.

    Returns
    -------
    Axes
        Equal aspect, axes in metres, legend outside on the right.

    Examples
    --------
    >>> from flatpush.planning.planner import Plan
    >>> from flatpush.scenario import default_scenario
    >>> failed = Plan(False, "no_route", "no route", float("inf"), default_scenario())
    >>> ax = plot_plan(failed)
    >>> len([c for c in ax.collections if c.get_gid() == OBSTACLE_GID][0].get_paths())
    4
    """
    model = plan.scenario.body_model()
    if ax is None:
        ax = _scene_axes(plan, model)
    _draw_scene(ax, plan, model)
    if plan.initial_path is not None:
        draw_flat_path(
            plan.initial_path,
            ax,
            color=_INITIAL_COLOR,
            linestyle="--",
            linewidth=1.1,
            label="initial guess (start of step 1)",
        )
    if plan.path is not None:
        draw_flat_path(
            plan.path,
            ax,
            color=_SLIDER_COLOR,
            linestyle="-",
            linewidth=1.6,
            label="slider centroid path (planned)",
            zorder=2.6,
        )
    extra: list[tuple[Artist, str]] = []
    subtitle = ""
    if plan.trajectory is not None:
        extra, subtitle = _draw_motion(ax, plan, model, n_snapshots)
    handles, labels = ax.get_legend_handles_labels()
    ax.set_title(_plan_title(plan) + subtitle, fontsize="medium")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    _equal_aspect(ax)
    ax.legend(
        handles + [h for h, _ in extra],
        labels + [text for _, text in extra],
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        borderaxespad=0.0,
        fontsize="small",
    )
    return ax


def _scene_axes(plan: Plan, model: SliderPusher) -> Axes:
    """New axes (without pyplot) on a figure sized to the plan's scene, with room for the
    legend on the right."""
    lo, hi = _scene_limits(plan, model, 0.3)
    w, h = np.maximum(hi - lo, 1e-6)
    side = 6.5 if w >= h else 7.5
    ax_w, ax_h = (side, side * h / w) if w >= h else (side * w / h, side)
    _, axes = new_figure(
        1, 1, figsize=(float(np.clip(ax_w, 2.5, 9.0)) + 3.8, float(np.clip(ax_h, 2.5, 9.0)) + 1.3)
    )
    return axes[0, 0]


def _draw_motion(
    ax: Axes, plan: Plan, model: SliderPusher, n_snapshots: int | None
) -> tuple[list[tuple[Artist, str]], str]:
    """The pusher's path (its transits dashed) and the bodies at times equidistant on
    [0, T]: the legend entries of the bodies, and the title's line on the snapshots."""
    traj = plan.trajectory
    assert traj is not None
    moving = traj.faces < 0
    ax.plot(
        np.where(moving, np.nan, traj.x_p),
        np.where(moving, np.nan, traj.y_p),
        color=_PUSHER_COLOR,
        linestyle=":",
        linewidth=1.3,
        label="pusher centre path",
        zorder=2.6,
    )
    if np.any(moving):
        ax.plot(
            np.where(moving, traj.x_p, np.nan),
            np.where(moving, traj.y_p, np.nan),
            color=_PUSHER_COLOR,
            linestyle="--",
            linewidth=1.0,
            alpha=0.7,
            label="pusher transit (slider at rest)",
            zorder=2.6,
        )
    k = (
        check_int("n_snapshots", n_snapshots, 1)
        if n_snapshots is not None
        else _default_snapshot_count(plan, model)
    )
    idx = snapshot_indices(traj.t, k)
    alpha = np.linspace(0.35, 1.0, idx.size) if idx.size > 1 else np.ones(1)
    draw_slider(model, traj.states[idx], ax, color=_SLIDER_COLOR, alpha=alpha)
    draw_pusher(model, traj.states[idx], ax, headings=traj.theta_p[idx], color=_PUSHER_COLOR, alpha=alpha)
    if plan.segments:
        draw_faces(
            plan.scenario.slider.shape,
            traj.states[idx],
            traj.faces[idx],
            ax,
            color=_SLIDER_COLOR,
            alpha=alpha,
        )
    bodies = [
        legend_handle(
            f"slider to scale, {idx.size} times equidistant\n(later = darker; closer = slower)",
            color=_SLIDER_COLOR,
            fill=_rgba(_SLIDER_COLOR, 0.2, 1)[0],
        ),
        legend_handle(
            "pusher disk to scale,\nradius along its heading",
            color=_PUSHER_COLOR,
            marker="o",
            linestyle="none",
        ),
    ]
    dt = traj.T / (idx.size - 1) if idx.size > 1 else 0.0
    return bodies, f"\n{idx.size} snapshots equidistant in time, every {dt:.3g} s"


def _plan_title(plan: Plan) -> str:
    """The plot's title: T and what the plan covers, or why it failed."""
    if plan.success:
        return f"Plan: T = {plan.T:.4g} s, {plan.extent}"
    message = plan.message if len(plan.message) <= 70 else plan.message[:67] + "..."
    title = f"Plan failed ({plan.status}): {message}"
    if np.isfinite(plan.T):
        title += f"\nT = {plan.T:.4g} s, {plan.extent}"
    return title
