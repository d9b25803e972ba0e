"""The record of executions: paths, tracking errors and commands against the plan."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidInputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

from .primitives import LIMIT_COLOR, draw_polygons, draw_slider

__all__ = ["plot_execution"]


def plot_execution(
    executions: Sequence[Any],
    obstacles: Iterable[Any] = (),
    fig: Figure | None = None,
    *,
    title: str | None = None,
) -> Figure:
    """Plan against executions: the slider's path in the plane, its deviation, the commands.

    Parameters
    ----------
    executions : sequence of Execution
        From :func:`flatpush.execution.execute` (e.g. open loop and closed loop on the same
        noise); all of the same plan. Each needs ``controller``, ``t``, ``slider``
        (true poses), ``commands``, ``contact``, ``planned`` and ``metrics``.
    obstacles : iterable of array_like, shape (k, 2)
        Polygons drawn under the paths [m].
    fig : matplotlib Figure, optional
        Target (cleared); a new figure without pyplot by default.
    title : str, optional
        Figure title.

    Returns
    -------
    Figure
        Left: the planned path (dashed), the executed slider paths, the final slider poses
        and contact losses (crosses). Right, against time: the distance to the planned
        path, and the commanded ``v_p`` and ``omega_p`` with the pusher's limits.

    Examples
    --------
    >>> from flatpush.execution import Reference, execute
    >>> from flatpush.model import SliderPusher
    >>> from flatpush.paths import example_path
    >>> from flatpush.limits import Limits
    >>> from flatpush.timing import trapezoidal_speed
    >>> p = example_path(1)
    >>> ref = Reference(SliderPusher(1.0, 1.0, 0.2), p, trapezoidal_speed(p, 20.0),
    ...                 Limits(2.0, 2.0), n_table=401)
    >>> runs = [execute(ref, "open_loop", rate=10.0), execute(ref, "flatness", rate=10.0)]
    >>> len(plot_execution(runs).axes)
    4
    """
    runs = list(executions)
    if not runs:
        raise InvalidInputError("executions: expected at least one execution to plot")
    if fig is None:
        from matplotlib.figure import Figure as _Figure

        fig = _Figure(figsize=(12.0, 6.2), layout="constrained")
    else:
        fig.clear()
    axd = fig.subplot_mosaic([["map", "dev"], ["map", "vp"], ["map", "om"]], width_ratios=[1.25, 1.0])
    ax = axd["map"]
    polys = list(obstacles)
    if polys:
        draw_polygons(polys, ax, facecolor="0.78", edgecolor="0.3", label="obstacle")
    motion = runs[0].planned
    model = motion.model
    planned = motion.poses[:, :2]
    ax.plot(planned[:, 0], planned[:, 1], "--", color="0.2", lw=1.4, label="plan", zorder=3)
    colors = ["tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange"]
    draw_slider(model, motion.poses[-1:, :3], ax, color="0.2", fill=0.0, linewidth=1.0, zorder=3)
    for i, run in enumerate(runs):
        color = colors[i % len(colors)]
        m = run.metrics
        label = (
            f"{run.controller}: final error {m.final_position_error:.3g} m, "
            f"max deviation {m.max_deviation:.3g} m"
        )
        xy = run.slider[:, :2]
        ax.plot(xy[:, 0], xy[:, 1], "-", color=color, lw=1.3, label=label, zorder=4)
        draw_slider(model, run.slider[-1:, :3], ax, color=color, fill=0.1, linewidth=1.0, zorder=4)
        contact = np.asarray(run.contact, dtype=np.float64)
        lost = np.flatnonzero(np.isnan(contact[1:]) & ~np.isnan(contact[:-1])) + 1
        if lost.size:
            ax.plot(xy[lost, 0], xy[lost, 1], "x", color=color, ms=7, mew=1.8, zorder=5)
        t = run.t
        axd["dev"].plot(t, motion.deviation(xy), color=color, lw=1.1, label=run.controller)
        axd["vp"].step(t, run.commands[:, 0], where="post", color=color, lw=1.0)
        axd["om"].step(t, run.commands[:, 1], where="post", color=color, lw=1.0)
    lim = motion.limits
    for key, bound in (("vp", lim.max_speed), ("om", lim.max_turn_rate)):
        for sign in (-1.0, 1.0) if key == "om" else (1.0,):
            axd[key].axhline(sign * bound, color=LIMIT_COLOR, lw=0.9, ls=":")
    axd["dev"].set_ylabel("distance to path [m]")
    axd["dev"].set_yscale("symlog", linthresh=1e-3)
    axd["dev"].legend(fontsize=8, loc="upper left")
    axd["vp"].set_ylabel("$v_p$ command [m/s]")
    axd["om"].set_ylabel(r"$\omega_p$ command [rad/s]")
    axd["om"].set_xlabel("time [s]")
    for key in ("dev", "vp", "om"):
        axd[key].grid(True, lw=0.4, alpha=0.5)
    ax.plot(*planned[0], "o", color="0.2", ms=5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=1, frameon=False)
    fig.suptitle(title or "plan vs execution (x: contact lost)")
    return fig
