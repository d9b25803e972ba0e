"""States and inputs against time, with their limits: any samples, and those of a plan."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError
from ..flatness import INPUT_NAMES, pusher_velocity
from ..model import SliderPusher

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure, FigureBase

    from ..planning.planner import Plan
    from ..trajectory import Trajectory
from .plan import _plan_trajectory
from .primitives import _LIMIT_GID, LIMIT_COLOR, QUANTITY_LABELS, LimitSpec, new_figure

__all__ = ["plot_plan_profiles", "plot_profiles", "profile_axes"]


def _rate(values: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Finite-difference rate of ``values`` over times ``t`` [per s], taken piece by piece
    between repeated times (where one segment of a plan ends and the next begins)."""
    out = np.zeros_like(values)
    cuts = np.flatnonzero(np.diff(t) <= 0.0) + 1
    for lo, hi in zip(np.r_[0, cuts], np.r_[cuts, t.size], strict=True):
        if hi - lo >= 2:
            out[lo:hi] = np.gradient(values[lo:hi], t[lo:hi])
    return out


def _limit_bounds(name: str, spec: LimitSpec) -> tuple[float | None, float | None]:
    if spec is None:
        return None, None
    if isinstance(spec, (int, float, np.integer, np.floating)) and not isinstance(spec, bool):
        bound = float(spec)
        if not bound >= 0:
            raise InvalidInputError(f"limits[{name!r}]: expected a bound >= 0, got {spec!r}")
        return -bound, bound
    if isinstance(spec, (tuple, list)) and len(spec) == 2:
        lo, hi = (None if v is None else float(v) for v in spec)
        if lo is not None and hi is not None and lo > hi:
            raise InvalidInputError(f"limits[{name!r}]: expected lo <= hi, got {spec!r}")
        return lo, hi
    raise InvalidInputError(
        f"limits[{name!r}]: expected a number (|x| <= bound), a pair (lo, hi) or None, got {spec!r}"
    )


def profile_axes(
    fig: FigureBase,
    states: Sequence[str] = ("theta_s", "c", "theta_p"),
    inputs: Sequence[str] = INPUT_NAMES,
) -> dict[str, Axes]:
    """Lay out one Axes per quantity: states in a left column, inputs in a right one.

    Parameters
    ----------
    fig : matplotlib Figure or SubFigure
    states, inputs : sequence of str
        Names from :data:`flatpush.flatness.STATE_NAMES` and
        :data:`flatpush.flatness.INPUT_NAMES`; either may be empty.

    Returns
    -------
    dict
        Name -> Axes; each column shares its time axis.

    Examples
    --------
    >>> fig, _ = new_figure(0)
    >>> sorted(profile_axes(fig, ["c"], ["v_p", "omega_p"]))
    ['c', 'omega_p', 'v_p']
    """
    for name in (*states, *inputs):
        if name not in QUANTITY_LABELS:
            raise InvalidInputError(
                f"quantities: expected names from {sorted(QUANTITY_LABELS)}, got {name!r}"
            )
    columns = [(title, list(names)) for title, names in (("states", states), ("inputs", inputs)) if names]
    if not columns:
        raise InvalidInputError("quantities: expected at least one state or input name")
    subfigs = np.atleast_1d(np.asarray(fig.subfigures(1, len(columns)), dtype=object))
    out: dict[str, Axes] = {}
    for sub, (title, names) in zip(subfigs, columns, strict=True):
        axs = sub.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
        sub.suptitle(title)
        for name, a in zip(names, axs, strict=True):
            out[name] = a
    return out


