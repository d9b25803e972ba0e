"""The animation of a plan as a GIF, drawn frame by frame without pyplot."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .._validate import _is_real_scalar, check_int
from ..errors import InvalidInputError

if TYPE_CHECKING:
    from ..model import SliderPusher
    from ..planning.planner import Plan
    from ..trajectory import Trajectory
from .plan import _PUSHER_COLOR, _SLIDER_COLOR, _draw_scene, _plan_trajectory, _scene_limits
from .primitives import draw_pusher, draw_slider

__all__ = ["ANIMATION_SPAN", "animate_plan"]

#: Default playback span of :func:`animate_plan` [s]: plans shorter or longer are rescaled.
ANIMATION_SPAN = (4.0, 8.0)


def _playback(T: float, play: float, fps: int, budget: int) -> tuple[int, int, int, str]:
    """How a motion of ``T`` [s] plays in ``play`` [s] at up to ``fps`` frames a second and
    ``budget`` frames: the frame rate used, the frames of the motion and of the final hold
    (about half a second), and the pace shown in the title."""
    # PillowWriter gives each frame int(1000 / fps) ms and the GIF stores whole centiseconds
    hold_s = 0.5
    used = max(1, min(fps, 50, int((budget - 1) / (play + hold_s))))
    delay = (1000 // used) // 10  # frame delay [cs]
    n_hold = max(1, round(100.0 * hold_s / delay))
    n_motion = max(2, min(budget - n_hold, round(100.0 * play / delay) + 1))
    shown = (n_motion - 1) * delay / 100.0  # playback time of the motion [s]
    speed = T / shown if shown > 0 else 1.0
    if abs(speed - 1.0) < 0.02:
        pace = "real time (1×)"
    elif speed < 1.0:
        pace = f"slow motion: {speed:.2g}× real time"
    else:
        pace = f"fast forward: {speed:.2g}× real time"
    return used, n_motion, n_hold, pace


def _outlines_and_marks(
    plan: Plan, model: SliderPusher, traj: Trajectory, frames: NDArray[np.float64], times: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The slider's outline in each frame, shape (F, n, 2), and its mark, shape (F, 2, 2):
    a line from the centroid to the front, or for a plan with face switches the face in
    contact (none in a transit)."""
    corners = model.outline_at(frames[:, 0], frames[:, 1], frames[:, 2])
    heads = np.column_stack([-np.sin(frames[:, 2]), np.cos(frames[:, 2])])
    marks = np.stack([frames[:, :2], frames[:, :2] + 0.5 * model.length * heads], axis=1)
    if plan.segments:
        k = traj.faces[np.clip(np.searchsorted(traj.t, times, side="right") - 1, 0, traj.t.size - 1)]
        rows, first = np.arange(frames.shape[0]), np.maximum(k, 0)
        edges = np.stack([corners[rows, first], corners[rows, (first + 1) % corners.shape[1]]], axis=1)
        marks = np.where((k >= 0)[:, None, None], edges, np.nan)
    return corners, marks


