"""The figures of the paper, sections 2 to 4.2 and the appendices, recomputed with flatpush.

:func:`make_figures` writes one PNG per figure (:data:`FIGURE_NAMES`):

``beta.png``
    beta_1 and beta_2 against the aspect ratio a/b, scaled by sqrt(ab), and their true
    ratio (correction 7: 1.067 for a square, up to 1.146 at a/b = 10, limit 2/sqrt(3)).
``open_loop.png``
    Open-loop pushing (paper Fig. ol): the pusher drives straight ahead at constant speed
    until contact is lost, for several a/b and initial contact offsets, with beta_1 (left)
    and beta_2 (right).
``example1_paths.png``, ``example1_states.png``
    Example 1: the three flat paths (a = b = 1, r = 0.2, T = 20 s) in theory beside a noisy
    open-loop simulation of their inputs, and their states and inputs against time.
``velocity_profiles.png``, ``velocity_profiles_states.png``
    Examples 2 and 3: the C3 figure-eight (correction 8) timed by its own coordinate and by
    constant, trapezoidal and curvature-dependent slider speed, all lasting the same T;
    states are warped aliases of each other, inputs are not.
``maxent.png``
    Appendix C: the MaxEnt pressures rho_1 and rho_2 (with correction 9).

Each ``figure_*`` function returns a matplotlib Figure built without pyplot; matplotlib is
only touched through :mod:`flatpush.plotting`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from . import plotting
from .errors import InvalidInputError
from .flatness import INPUT_NAMES
from .geometry import beta_limit_surface, beta_uniform
from .model import SliderPusher
from .paths import FlatPath, example_path, figure_eight_path
from .pressure import maxent_pressure
from .simulate import InputSignal, SimulationResult, simulate, simulate_pusher
from .timing import TimeLaw, constant_speed, curvature_speed, path_time, piecewise_z, trapezoidal_speed
from .trajectory import Trajectory, trajectory_from_path

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.figure import Figure

__all__ = [
    "FIGURE_NAMES",
    "figure_beta",
    "figure_example1_paths",
    "figure_example1_states",
    "figure_maxent",
    "figure_open_loop",
    "figure_velocity_profiles",
    "figure_velocity_profiles_states",
    "make_figures",
]

#: Example 1 of the paper: a = b = 1 m, r = 0.2 m, T = 20 s.
EXAMPLE1_MODEL = (1.0, 1.0, 0.2)
EXAMPLE1_T = 20.0
#: Noise of Example 1's open-loop check: sigma [m/s] on a grid of 250 intervals, fixed seed.
NOISE_SIGMA = 0.05
NOISE_INTERVALS = 250
NOISE_SEED = 20240611
#: Total time of the velocity-profile examples [s] and the curvature offset kappa_0 [1/m].
PROFILE_T = 30.0
PROFILE_KAPPA0 = 0.25

_BETA_LABELS = {
    "uniform": r"$\beta_1$ (least work)",
    "limit_surface": r"$\beta_2$ (limit surface)",
}
_PATH_COLORS = ("C0", "C1", "C2")
_PUSHER_COLOR = "0.3"


def _body_legend(extra: Sequence[tuple[Artist, str]] = ()) -> tuple[list[Artist], list[str]]:
    """Legend entries explaining the xy drawings of :func:`flatpush.plotting.draw_snapshots`."""
    entries = [
        plotting.legend_handle("slider centroid path", color="0.2"),
        plotting.legend_handle("pusher centre path", color=_PUSHER_COLOR, linestyle=":"),
        plotting.legend_handle("slider, to scale (later = darker)", color="0.2", fill=(0.2, 0.2, 0.2, 0.15)),
        plotting.legend_handle(
            "pusher disk, to scale, radius along its heading",
            color=_PUSHER_COLOR,
            marker="o",
            linestyle="none",
        ),
        *extra,
    ]
    return [h for h, _ in entries], [text for _, text in entries]


def _betas(ratio: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """beta_1 and beta_2 of unit-area rectangles (sqrt(ab) = 1) with ``a/b = ratio``."""
    a, b = np.sqrt(ratio), 1.0 / np.sqrt(ratio)
    b1 = np.array([beta_uniform(float(x), float(y)) for x, y in zip(a, b, strict=True)])
    b2 = np.array([beta_limit_surface(float(x), float(y)) for x, y in zip(a, b, strict=True)])
    return b1, b2


def figure_beta() -> Figure:
    """beta_1 and beta_2 against a/b, scaled by sqrt(ab), and their ratio (paper Fig. beta).

    Returns
    -------
    matplotlib.figure.Figure
    """
    ratio = np.logspace(-1.0, 1.0, 401)
    b1, b2 = _betas(ratio)
    fig, axes = plotting.new_figure(1, 2, figsize=(11.0, 4.2))
    ax0, ax1 = axes[0]
    ax0.plot(ratio, b1, color="C0", label=_BETA_LABELS["uniform"] + r": $\sqrt{(a^2+b^2)/12}$")
    ax0.plot(ratio, b2, color="C1", label=_BETA_LABELS["limit_surface"] + r": mean $\|q\|$")
    ax0.set_xscale("log")
    ax0.set_xlabel("aspect ratio $a/b$ [-]")
    ax0.set_ylabel(r"$\beta / \sqrt{ab}$ [-]")
    ax0.set_title("geometric factors, uniform pressure")
    ax0.grid(True, which="both", alpha=0.3)
    ax0.legend(fontsize="small")

    limit = 2.0 / np.sqrt(3.0)
    ax1.plot(ratio, b1 / b2, color="k", label=r"$\beta_1/\beta_2$")
    ax1.axhline(limit, color="C3", linestyle="--", label=rf"thin-rod limit $2/\sqrt{{3}} = {limit:.4f}$")
    ax1.axhline(1.2, color="0.5", linestyle=":", label=r"paper's text: $\approx 1.2$")
    marks = np.array([0.1, 1.0, 10.0])
    m1, m2 = _betas(marks)
    ax1.plot(marks, m1 / m2, "o", color="k", markersize=4)
    for x, value in zip(marks, m1 / m2, strict=True):
        ax1.annotate(
            f"{value:.3f}",
            (x, value),
            textcoords="offset points",
            xytext=(0, -14),
            ha="center",
            fontsize="small",
        )
    ax1.set_xscale("log")
    ax1.set_ylim(1.0, 1.25)
    ax1.set_xlabel("aspect ratio $a/b$ [-]")
    ax1.set_ylabel(r"$\beta_1 / \beta_2$ [-]")
    ax1.set_title(r"ratio: symmetric in $a/b \leftrightarrow b/a$")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize="small", loc="upper center")
    return fig


def _open_loop_rollout(model: SliderPusher, c0: float, x_offset: float, duration: float) -> SimulationResult:
    """Pusher heading along the slider's y-axis, driving straight at 1 m/s until contact is lost."""
    return simulate_pusher(
        model,
        [x_offset, 0.0, 0.0, c0],
        0.0,
        lambda t: [1.0, 0.0],
        (0.0, duration),
        t_eval=np.linspace(0.0, duration, 801),
    )