def plot_profiles(
    trajectory: Trajectory,
    model: SliderPusher,
    limits: Mapping[str, LimitSpec] | None = None,
    axes: Mapping[str, Axes] | Sequence[Axes] | None = None,
    *,
    states: Sequence[str] = ("theta_s", "c", "theta_p"),
    inputs: Sequence[str] = INPUT_NAMES,
    label: str | None = None,
    color: Any = None,
    linestyle: str = "-",
    linewidth: float = 1.4,
) -> dict[str, Axes]:
    """Plot states and inputs of a trajectory against time, with optional limit lines.

    Call it again with the returned axes to overlay further trajectories; limit lines are
    drawn once per Axes.

    Parameters
    ----------
    trajectory : Trajectory
    model : SliderPusher
        Supplies the contact range ``(c_min, c_max)`` (``|c| <= a/2`` for a rectangle),
        drawn on the ``c`` panel by default.
    limits : mapping, optional
        Quantity name -> bound: a number ``m`` for ``|x| <= m``, a pair ``(lo, hi)`` with
        either side None for a one-sided bound (e.g. ``{"v_n": (0, None)}``), or None to
        draw nothing (``{"c": None}`` hides the contact bound). Example for a planner:
        ``{"v_p": 20.0, "omega_p": 5.0, "v_n": (0.0, None)}``. Bounds on quantities that
        are not plotted are ignored.
    axes : mapping name -> Axes, or sequence of Axes, optional
        Where to plot (a sequence is matched to ``(*states, *inputs)``); by default a new
        pyplot figure laid out by :func:`profile_axes`.
    states, inputs : sequence of str
        Which quantities to plot (names of :data:`STATE_NAMES` and :data:`INPUT_NAMES`).
    label : str, optional
        Legend entry of this trajectory (the legend is on the first Axes).
    color, linestyle, linewidth
        Line style.

    Returns
    -------
    dict
        Name -> Axes.

    Examples
    --------
    >>> from flatpush import SliderPusher, example_path, path_time, trajectory_from_path
    >>> m = SliderPusher(1.0, 1.0, 0.2)
    >>> p = example_path(2)
    >>> traj = trajectory_from_path(m, p, path_time(p), n=201)
    >>> fig, _ = new_figure(0, figsize=(8, 6))
    >>> axes = plot_profiles(traj, m, {"v_p": 1.0}, profile_axes(fig), label="zeta_2")
    >>> sorted(float(line.get_ydata()[0]) for line in axes["c"].lines[1:])
    [-0.5, 0.5]
    """
    names = [*states, *inputs]
    for name in names:
        if name not in QUANTITY_LABELS:
            raise InvalidInputError(
                f"quantities: expected names from {sorted(QUANTITY_LABELS)}, got {name!r}"
            )
    bounds: dict[str, LimitSpec] = {"c": model.contact_range}
    if limits is not None:
        for name, spec in limits.items():
            if name not in QUANTITY_LABELS:
                raise InvalidInputError(
                    f"limits: expected names from {sorted(QUANTITY_LABELS)}, got {name!r}"
                )
            bounds[name] = spec
    if axes is None:
        import matplotlib.pyplot as plt

        rows = max(len(states), len(inputs))
        fig = plt.figure(figsize=(10.0, 1.5 * rows + 1.0), layout="constrained")
        ax_map = profile_axes(fig, states, inputs)
    elif isinstance(axes, Mapping):
        missing = [n for n in names if n not in axes]
        if missing:
            raise InvalidInputError(f"axes: expected an Axes for each of {names}, missing {missing}")
        ax_map = {n: axes[n] for n in names}
    else:
        seq = list(axes)
        if len(seq) != len(names):
            raise InvalidInputError(f"axes: expected {len(names)} Axes (one per quantity), got {len(seq)}")
        ax_map = dict(zip(names, seq, strict=True))
    t = trajectory.t
    drew_limit = False
    for name in names:
        ax = ax_map[name]
        values = getattr(trajectory, name)
        ax.plot(t, values, color=color, linestyle=linestyle, linewidth=linewidth, label=label)
        text, unit = QUANTITY_LABELS[name]
        ax.set_ylabel(f"{text} [{unit}]")
        ax.grid(True, alpha=0.3)
        lo, hi = _limit_bounds(name, bounds.get(name))
        if not any(line.get_gid() == _LIMIT_GID for line in ax.get_lines()):
            for level in (lo, hi):
                if level is not None:
                    ax.axhline(level, color=LIMIT_COLOR, linestyle="--", linewidth=1.0, gid=_LIMIT_GID)
        drew_limit = drew_limit or lo is not None or hi is not None
    # time labels on the lowest Axes of each column
    for column in (states, inputs):
        if column:
            ax_map[column[-1]].set_xlabel("t [s]")
    first = ax_map[names[0]]
    handles, labels = first.get_legend_handles_labels()
    if drew_limit:
        from matplotlib.lines import Line2D

        handles.append(Line2D([], [], color=LIMIT_COLOR, linestyle="--", linewidth=1.0))
        labels.append("limit")
    if labels:
        first.legend(handles, labels, fontsize="small", loc="best")
    return ax_map