def animate_plan(
    plan: Plan,
    path: str | Path,
    fps: int = 20,
    duration: float | None = None,
    *,
    dpi: int = 80,
    max_frames: int = 120,
) -> Path:
    """Write a GIF of the push: slider and pusher, to scale, moving along the plan.

    Obstacles, workspace, start and goal are drawn as in :func:`plot_plan`, with the
    planned path faint and the path travelled so far solid (the pusher's dotted). The
    title carries a clock, ``t = 0.53 s / T = 0.90 s``, and the playback speed.

    Plans lasting between 4 and 8 s (:data:`ANIMATION_SPAN`) play in real time; shorter
    ones are slowed down to 4 s, longer ones sped up to 8 s, unless ``duration`` is given.
    The last frame is held for about half a second before the GIF loops.

    Parameters
    ----------
    plan : Plan
        A plan with a trajectory.
    path : str or Path
        Output file, ending in ``.gif``; its directory must exist.
    fps : int
        Wanted frame rate [1/s], at most 50; lowered when ``max_frames`` would be
        exceeded. GIF frame delays are whole centiseconds, so the rate shown is
        ``100 / floor(100 / fps)`` (20 stays 20, 14 becomes 14.3); the playback speed
        in the title is computed from the delays actually written.
    duration : float, optional
        Playback time of the motion [s], > 0 (e.g. ``plan.T`` for real time).
    dpi : int
        Resolution of the frames [dots per inch]; the figure is about 5 inches wide.
    max_frames : int
        Most frames rendered, hold included (>= 4); bounds file size and writing time.

    Returns
    -------
    Path
        The GIF written.

    Raises
    ------
    InvalidInputError
        If the plan has no trajectory, or an argument is out of range.

    Notes
    -----
    Frames are rendered offscreen with the Agg canvas and collected by
    :class:`matplotlib.animation.PillowWriter`; no pyplot state is touched.

    Examples
    --------
    >>> from flatpush.planning.planner import Plan
    >>> from flatpush.scenario import default_scenario
    >>> animate_plan(Plan(False, "no_route", "no route", float("inf"), default_scenario()), "x.gif")
    Traceback (most recent call last):
        ...
    flatpush.errors.InvalidInputError: animate_plan: expected a plan with a trajectory, got one with status 'no_route' (no route)
    """
    import math

    from matplotlib.animation import PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    traj = _plan_trajectory(plan, "animate_plan")
    out = Path(path)
    if out.suffix.lower() != ".gif":
        raise InvalidInputError(f"path: expected a file name ending in .gif, got {str(out)!r}")
    rate = check_int("fps", fps, 1)
    dots = check_int("dpi", dpi, 10)
    budget = check_int("max_frames", max_frames, 4)
    T = traj.T
    if duration is None:
        play = float(np.clip(T, *ANIMATION_SPAN)) if T > 0 else ANIMATION_SPAN[0]
    else:
        play = float(duration) if _is_real_scalar(duration) else float("nan")
        if not (math.isfinite(play) and play > 0):
            raise InvalidInputError(f"duration: expected a number of seconds > 0, got {duration!r}")
    used, n_motion, n_hold, pace = _playback(T, play, rate, budget)
    times = np.linspace(float(traj.t[0]), float(traj.t[-1]), n_motion)
    cols = [np.interp(times, traj.t, traj.states[:, j]) for j in range(traj.states.shape[1])]
    frames = np.column_stack(cols)

    model = plan.scenario.body_model()
    lo, hi = _scene_limits(plan, model, 0.3)
    w, h = np.maximum(hi - lo, 1e-6)
    side = 5.0 if w >= h else 5.5
    size = (side, max(2.5, side * h / w)) if w >= h else (max(3.5, side * w / h), side)
    fig = Figure(figsize=(size[0], size[1] + 0.6), dpi=dots, layout="constrained")
    ax = fig.add_subplot()
    _draw_scene(ax, plan, model, numbers=True)
    xs, ys = traj.x_s, traj.y_s
    ax.plot(xs, ys, color="0.6", linestyle="--", linewidth=0.9, zorder=1.5)
    (trail,) = ax.plot([], [], color=_SLIDER_COLOR, linewidth=1.6, zorder=2.5)
    (pusher_trail,) = ax.plot([], [], color=_PUSHER_COLOR, linestyle=":", linewidth=1.2, zorder=2.5)
    # the bodies: draw_slider adds (outline, front mark), draw_pusher adds (disk, heading)
    first = len(ax.collections)
    draw_slider(model, frames[:1], ax, color=_SLIDER_COLOR, fill=0.3, zorder=3.0)
    draw_pusher(model, frames[:1], ax, headings=frames[:1, 6], color=_PUSHER_COLOR, zorder=3.5)
    outline, front, disk, heading = ax.collections[first : first + 4]
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.tick_params(labelsize="small")
    title = ax.set_title("", fontsize="small", family="monospace")
    # the clock: a figure text put where the title was laid out (an Axes title would move
    # once the axis is hidden for the frames)
    clock = fig.text(0.5, 1.0, "", ha="center", va="bottom", fontsize="small", family="monospace")

    corners, marks = _outlines_and_marks(plan, model, traj, frames, times)
    centres = frames[:, 4:6]
    reach = model.pusher_radius if model.pusher_radius > 0 else 0.1 * model.length
    tips = centres + reach * np.column_stack([-np.sin(frames[:, 6]), np.cos(frames[:, 6])])
    k_trail = np.searchsorted(traj.t, times, side="right")

    def update(i: int) -> None:
        outline.set_verts([corners[i]])  # type: ignore[attr-defined]
        front.set_segments([marks[i]])  # type: ignore[attr-defined]
        disk.set_offsets(centres[i : i + 1])
        heading.set_segments([np.stack([centres[i], tips[i]])])  # type: ignore[attr-defined]
        k = int(k_trail[i])
        trail.set_data(np.append(xs[:k], frames[i, 0]), np.append(ys[:k], frames[i, 1]))
        pusher_trail.set_data(np.append(traj.x_p[:k], centres[i, 0]), np.append(traj.y_p[:k], centres[i, 1]))
        text = f"t = {times[i] - times[0]:5.2f} s / T = {T:.2f} s\n{pace}"
        title.set_text(text)
        clock.set_text(text)

    update(n_motion - 1)  # the widest clock text, for the layout
    # freeze the layout so that the changing title cannot move the axes between frames
    fig.draw_without_rendering()
    fig.set_layout_engine(None)  # None, not "none": savefig then draws each frame once
    spot = fig.transFigure.inverted().transform(title.get_window_extent().p0)
    clock.set_y(float(spot[1]))
    clock.set_x(float(ax.get_position().x0 + 0.5 * ax.get_position().width))
    # render the static scene once and show it as a figure image behind the moving bodies:
    # each frame then draws a few artists instead of the whole scene with its ticks
    moving = {trail, pusher_trail, outline, front, disk, heading}
    for artist in (*moving, clock, title):
        artist.set_visible(False)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    background = np.array(canvas.buffer_rgba())
    for artist in ax.get_children():
        artist.set_visible(artist in moving)
    fig.figimage(background, xo=0, yo=0, origin="upper", zorder=-1.0)
    clock.set_visible(True)
    update(0)
    writer = PillowWriter(fps=used)
    with writer.saving(fig, str(out), dpi=dots):
        for i in range(n_motion):
            update(i)
            writer.grab_frame()
        for _ in range(n_hold):
            writer.grab_frame()
    return out