def figure_open_loop(
    ratios: Sequence[float] = (0.5, 1.0, 2.0),
    offsets: Sequence[float] = (0.05, 0.15, 0.3),
    pusher_radius: float = 0.1,
) -> Figure:
    """Open-loop pushing with beta_1 (left) and beta_2 (right) (paper Fig. ol).

    The slider has unit area (``a = sqrt(a/b)``, ``b = 1/sqrt(a/b)`` [m]) and starts at rest
    at heading 0; the pusher starts heading along the slider's y-axis (``theta_p0 =
    theta_s0``) and drives straight at constant speed, ``(v_p, omega_p) = (1 m/s, 0)``,
    until contact is lost (by the invariance of the driftless model the speed does not
    change the geometry). Each rollout is drawn from its own start, shifted along x.

    Parameters
    ----------
    ratios : sequence of float
        Aspect ratios a/b, one row each.
    offsets : sequence of float
        Initial contact offsets c_0 as fractions of a (each below 1/2).
    pusher_radius : float
        r [m].

    Returns
    -------
    matplotlib.figure.Figure
    """
    if any(not 0.0 <= f < 0.5 for f in offsets):
        raise InvalidInputError(f"offsets: expected fractions of a in [0, 0.5), got {list(offsets)}")
    spacing = 2.6
    fig, axes = plotting.new_figure(len(ratios), 2, figsize=(12.0, 3.6 * len(ratios)))
    for row, ratio in enumerate(ratios):
        a, b = float(np.sqrt(ratio)), float(1.0 / np.sqrt(ratio))
        row_axes = axes[row]
        for col, beta in enumerate(("uniform", "limit_surface")):
            ax = row_axes[col]
            model = SliderPusher(a, b, pusher_radius, beta=beta)
            for i, frac in enumerate(offsets):
                color = f"C{i}"
                res = _open_loop_rollout(model, frac * a, spacing * i, 6.0)
                idx = np.unique(np.append(plotting.snapshot_indices(res.t, 4), res.t.size - 1))
                plotting.draw_snapshots(
                    res,
                    model,
                    ax,
                    indices=idx,
                    color=color,
                    label=rf"$c_0 = {frac:g}\,a$",
                    pusher_color=_PUSHER_COLOR,
                )
                lost = res.status != "completed"
                end = res.states[-1]
                ax.plot(
                    end[0],
                    end[1],
                    marker="X" if lost else "o",
                    color="k",
                    markersize=7,
                    zorder=5,
                    linestyle="none",
                )
                ax.annotate(
                    f"t = {res.t_end:.2f} s",
                    (end[0], end[1]),
                    textcoords="offset points",
                    xytext=(6, 6),
                    fontsize="x-small",
                    bbox={"boxstyle": "round,pad=0.15", "facecolor": "white", "alpha": 0.75, "linewidth": 0},
                    zorder=6,
                )
            ax.set_title(
                rf"{_BETA_LABELS[beta]}, $\beta = {model.beta:.3f}$ m; $a/b = {ratio:g}$", fontsize="medium"
            )
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.grid(True, alpha=0.3)
        # same view for both models of a row
        x_lo = min(row_axes[k].dataLim.x0 for k in range(2))
        x_hi = max(row_axes[k].dataLim.x1 for k in range(2))
        y_lo = min(row_axes[k].dataLim.y0 for k in range(2))
        y_hi = max(row_axes[k].dataLim.y1 for k in range(2))
        for k in range(2):
            row_axes[k].set_xlim(x_lo - 0.2, x_hi + 0.2)
            row_axes[k].set_ylim(y_lo - 0.2, y_hi + 0.2)
            row_axes[k].set_aspect("equal", adjustable="box")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    body_handles, body_labels = _body_legend(
        [plotting.legend_handle("contact lost (time shown)", marker="X", linestyle="none")]
    )
    fig.legend(
        [*handles, *body_handles],
        [*labels, *body_labels],
        loc="outside lower center",
        ncols=4,
        fontsize="small",
    )
    fig.suptitle(
        r"Open-loop pushing: pusher drives straight at constant speed ($\omega_p = 0$) until contact is lost; "
        f"r = {pusher_radius:g} m, unit-area slider"
    )
    return fig