def _peak_note(ax: Axes, text: str) -> None:
    # above the panel, where it cannot hide the curve running along a limit
    ax.set_title(text, loc="right", fontsize="x-small", pad=2.0)


def _contact_bound(plan: Plan, axes: Mapping[str, Axes]) -> str:
    """Draw each push's contact range over its span and shade the transits; the text of
    the contact bound for the title."""
    model = plan.scenario.body_model()
    if not plan.segments:
        lo, hi = model.contact_range
        return f"|c| ≤ a/2 = {hi:g} m" if lo == -hi else f"{lo:g} ≤ c ≤ {hi:g} m"
    shape = plan.scenario.slider.shape
    for seg in plan.segments:
        if seg.kind == "push":
            f = shape.face(seg.face)
            axes["c"].hlines(
                [f.c_min, f.c_max], seg.t_start, seg.t_end, colors=LIMIT_COLOR, linestyles="--", linewidth=1.0
            )
        else:
            for other in axes.values():
                other.axvspan(seg.t_start, seg.t_end, color="0.85", alpha=0.5, lw=0, zorder=0)
    return "c within the pushed face, grey: transits"


def _contact_peak(c: NDArray[np.float64], contact_range: tuple[float, float]) -> str:
    """How near ``c`` comes to the ends of its range: the larger share of either end."""
    lo, hi = contact_range
    if lo == -hi:
        return _abs_peak("c", "m", c, hi)
    share = max(float(np.max(c)) / hi, float(np.min(c)) / lo)
    return f"c in [{float(np.min(c)):.4g}, {float(np.max(c)):.4g}] m = {100.0 * share:.1f} % of the way to its ends"


def _abs_peak(name: str, unit: str, values: NDArray[np.float64], bound: float | None) -> str:
    peak = float(np.nanmax(np.abs(values)))
    if bound is None:
        return f"max |{name}| = {peak:.4g} {unit} (no limit)"
    return f"max |{name}| = {peak:.4g} {unit} = {100.0 * peak / bound:.1f} % of {bound:g}"