def _example1() -> tuple[SliderPusher, list[FlatPath], list[Trajectory]]:
    model = SliderPusher(*EXAMPLE1_MODEL, beta="uniform")
    paths = [example_path(k, EXAMPLE1_T) for k in (1, 2, 3)]
    trajs = [trajectory_from_path(model, p, path_time(p), n=4001) for p in paths]
    return model, paths, trajs


def _snapshot_times(T: float, closed: bool, n: int) -> NDArray[np.float64]:
    return np.linspace(0.0, T, n + 1)[:-1] if closed else np.linspace(0.0, T, n)


def _indices_at(t: NDArray[np.float64], times: NDArray[np.float64]) -> NDArray[np.intp]:
    keep = times <= t[-1] + 1e-9
    return np.asarray(np.clip(np.searchsorted(t, times[keep] - 1e-9), 0, t.size - 1), dtype=np.intp)


def figure_example1_paths(n_snapshots: int = 10) -> Figure:
    """Example 1: theoretical trajectories (left) and noisy open-loop simulations (right).

    The simulation integrates eq. (dk) from the flat inputs ``(v_t, v_n)``, sampled finely
    and held linearly, distorted by Gaussian white noise (sigma = 0.05 m/s, piecewise
    constant on 250 intervals, fixed seed), from the theoretical initial state; it stops if
    contact is lost.

    Returns
    -------
    matplotlib.figure.Figure
    """
    model, paths, trajs = _example1()
    fig, axes = plotting.new_figure(3, 2, figsize=(11.0, 13.0))
    any_loss = False
    for k, (path, traj) in enumerate(zip(paths, trajs, strict=True)):
        color = _PATH_COLORS[k]
        closed = bool(np.allclose(traj.states[0, :2], traj.states[-1, :2]))
        times = _snapshot_times(EXAMPLE1_T, closed, n_snapshots)
        ax_th, ax_sim = axes[k]
        plotting.draw_snapshots(
            traj,
            model,
            ax_th,
            indices=_indices_at(traj.t, times),
            color=color,
            pusher_color=_PUSHER_COLOR,
        )
        ax_th.set_title(
            rf"$\zeta_{k + 1}$: theory" + "\nstates from the flat maps, no simulation", fontsize="medium"
        )
        res = simulate(
            model,
            traj.slider_states[0],
            InputSignal.contact_from(traj),
            (0.0, EXAMPLE1_T),
            noise_sigma=NOISE_SIGMA,
            noise_intervals=NOISE_INTERVALS,
            seed=NOISE_SEED + k,
            rtol=1e-8,
            atol=1e-10,
        )
        plotting.draw_flat_path(path, ax_sim)
        plotting.draw_snapshots(
            res, model, ax_sim, indices=_indices_at(res.t, times), color=color, pusher_color=_PUSHER_COLOR
        )
        drift = float(
            np.hypot(*(res.states[-1, :2] - traj.states[_indices_at(traj.t, np.array([res.t_end]))[0], :2]))
        )
        if res.success:
            note = f"contact kept; end-point drift {drift:.2f} m"
        else:
            any_loss = True
            end = res.states[-1]
            ax_sim.plot(end[0], end[1], "X", color="k", markersize=9, zorder=6)
            note = f"contact lost at t = {res.t_end:.2f} s"
        ax_sim.set_title(
            rf"$\zeta_{k + 1}$: open-loop simulation, noise $\sigma = {NOISE_SIGMA:g}$ m/s" + "\n" + note,
            fontsize="medium",
        )
        for ax in (ax_th, ax_sim):
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.grid(True, alpha=0.3)
        lo = np.minimum(ax_th.dataLim.min, ax_sim.dataLim.min) - 0.3
        hi = np.maximum(ax_th.dataLim.max, ax_sim.dataLim.max) + 0.3
        for ax in (ax_th, ax_sim):
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal", adjustable="box")
    extra = [plotting.legend_handle("flat path (theory)", color="0.5", linestyle="--")]
    if any_loss:
        extra.append(plotting.legend_handle("contact lost", marker="X", linestyle="none"))
    handles, labels = _body_legend(extra)
    fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize="small")
    fig.suptitle(
        f"Example 1: a = b = {EXAMPLE1_MODEL[0]:g} m, r = {EXAMPLE1_MODEL[2]:g} m, T = {EXAMPLE1_T:g} s, "
        rf"$\beta_1 = {model.beta:.3f}$ m; {n_snapshots} snapshots equidistant in time"
    )
    return fig


def figure_example1_states() -> Figure:
    """Example 1: states (left) and inputs (right) of the three flat paths against time.

    Returns
    -------
    matplotlib.figure.Figure
    """
    model, _paths, trajs = _example1()
    fig, _ = plotting.new_figure(0, figsize=(12.0, 12.0))
    states = ("x_s", "y_s", "theta_s", "c", "x_p", "y_p", "theta_p")
    axes = plotting.profile_axes(fig, states, INPUT_NAMES)
    for k, traj in enumerate(trajs):
        plotting.plot_profiles(
            traj,
            model,
            None,
            axes,
            states=states,
            inputs=INPUT_NAMES,
            label=rf"$\zeta_{k + 1}$",
            color=_PATH_COLORS[k],
        )
    fig.suptitle(
        f"Example 1: a = b = {EXAMPLE1_MODEL[0]:g} m, r = {EXAMPLE1_MODEL[2]:g} m, "
        rf"$\beta_1 = {model.beta:.3f}$ m (dashed: contact bound $|c| \leq a/2$)"
    )
    return fig


def _profile_laws(path: FlatPath) -> list[tuple[str, TimeLaw]]:
    lo, hi = path.domain
    rate = (hi - lo) / PROFILE_T
    return [
        (r"original: $\tau$ uniform in t", piecewise_z([lo, hi], [rate**2, rate**2])),
        ("constant speed", constant_speed(path, T=PROFILE_T)),
        ("trapezoidal speed", trapezoidal_speed(path, PROFILE_T)),
        (
            rf"curvature-based, $\kappa_0 = {PROFILE_KAPPA0:g}$ 1/m",
            curvature_speed(path, PROFILE_T, PROFILE_KAPPA0),
        ),
    ]