def plot_plan_profiles(plan: Plan, fig: Figure | None = None) -> Figure:
    """States, inputs and pusher accelerations of a plan against time, with the limits.

    Left column: theta_s, c (within the face's contact range) and theta_p. Middle column: v_t, v_n
    (``v_n >= 0``, the slider is pushed, never pulled), v_p (``|v_p| <=`` max_speed) and
    omega_p (``|omega_p| <=`` max_turn_rate). When the scenario bounds the pusher's
    accelerations (max_accel or max_angular_accel), a right column shows dv_p/dt and
    domega_p/dt, the finite differences (:func:`numpy.gradient`) of the sampled v_p and
    omega_p, with those bounds. Limits are dashed red lines; each limited panel notes the
    peak as a fraction of its bound.

    Parameters
    ----------
    plan : Plan
        A plan with a trajectory.
    fig : matplotlib Figure, optional
        An empty figure to draw into; by default a new one (without pyplot).

    Returns
    -------
    matplotlib.figure.Figure
        With 7 Axes, or 9 with the acceleration panels.

    Raises
    ------
    InvalidInputError
        If the plan has no trajectory.

    Examples
    --------
    >>> from flatpush.planning.planner import Plan
    >>> from flatpush.scenario import default_scenario
    >>> plot_plan_profiles(Plan(False, "no_route", "no route", float("inf"), default_scenario()))
    Traceback (most recent call last):
        ...
    flatpush.errors.InvalidInputError: plot_plan_profiles: expected a plan with a trajectory, got one with status 'no_route' (no route)
    """
    traj = _plan_trajectory(plan, "plot_plan_profiles")
    model = plan.scenario.body_model()
    lim = plan.scenario.pusher.limits
    accel = lim.max_accel is not None or lim.max_angular_accel is not None
    states, inputs = ("theta_s", "c", "theta_p"), INPUT_NAMES
    if fig is None:
        fig, _ = new_figure(0, figsize=(15.0 if accel else 11.0, 8.0))
    if accel:
        left, right = np.asarray(fig.subfigures(1, 2, width_ratios=[2.0, 1.0]), dtype=object).ravel()
        axes = profile_axes(left, states, inputs)
    else:
        axes = profile_axes(fig, states, inputs)
    holonomic = lim.is_holonomic  # no heading: theta_p, omega_p are its velocity's direction and turn
    turn_bound = None if holonomic else lim.max_turn_rate
    limits: dict[str, LimitSpec] = {"v_p": lim.max_speed, "omega_p": turn_bound, "v_n": (0.0, None)}
    if plan.segments:  # each push's own face range, drawn over its span below
        limits["c"] = None
    plot_profiles(traj, model, limits, axes, states=states, inputs=inputs, color="C0")
    contact = _contact_bound(plan, axes)
    legend = axes[states[0]].get_legend()
    if legend is not None:  # a lone "limit" entry on an unlimited panel: the title explains the dashes
        legend.remove()
    if plan.segments:
        _peak_note(axes["c"], _abs_peak("c", "m", traj.c, None))
    else:
        _peak_note(axes["c"], _contact_peak(traj.c, model.contact_range))
    _peak_note(axes["v_p"], _abs_peak("v_p", "m/s", traj.v_p, lim.max_speed))
    _peak_note(axes["omega_p"], _abs_peak("ω_p", "rad/s", traj.omega_p, turn_bound))
    _peak_note(axes["v_n"], f"min v_n = {float(np.min(traj.v_n)):.3g} m/s (limit ≥ 0)")
    span = (float(traj.t[0]), float(traj.t[-1]))
    for ax in axes.values():
        ax.set_xlim(*span)
    if accel:
        # rows aligned with the inputs column; the two panels take the top two rows
        grid = right.add_gridspec(len(inputs), 1)
        ax_dv = right.add_subplot(grid[0, 0])
        ax_dw = right.add_subplot(grid[1, 0], sharex=ax_dv)
        right.suptitle("pusher accelerations (finite differences)")
        t = traj.t
        panels = [
            (ax_dv, _rate(traj.v_p, t), lim.max_accel, r"$\dot v_p$", "m/s²", "dv_p/dt"),
            (ax_dw, _rate(traj.omega_p, t), lim.max_angular_accel, r"$\dot\omega_p$", "rad/s²", "dω_p/dt"),
        ]
        if holonomic:  # the whole acceleration vector is limited, its tangential part shown below
            velocity = pusher_velocity(traj.v_p, traj.states[:, 6])
            vector = np.hypot(_rate(velocity[:, 0], t), _rate(velocity[:, 1], t))
            panels = [
                (ax_dv, vector, lim.max_accel, r"$|a_p|$", "m/s²", "a_p"),
                (ax_dw, _rate(traj.v_p, t), None, r"$\dot v_p$", "m/s²", "dv_p/dt"),
            ]
        for ax, values, bound, text, unit, name in panels:
            ax.plot(t, values, color="C0", linewidth=1.4)
            ax.set_ylabel(f"{text} [{unit}]")
            ax.grid(True, alpha=0.3)
            ax.set_xlim(*span)
            if bound is not None:
                for level in (bound,) if holonomic else (-bound, bound):
                    ax.axhline(level, color=LIMIT_COLOR, linestyle="--", linewidth=1.0, gid=_LIMIT_GID)
            _peak_note(ax, _abs_peak(name, unit, values, bound))
        ax_dv.tick_params(labelbottom=False)
        ax_dw.set_xlabel("t [s]")
        right.text(
            0.08,
            0.42,
            f"Finite differences (numpy.gradient) of {'the velocity and v_p' if holonomic else 'v_p and ω_p'}\n"
            f"at the {t.size} samples of the trajectory (Δt = {traj.T / max(t.size - 1, 1):.3g} s).\n"
            "The planner bounds them on its timing grid;\n"
            "jumps mark switches between active limits.",
            fontsize="small",
            va="top",
            color="0.25",
        )
    bounds = [f"|v_p| ≤ {lim.max_speed:g} m/s", contact, "v_n ≥ 0"]
    if not holonomic:
        bounds.insert(1, f"|ω_p| ≤ {lim.max_turn_rate:g} rad/s")
    if lim.max_accel is not None:
        bounds.append(
            f"|a_p| ≤ {lim.max_accel:g} m/s²" if holonomic else f"|dv_p/dt| ≤ {lim.max_accel:g} m/s²"
        )
    if lim.max_angular_accel is not None:
        bounds.append(f"|dω_p/dt| ≤ {lim.max_angular_accel:g} rad/s²")
    status = "" if plan.success else f" [{plan.status}]"
    fig.suptitle(
        f"Plan profiles{status}: T = {plan.T:.4g} s, {plan.extent}\ndashed red: limits ({', '.join(bounds)})"
    )
    return fig