def _velocity_profile_data() -> tuple[SliderPusher, FlatPath, list[tuple[str, TimeLaw, Trajectory]]]:
    model = SliderPusher(*EXAMPLE1_MODEL, beta="uniform")
    path = figure_eight_path()
    laws = _profile_laws(path)
    return model, path, [(name, law, trajectory_from_path(model, path, law, n=1201)) for name, law in laws]


def figure_velocity_profiles(n_snapshots: int = 16) -> Figure:
    """Velocity profiles on the figure-eight: snapshots equidistant in time (paper Fig. paths).

    Top: from left to right, the path timed by its own coordinate, by constant, trapezoidal
    and curvature-dependent slider speed, all lasting :data:`PROFILE_T`. Bottom: the time
    laws tau(t) and the slider speeds.

    Returns
    -------
    matplotlib.figure.Figure
    """
    model, path, data = _velocity_profile_data()
    fig, _ = plotting.new_figure(0, figsize=(18.0, 9.0))
    top, bottom = np.asarray(fig.subfigures(2, 1, height_ratios=[1.6, 1.0]), dtype=object).ravel()
    xy_axes = top.subplots(1, len(data), squeeze=False)[0]
    prof_axes = bottom.subplots(1, 2, squeeze=False)[0]
    times = np.linspace(0.0, PROFILE_T, n_snapshots)
    for k, (name, law, traj) in enumerate(data):
        ax = xy_axes[k]
        color = f"C{k}"
        plotting.draw_flat_path(path, ax, color="0.75", linestyle="-", linewidth=3.0)
        plotting.draw_snapshots(
            traj, model, ax, indices=_indices_at(traj.t, times), color=color, pusher_color=_PUSHER_COLOR
        )
        ax.plot(*traj.states[0, :2], "o", color="k", markersize=4, zorder=6)
        ax.set_title(name, fontsize="medium")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(True, alpha=0.3)
        tau = traj.tau if traj.tau is not None else law.tau(traj.t)
        prof_axes[0].plot(traj.t, tau, color=color, label=name)
        prof_axes[1].plot(traj.t, law.tau_dot(traj.t) * path.speed(tau), color=color, label=name)
    prof_axes[0].set_ylabel(r"path coordinate $\tau$ [-]")
    prof_axes[1].set_ylabel(r"slider speed $|\dot\zeta|$ [m/s]")
    for ax in prof_axes:
        ax.set_xlabel("t [s]")
        ax.grid(True, alpha=0.3)
    prof_axes[1].legend(fontsize="small")
    handles, labels = _body_legend(
        [
            plotting.legend_handle("flat path", color="0.75", linewidth=3.0),
            plotting.legend_handle("start", marker="o", linestyle="none", markersize=4.0),
        ]
    )
    top.legend(handles, labels, loc="outside lower center", ncols=6, fontsize="small")
    top.suptitle(
        "Path of the velocity-profile examples (correction 8: continuous, C3 B-spline fit), "
        f"T = {PROFILE_T:g} s for every law; {n_snapshots} snapshots equidistant in time"
    )
    return fig


def figure_velocity_profiles_states() -> Figure:
    """States (left) and inputs (right) of the velocity-profile examples (paper Fig. pathsV).

    Returns
    -------
    matplotlib.figure.Figure
    """
    model, _path, data = _velocity_profile_data()
    fig, _ = plotting.new_figure(0, figsize=(12.0, 10.0))
    states = ("x_s", "y_s", "theta_s", "c", "theta_p")
    axes = plotting.profile_axes(fig, states, INPUT_NAMES)
    for k, (name, _law, traj) in enumerate(data):
        plotting.plot_profiles(
            traj, model, {"c": None}, axes, states=states, inputs=INPUT_NAMES, label=name, color=f"C{k}"
        )
    fig.suptitle(
        "The same path under four time laws: the states are time-warped aliases, the inputs are not "
        f"(a = b = {EXAMPLE1_MODEL[0]:g} m, r = {EXAMPLE1_MODEL[2]:g} m, " + r"$\beta_1$)"
    )
    return fig


def figure_maxent(width: float = 1.0, length: float = 1.0) -> Figure:
    """The MaxEnt pressures rho_1 and rho_2 of appendix C, and their radial profiles.

    rho_1 ~ exp(-lambda ||q||^2) gives the least-work model the factor beta_2 of uniform
    pressure; rho_2 ~ exp(-lambda ||q||) gives the limit-surface model beta_1 (correction 9).

    Returns
    -------
    matplotlib.figure.Figure
    """
    a, b = width, length
    b1, b2 = beta_uniform(a, b), beta_limit_surface(a, b)
    rho1 = maxent_pressure(a, b, b2, "least_work")
    rho2 = maxent_pressure(a, b, b1, "limit_surface")
    fig, axes = plotting.new_figure(1, 3, figsize=(16.0, 4.8))
    plotting.plot_pressure(
        rho1,
        a,
        b,
        axes[0, 0],
        title=(
            r"$\rho_1 \propto \exp(-\lambda\|q\|^2)$, "
            rf"$\lambda = {rho1.lam:.3f}$ m$^{{-2}}$"
            "\n"
            rf"RMS radius $= \beta_2 = {b2:.4f}$ m"
        ),
    )
    plotting.plot_pressure(
        rho2,
        a,
        b,
        axes[0, 1],
        title=(
            r"$\rho_2 \propto \exp(-\lambda\|q\|)$, "
            rf"$\lambda = {rho2.lam:.3f}$ m$^{{-1}}$"
            "\n"
            rf"mean radius $= \beta_1 = {b1:.4f}$ m"
        ),
    )
    ax = axes[0, 2]
    uniform = 1.0 / (a * b)
    half_diag = 0.5 * float(np.hypot(a, b))
    s = np.linspace(0.0, half_diag, 300)
    direction = np.array([a, b]) / (2.0 * half_diag)
    for rho, name, color in ((rho1, r"$\rho_1$", "C0"), (rho2, r"$\rho_2$", "C1")):
        ax.plot(s, rho(s * direction[0], s * direction[1]) / (rho.force * uniform), color=color, label=name)
    ax.axhline(1.0, color="0.4", linestyle=":", label="uniform")
    for r_mark, text in ((0.5 * min(a, b), "nearest edge"), (half_diag, "corner")):
        ax.axvline(r_mark, color="0.6", linewidth=0.8)
        ax.annotate(
            text,
            (r_mark, 0.5),
            xytext=(-3, 0),
            textcoords="offset points",
            rotation=90,
            ha="right",
            va="center",
            fontsize="x-small",
            xycoords=("data", "axes fraction"),
        )
    ax.set_xlabel(r"distance from the centroid $\|q\|$ [m]")
    ax.set_ylabel(r"$\rho / (F/A)$ [-]")
    ax.set_title(r"radial profiles (both depend on $\|q\|$ only)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    fig.suptitle(f"MaxEnt pressure distributions, a = {a:g} m, b = {b:g} m (uniform pressure = 1)")
    return fig


_BUILDERS: dict[str, Callable[[], Figure]] = {
    "beta.png": figure_beta,
    "open_loop.png": figure_open_loop,
    "example1_paths.png": figure_example1_paths,
    "example1_states.png": figure_example1_states,
    "velocity_profiles.png": figure_velocity_profiles,
    "velocity_profiles_states.png": figure_velocity_profiles_states,
    "maxent.png": figure_maxent,
}

#: File names written by :func:`make_figures`, in order.
FIGURE_NAMES: tuple[str, ...] = tuple(_BUILDERS)


def make_figures(outdir: str | Path, names: Iterable[str] | None = None, dpi: int = 130) -> list[Path]:
    """Write the paper's figures as PNG files.

    Parameters
    ----------
    outdir : str or Path
        Output directory; created (with parents) if missing.
    names : iterable of str, optional
        Subset of :data:`FIGURE_NAMES` (with or without ``.png``); all by default.
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    list of Path
        The files written, in the order of :data:`FIGURE_NAMES`.

    Raises
    ------
    InvalidInputError
        If ``outdir`` exists and is not a directory, or a name is unknown.
    """
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"outdir: expected a directory, got the existing file {str(out)!r}")
    if names is None:
        wanted = list(FIGURE_NAMES)
    else:
        wanted = []
        for name in names:
            file = name if name.endswith(".png") else f"{name}.png"
            if file not in _BUILDERS:
                raise InvalidInputError(f"names: expected some of {list(FIGURE_NAMES)}, got {name!r}")
            wanted.append(file)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for file in FIGURE_NAMES:
        if file in wanted:
            written.append(plotting.save_figure(_BUILDERS[file](), out / file, dpi=dpi))
    return written
