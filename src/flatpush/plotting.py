"""Drawing helpers: the one module of flatpush that imports matplotlib.

matplotlib is imported inside the functions, so ``import flatpush`` stays light and no
backend is chosen at import time (set ``MPLBACKEND=Agg`` or call ``matplotlib.use`` before
plotting on a headless machine). Each helper draws on the Axes it is given, or on the
current Axes when ``ax`` is None, and returns that Axes; none of them calls ``plt.show()``.
The drawings of a whole plan (:func:`plot_plan`, :func:`plot_plan_profiles`,
:func:`animate_plan`) make a figure of their own, without pyplot, when given none.

Units follow the rest of flatpush: lengths in metres, angles in radians, times in seconds.
Shapes are drawn to scale: the slider as its rectangle ``a x b`` at the pose
``(x_s, y_s, theta_s)`` (heading of the body y-axis, the direction of pushing), the pusher
as a disk of radius ``r`` centred at :meth:`flatpush.model.SliderPusher.pusher_position`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ._validate import _is_real_scalar, check_int
from .errors import InvalidInputError
from .flatness import INPUT_NAMES, STATE_NAMES
from .geometry import slider_outline
from .model import SliderPusher

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure, FigureBase
    from matplotlib.typing import LineStyleType

    from .paths import FlatPath
    from .planning.planner import Plan
    from .trajectory import Trajectory

__all__ = [
    "ANIMATION_SPAN",
    "LIMIT_COLOR",
    "OBSTACLE_GID",
    "QUANTITY_LABELS",
    "animate_plan",
    "draw_flat_path",
    "draw_polygons",
    "draw_pusher",
    "draw_slider",
    "draw_snapshots",
    "legend_handle",
    "new_figure",
    "plot_plan",
    "plot_plan_profiles",
    "plot_pressure",
    "plot_profiles",
    "profile_axes",
    "save_figure",
    "snapshot_indices",
]

#: Axis label and unit of every state and input name.
QUANTITY_LABELS: dict[str, tuple[str, str]] = {
    "x_s": (r"$x_s$", "m"),
    "y_s": (r"$y_s$", "m"),
    "theta_s": (r"$\theta_s$", "rad"),
    "c": (r"$c$", "m"),
    "x_p": (r"$x_p$", "m"),
    "y_p": (r"$y_p$", "m"),
    "theta_p": (r"$\theta_p$", "rad"),
    "v_t": (r"$v_t$", "m/s"),
    "v_n": (r"$v_n$", "m/s"),
    "v_p": (r"$v_p$", "m/s"),
    "omega_p": (r"$\omega_p$", "rad/s"),
}

#: Colour of the limit lines drawn by :func:`plot_profiles`.
LIMIT_COLOR = "#b2182b"
_LIMIT_GID = "flatpush-limit"

LimitSpec = float | tuple[float | None, float | None] | None


class StateSamples(Protocol):
    """Anything with sample times and a state array, e.g. a Trajectory or SimulationResult."""

    @property
    def t(self) -> NDArray[np.float64]:
        """Sample times [s], shape (n,)."""

    @property
    def states(self) -> NDArray[np.float64]:
        """States, shape (n, m) with ``m >= 4``; the first four are ``(x_s, y_s, theta_s, c)``."""


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.gca()


def _figure_of(ax: Axes) -> FigureBase:
    fig = ax.get_figure()
    if fig is None:
        raise InvalidInputError("ax: expected an Axes that belongs to a figure")
    return fig


def _rgba(color: Any, alpha: npt.ArrayLike, n: int) -> NDArray[np.float64]:
    from matplotlib.colors import to_rgba

    out = np.tile(np.asarray(to_rgba(color), dtype=np.float64), (n, 1))
    out[:, 3] = np.broadcast_to(np.asarray(alpha, dtype=np.float64), (n,))
    return out


def _rows(name: str, values: npt.ArrayLike, min_cols: int) -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] < min_cols:
        raise InvalidInputError(f"{name}: expected shape (..., >= {min_cols}), got {arr.shape}")
    return arr.reshape(-1, arr.shape[-1])


def _equal_aspect(ax: Axes) -> None:
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")


def new_figure(
    nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] = (6.4, 4.8), **subplot_kw: Any
) -> tuple[Figure, NDArray[Any]]:
    """A figure with a grid of Axes, independent of pyplot (no backend state, no show).

    Parameters
    ----------
    nrows, ncols : int
        Grid of Axes; ``nrows=0`` gives a blank figure (e.g. for :func:`profile_axes`).
    figsize : (float, float)
        Size [inch].
    **subplot_kw
        Passed to :meth:`matplotlib.figure.Figure.subplots` (e.g. ``sharex=True``).

    Returns
    -------
    fig : matplotlib.figure.Figure
        With the constrained layout engine.
    axes : ndarray of Axes, shape (nrows, ncols)

    Examples
    --------
    >>> fig, axes = new_figure(1, 2, figsize=(6, 3))
    >>> axes.shape
    (1, 2)
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    rows, cols = check_int("nrows", nrows, 0), check_int("ncols", ncols, 1)
    if rows == 0:
        return fig, np.empty((0, cols), dtype=object)
    axes = fig.subplots(rows, cols, squeeze=False, **subplot_kw)
    return fig, np.asarray(axes, dtype=object)


def save_figure(fig: Figure, path: str | Path, dpi: int = 130) -> Path:
    """Write a figure to ``path`` (format from the suffix) and return the path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or Path
        Output file; its directory must exist.
    dpi : int
        Resolution [dots per inch].
    """
    out = Path(path)
    fig.savefig(out, dpi=dpi)
    return out


def draw_slider(
    model: SliderPusher,
    poses: npt.ArrayLike,
    ax: Axes | None = None,
    *,
    color: Any = "C0",
    alpha: npt.ArrayLike = 1.0,
    fill: float = 0.15,
    linewidth: float = 1.2,
    mark_front: bool = True,
    label: str | None = None,
    zorder: float = 2.0,
) -> Axes:
    """Draw the slider rectangle, to scale, at one or more poses.

    Parameters
    ----------
    model : SliderPusher
        Supplies the width a and length b [m].
    poses : array_like, shape (..., >= 3)
        ``(x_s, y_s, theta_s)`` [m, m, rad] in the first three columns (further columns,
        e.g. ``c``, are ignored), so a state array can be passed as is.
    ax : matplotlib Axes, optional
        Target; the current Axes by default.
    color : color
        Edge colour; the face is the same colour with opacity ``fill * alpha``.
    alpha : float or array_like, shape (n,)
        Opacity of each outline, e.g. rising along a trajectory to show the order in time.
    fill : float
        Face opacity relative to the edge, in [0, 1].
    linewidth : float
        Edge width [pt].
    mark_front : bool
        Draw a line from the centroid to the middle of the front face (body +y), which
        shows the heading even for a square slider.
    label : str, optional
        Legend entry.
    zorder : float
        Drawing order.

    Returns
    -------
    Axes

    Examples
    --------
    >>> from flatpush import SliderPusher
    >>> ax = new_figure()[1][0, 0]
    >>> ax = draw_slider(SliderPusher(1.0, 0.5, 0.1), [[0, 0, 0], [2, 1, 0.5]])
    >>> len(ax.collections)
    2
    """
    from matplotlib.collections import LineCollection, PolyCollection

    ax = _axes(ax)
    pose = _rows("poses", poses, 3)
    n = pose.shape[0]
    corners = slider_outline(pose[:, 0], pose[:, 1], pose[:, 2], model.width, model.length)
    edge = _rgba(color, alpha, n)
    face = edge.copy()
    face[:, 3] *= fill
    polys = PolyCollection(
        list(corners), facecolors=face, edgecolors=edge, linewidths=linewidth, zorder=zorder, label=label
    )
    ax.add_collection(polys, autolim=False)
    ax.update_datalim(corners.reshape(-1, 2))
    if mark_front:
        heading = np.column_stack([-np.sin(pose[:, 2]), np.cos(pose[:, 2])])
        centre = pose[:, :2]
        front = centre + 0.5 * model.length * heading
        segs = np.stack([centre, front], axis=1)
        ax.add_collection(
            LineCollection(list(segs), colors=edge, linewidths=0.8 * linewidth, zorder=zorder), autolim=False
        )
    _equal_aspect(ax)
    return ax


def draw_pusher(
    model: SliderPusher,
    states: npt.ArrayLike,
    ax: Axes | None = None,
    *,
    headings: npt.ArrayLike | None = None,
    color: Any = "C3",
    alpha: npt.ArrayLike = 1.0,
    fill: float = 0.45,
    linewidth: float = 1.0,
    label: str | None = None,
    zorder: float = 3.0,
) -> Axes:
    """Draw the pusher disk, to scale, where it touches the slider.

    Parameters
    ----------
    model : SliderPusher
        Supplies the radius r and the contact geometry.
    states : array_like, shape (..., >= 4)
        ``(x_s, y_s, theta_s, c)`` in the first four columns; the disk is centred at
        ``p_s + R(theta_s) (c, -(b/2 + r))`` (:meth:`SliderPusher.pusher_position`).
    ax : matplotlib Axes, optional
        Target; the current Axes by default.
    headings : array_like, shape (n,), optional
        Pusher headings theta_p [rad]; if given, a radius is drawn along the pusher's
        direction of motion (its body y-axis, ``(-sin theta_p, cos theta_p)``).
    color : color
        Edge colour; the face uses opacity ``fill * alpha``.
    alpha : float or array_like, shape (n,)
        Opacity of each disk.
    fill : float
        Face opacity relative to the edge.
    linewidth : float
        Edge width [pt].
    label : str, optional
        Legend entry.
    zorder : float
        Drawing order.

    Returns
    -------
    Axes

    Notes
    -----
    A pusher of radius 0 is drawn as a dot.

    Examples
    --------
    >>> from flatpush import SliderPusher
    >>> ax = new_figure()[1][0, 0]
    >>> ax = draw_pusher(SliderPusher(1.0, 1.0, 0.2), [0.0, 0.0, 0.0, 0.1], ax)
    >>> np.round(ax.collections[0].get_offsets(), 3).tolist()
    [[0.1, -0.7]]
    """
    from matplotlib.collections import EllipseCollection, LineCollection

    ax = _axes(ax)
    x = _rows("states", states, 4)
    centres = model.pusher_position(x[:, :4])
    n = centres.shape[0]
    r = model.pusher_radius
    edge = _rgba(color, alpha, n)
    face = edge.copy()
    face[:, 3] *= fill
    if r > 0:
        diam = np.full(n, 2.0 * r)
        disks = EllipseCollection(
            diam,
            diam,
            np.zeros(n),
            units="xy",
            offsets=centres,
            offset_transform=ax.transData,
            facecolors=face,
            edgecolors=edge,
            linewidths=linewidth,
            zorder=zorder,
            label=label,
        )
        ax.add_collection(disks, autolim=False)
        ax.update_datalim(np.concatenate([centres - r, centres + r]))
    else:
        ax.scatter(centres[:, 0], centres[:, 1], s=12, c=edge, zorder=zorder, label=label)
        ax.update_datalim(centres)
    if headings is not None:
        th = np.broadcast_to(np.asarray(headings, dtype=np.float64).ravel(), (n,))
        reach = r if r > 0 else 0.1 * model.length
        tip = centres + reach * np.column_stack([-np.sin(th), np.cos(th)])
        segs = np.stack([centres, tip], axis=1)
        ax.add_collection(LineCollection(list(segs), colors=edge, linewidths=linewidth, zorder=zorder))
    _equal_aspect(ax)
    return ax


def draw_polygons(
    polygons: Iterable[Any],
    ax: Axes | None = None,
    *,
    facecolor: Any = "0.75",
    edgecolor: Any = "0.25",
    alpha: float = 1.0,
    hatch: str | None = None,
    label: str | None = "obstacle",
    zorder: float = 1.0,
) -> Axes:
    """Draw filled polygons, e.g. obstacles.

    Parameters
    ----------
    polygons : iterable
        Each an array_like of vertices, shape (k, 2) [m], or a shapely Polygon (its
        exterior ring is drawn).
    ax : matplotlib Axes, optional
        Target; the current Axes by default.
    facecolor, edgecolor : color
    alpha : float
        Opacity.
    hatch : str, optional
        matplotlib hatch pattern, e.g. ``'//'``.
    label : str, optional
        One legend entry for all polygons.
    zorder : float
        Drawing order (below sliders by default).

    Returns
    -------
    Axes

    Examples
    --------
    >>> ax = new_figure()[1][0, 0]
    >>> ax = draw_polygons([[(0, 0), (1, 0), (1, 1)], [(2, 0), (3, 0), (3, 1), (2, 1)]], ax)
    >>> len(ax.collections[0].get_paths())
    2
    """
    from matplotlib.collections import PolyCollection

    ax = _axes(ax)
    verts: list[NDArray[np.float64]] = []
    for i, poly in enumerate(polygons):
        exterior = getattr(poly, "exterior", None)
        pts = np.asarray(exterior.coords if exterior is not None else poly, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
            raise InvalidInputError(f"polygons[{i}]: expected vertices of shape (k >= 3, 2), got {pts.shape}")
        verts.append(pts)
    if verts:
        coll = PolyCollection(
            verts,
            facecolors=facecolor,
            edgecolors=edgecolor,
            alpha=alpha,
            hatch=hatch,
            zorder=zorder,
            label=label,
        )
        ax.add_collection(coll, autolim=False)
        ax.update_datalim(np.concatenate(verts))
    _equal_aspect(ax)
    return ax


def legend_handle(
    label: str,
    *,
    color: Any = "k",
    linestyle: LineStyleType = "-",
    linewidth: float = 1.3,
    marker: str | None = None,
    markersize: float = 7.0,
    fill: Any = None,
) -> tuple[Artist, str]:
    """A legend entry for artists that carry no label themselves (proxy artist).

    Parameters
    ----------
    label : str
        Legend text.
    color : color
        Line, marker edge or patch edge colour.
    linestyle : str
        Line style; ``'none'`` for a marker alone.
    linewidth : float
        [pt]
    marker : str, optional
        matplotlib marker, e.g. ``'X'`` or ``'o'``.
    markersize : float
        [pt]
    fill : color, optional
        If given, the entry is a patch with this face colour (e.g. for outlines).

    Returns
    -------
    handle : matplotlib Artist
        Not added to any Axes.
    label : str

    Examples
    --------
    >>> handle, text = legend_handle("contact lost", marker="X", linestyle="none")
    >>> handle.get_marker(), text
    ('X', 'contact lost')
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if fill is not None:
        return Patch(facecolor=fill, edgecolor=color, linestyle=linestyle), label
    handle = Line2D(
        [],
        [],
        color=color,
        linestyle=linestyle,
        linewidth=linewidth,
        marker=marker or "",
        markersize=markersize,
        markerfacecolor=color,
    )
    return handle, label


def draw_flat_path(
    path: FlatPath,
    ax: Axes | None = None,
    *,
    n: int = 400,
    color: Any = "0.5",
    linestyle: str = "--",
    linewidth: float = 1.0,
    label: str | None = None,
    zorder: float = 1.5,
) -> Axes:
    """Draw the geometry of a flat path zeta(tau) [m] over its whole domain.

    Parameters
    ----------
    path : FlatPath
    ax : matplotlib Axes, optional
    n : int
        Number of samples, equidistant in tau.
    color, linestyle, linewidth, label, zorder
        Line style.

    Returns
    -------
    Axes
    """
    ax = _axes(ax)
    pts = path(np.linspace(*path.domain, check_int("n", n, 2)))
    ax.plot(
        pts[:, 0],
        pts[:, 1],
        color=color,
        linestyle=linestyle,
        linewidth=linewidth,
        label=label,
        zorder=zorder,
    )
    _equal_aspect(ax)
    return ax


def snapshot_indices(t: npt.ArrayLike, n_snapshots: int, t_end: float | None = None) -> NDArray[np.intp]:
    """Indices of the samples nearest to ``n_snapshots`` times equidistant on ``[t_0, t_end]``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Non-decreasing sample times [s].
    n_snapshots : int
        Number of snapshots, >= 1 (a single one is taken at the start).
    t_end : float, optional
        Last snapshot time [s]; the last sample time by default.

    Returns
    -------
    ndarray of int, shape (n_snapshots,)

    Examples
    --------
    >>> snapshot_indices(np.linspace(0.0, 10.0, 101), 3).tolist()
    [0, 50, 100]
    """
    times = np.asarray(t, dtype=np.float64)
    k = check_int("n_snapshots", n_snapshots, 1)
    if times.ndim != 1 or times.size < 1:
        raise InvalidInputError("t: expected a non-empty 1-D array of sample times")
    end = float(times[-1]) if t_end is None else float(t_end)
    wanted = np.linspace(float(times[0]), end, k) if k > 1 else times[:1]
    idx = np.clip(np.searchsorted(times, wanted), 1, times.size - 1) if times.size > 1 else np.zeros(k, int)
    if times.size > 1:
        left_closer = np.abs(wanted - times[idx - 1]) <= np.abs(times[idx] - wanted)
        idx = np.where(left_closer, idx - 1, idx)
    return np.asarray(idx, dtype=np.intp)


def _pusher_headings(states: NDArray[np.float64]) -> NDArray[np.float64] | None:
    # Trajectory: (x_s, y_s, theta_s, c, x_p, y_p, theta_p); pusher-driven rollout: 5 columns
    if states.shape[1] == len(STATE_NAMES):
        return states[:, STATE_NAMES.index("theta_p")]
    if states.shape[1] == 5:
        return states[:, 4]
    return None


def draw_snapshots(
    result: StateSamples,
    model: SliderPusher,
    ax: Axes | None = None,
    *,
    indices: npt.ArrayLike | None = None,
    n_snapshots: int = 8,
    color: Any = "C0",
    pusher_color: Any = "C3",
    fade: bool = True,
    trace: bool = True,
    label: str | None = None,
    pusher_label: str | None = None,
) -> Axes:
    """Draw a trajectory: the traces of slider and pusher, and both bodies at some samples.

    Parameters
    ----------
    result : Trajectory or SimulationResult
        Anything with ``t`` (n,) and ``states`` (n, >= 4) whose first four columns are
        ``(x_s, y_s, theta_s, c)``. The pusher heading is taken from a Trajectory's
        ``theta_p`` column or from a pusher-driven rollout's fifth column, if present.
    model : SliderPusher
    ax : matplotlib Axes, optional
    indices : array_like of int, optional
        Samples to draw the bodies at; by default the samples nearest to ``n_snapshots``
        times equidistant on the trajectory's time span (so the spacing shows the speed).
    n_snapshots : int
        Number of snapshots when ``indices`` is not given.
    color, pusher_color : color
        Colours of slider and pusher.
    fade : bool
        Draw earlier snapshots lighter.
    trace : bool
        Draw the path of the slider's centroid (solid) and of the pusher's centre (dotted).
    label, pusher_label : str, optional
        Legend entries of the slider and pusher traces (or outlines, without traces).

    Returns
    -------
    Axes

    Examples
    --------
    >>> from flatpush import SliderPusher, example_path, path_time, trajectory_from_path
    >>> m = SliderPusher(1.0, 1.0, 0.2)
    >>> p = example_path(1)
    >>> ax = draw_snapshots(trajectory_from_path(m, p, path_time(p), n=201), m, new_figure()[1][0, 0])
    >>> len(ax.lines)
    2
    """
    ax = _axes(ax)
    t = np.asarray(result.t, dtype=np.float64)
    x = _rows("result.states", result.states, 4)
    if t.shape != (x.shape[0],):
        raise InvalidInputError(f"result: expected one time per state row, got {t.shape} and {x.shape}")
    if indices is None:
        idx = snapshot_indices(t, n_snapshots)
    else:
        idx = np.asarray(indices, dtype=np.intp).ravel()
        if idx.size and (idx.min() < -x.shape[0] or idx.max() >= x.shape[0]):
            raise InvalidInputError(
                f"indices: expected sample indices in [0, {x.shape[0]}), got {idx.tolist()}"
            )
    alpha = np.linspace(0.3, 1.0, idx.size) if fade and idx.size > 1 else np.ones(idx.size)
    if trace:
        ax.plot(x[:, 0], x[:, 1], color=color, linewidth=1.3, label=label, zorder=2.5)
        pp = model.pusher_position(x[:, :4])
        ax.plot(
            pp[:, 0],
            pp[:, 1],
            color=pusher_color,
            linewidth=1.0,
            linestyle=":",
            label=pusher_label,
            zorder=2.5,
        )
    headings = _pusher_headings(x)
    draw_slider(model, x[idx], ax, color=color, alpha=alpha, label=None if trace else label)
    draw_pusher(
        model,
        x[idx],
        ax,
        headings=None if headings is None else headings[idx],
        color=pusher_color,
        alpha=alpha,
        label=None if trace else pusher_label,
    )
    return ax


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
        Supplies the contact bound ``|c| <= a/2``, drawn on the ``c`` panel by default.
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
    bounds: dict[str, LimitSpec] = {"c": model.contact_limit}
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


def plot_pressure(
    pressure: Any,
    width: float,
    length: float,
    ax: Axes | None = None,
    *,
    n: int = 201,
    cmap: str = "RdBu_r",
    levels: int = 9,
    colorbar: bool = True,
    title: str | None = None,
) -> Axes:
    """Image of a pressure distribution over the slider, relative to uniform pressure.

    Parameters
    ----------
    pressure : callable
        ``pressure(qx, qy)`` in body-frame coordinates [m], vectorised (e.g. a
        :class:`flatpush.pressure.MaxEntPressure`).
    width, length : float
        Side lengths a and b [m].
    ax : matplotlib Axes, optional
    n : int
        Grid cells per side.
    cmap : str
        Diverging colormap, centred on 1 (uniform pressure).
    levels : int
        Number of contour lines.
    colorbar : bool
        Add a colorbar.
    title : str, optional

    Returns
    -------
    Axes

    Notes
    -----
    The pressure is divided by its mean over the rectangle, ``F/A``; a value of 1 is the
    uniform pressure, above 1 the slider bears more than its share.

    Examples
    --------
    >>> ax = plot_pressure(lambda x, y: 1.0 + x * 0, 1.0, 2.0, new_figure()[1][0, 0], n=11)
    >>> ax.get_xlabel()
    '$q_x$ [m]'
    """
    from matplotlib.colors import Normalize, TwoSlopeNorm

    ax = _axes(ax)
    k = check_int("n", n, 2)
    a, b = float(width), float(length)
    qx = (np.arange(k) + 0.5) / k * a - 0.5 * a
    qy = (np.arange(k) + 0.5) / k * b - 0.5 * b
    gx, gy = np.meshgrid(qx, qy)
    values = np.asarray(pressure(gx, gy), dtype=np.float64) * np.ones_like(gx)
    mean = float(values.mean())
    if not np.all(np.isfinite(values)) or mean <= 0:
        raise InvalidInputError("pressure: expected finite values >= 0 with a positive mean")
    rel = values / mean
    lo, hi = float(rel.min()), float(rel.max())
    norm: Normalize = TwoSlopeNorm(1.0, lo, hi) if lo < 1.0 < hi else Normalize(lo, hi)
    extent = (-0.5 * a, 0.5 * a, -0.5 * b, 0.5 * b)
    image = ax.imshow(rel, origin="lower", extent=extent, cmap=cmap, norm=norm, interpolation="bilinear")
    if hi - lo > 1e-12:
        lines = ax.contour(gx, gy, rel, levels=levels, colors="k", linewidths=0.6, alpha=0.7)
        ax.clabel(lines, fontsize="x-small", fmt="%.2f")
    ax.set_xlabel("$q_x$ [m]")
    ax.set_ylabel("$q_y$ [m]")
    ax.set_aspect("equal")
    if title is not None:
        ax.set_title(title)
    if colorbar:
        _figure_of(ax).colorbar(image, ax=ax, label=r"$\rho / (F/A)$ [-]")
    return ax


# --------------------------------------------------------------------------------------
# plans of flatpush.planning: the scene, the profiles and an animation
# --------------------------------------------------------------------------------------

_SLIDER_COLOR = "C0"
_PUSHER_COLOR = "C3"
_INITIAL_COLOR = "0.45"
_START_COLOR = "tab:green"
_GOAL_COLOR = "tab:purple"
_WORKSPACE_COLOR = "0.2"
#: gid of the obstacle collection drawn by :func:`plot_plan` and :func:`animate_plan`.
OBSTACLE_GID = "flatpush-obstacles"
#: Default playback span of :func:`animate_plan` [s]: plans shorter or longer are rescaled.
ANIMATION_SPAN = (4.0, 8.0)


def _plan_trajectory(plan: Plan, who: str) -> Trajectory:
    if plan.trajectory is None:
        raise InvalidInputError(
            f"{who}: expected a plan with a trajectory, got one with status {plan.status!r} ({plan.message})"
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
    reach = max(float(np.hypot(0.5 * model.width, 0.5 * model.length)), model.alpha + model.pusher_radius)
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
    along a fixed heading), the initial guess of step 1 (dashed), the shortest path of
    step 1, which the slider's centroid follows, and the path of the pusher's centre
    (dotted). The slider rectangle and the pusher disk are drawn to scale at times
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
    >>> from flatpush.planning.scenario import default_scenario
    >>> failed = Plan(False, "no_route", "no route", float("inf"), default_scenario())
    >>> ax = plot_plan(failed)
    >>> len([c for c in ax.collections if c.get_gid() == OBSTACLE_GID][0].get_paths())
    4
    """
    model = plan.scenario.model()
    if ax is None:
        lo, hi = _scene_limits(plan, model, 0.3)
        w, h = np.maximum(hi - lo, 1e-6)
        side = 6.5 if w >= h else 7.5
        ax_w, ax_h = (side, side * h / w) if w >= h else (side * w / h, side)
        _, axes = new_figure(
            1, 1, figsize=(float(np.clip(ax_w, 2.5, 9.0)) + 3.8, float(np.clip(ax_h, 2.5, 9.0)) + 1.3)
        )
        ax = axes[0, 0]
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
            label="shortest path = slider centroid (step 1)",
            zorder=2.6,
        )
    handles, labels = ax.get_legend_handles_labels()
    subtitle = ""
    traj = plan.trajectory
    if traj is not None:
        ax.plot(
            traj.x_p,
            traj.y_p,
            color=_PUSHER_COLOR,
            linestyle=":",
            linewidth=1.3,
            label="pusher centre path",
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
        handles, labels = ax.get_legend_handles_labels()
        for handle, text in (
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
        ):
            handles.append(handle)
            labels.append(text)
        dt = traj.T / (idx.size - 1) if idx.size > 1 else 0.0
        subtitle = f"\n{idx.size} snapshots equidistant in time, every {dt:.3g} s"
    if plan.success:
        title = f"Plan: T = {plan.T:.4g} s, path length {plan.path_length:.3f} m"
    else:
        message = plan.message if len(plan.message) <= 70 else plan.message[:67] + "..."
        title = f"Plan failed ({plan.status}): {message}"
        if np.isfinite(plan.T):
            title += f"\nT = {plan.T:.4g} s, path length {plan.path_length:.3f} m"
    ax.set_title(title + subtitle, fontsize="medium")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    _equal_aspect(ax)
    ax.legend(
        handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize="small"
    )
    return ax


def _peak_note(ax: Axes, text: str) -> None:
    # above the panel, where it cannot hide the curve running along a limit
    ax.set_title(text, loc="right", fontsize="x-small", pad=2.0)


def _abs_peak(name: str, unit: str, values: NDArray[np.float64], bound: float | None) -> str:
    peak = float(np.max(np.abs(values)))
    if bound is None:
        return f"max |{name}| = {peak:.4g} {unit} (no limit)"
    return f"max |{name}| = {peak:.4g} {unit} = {100.0 * peak / bound:.1f} % of {bound:g}"


def plot_plan_profiles(plan: Plan, fig: Figure | None = None) -> Figure:
    """States, inputs and pusher accelerations of a plan against time, with the limits.

    Left column: theta_s, c (bound ``|c| <= a/2``) and theta_p. Middle column: v_t, v_n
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
    >>> from flatpush.planning.scenario import default_scenario
    >>> plot_plan_profiles(Plan(False, "no_route", "no route", float("inf"), default_scenario()))
    Traceback (most recent call last):
        ...
    flatpush.errors.InvalidInputError: plot_plan_profiles: expected a plan with a trajectory, got one with status 'no_route' (no route)
    """
    traj = _plan_trajectory(plan, "plot_plan_profiles")
    model = plan.scenario.model()
    pusher = plan.scenario.pusher
    accel = pusher.max_accel is not None or pusher.max_angular_accel is not None
    states, inputs = ("theta_s", "c", "theta_p"), INPUT_NAMES
    if fig is None:
        fig, _ = new_figure(0, figsize=(15.0 if accel else 11.0, 8.0))
    if accel:
        left, right = np.asarray(fig.subfigures(1, 2, width_ratios=[2.0, 1.0]), dtype=object).ravel()
        axes = profile_axes(left, states, inputs)
    else:
        axes = profile_axes(fig, states, inputs)
    limits: dict[str, LimitSpec] = {
        "v_p": pusher.max_speed,
        "omega_p": pusher.max_turn_rate,
        "v_n": (0.0, None),
    }
    plot_profiles(traj, model, limits, axes, states=states, inputs=inputs, color="C0")
    legend = axes[states[0]].get_legend()
    if legend is not None:  # a lone "limit" entry on an unlimited panel: the title explains the dashes
        legend.remove()
    _peak_note(axes["c"], _abs_peak("c", "m", traj.c, model.contact_limit))
    _peak_note(axes["v_p"], _abs_peak("v_p", "m/s", traj.v_p, pusher.max_speed))
    _peak_note(axes["omega_p"], _abs_peak("ω_p", "rad/s", traj.omega_p, pusher.max_turn_rate))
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
        for ax, values, bound, text, unit in (
            (ax_dv, np.gradient(traj.v_p, t), pusher.max_accel, r"$\dot v_p$", "m/s²"),
            (ax_dw, np.gradient(traj.omega_p, t), pusher.max_angular_accel, r"$\dot\omega_p$", "rad/s²"),
        ):
            ax.plot(t, values, color="C0", linewidth=1.4)
            ax.set_ylabel(f"{text} [{unit}]")
            ax.grid(True, alpha=0.3)
            ax.set_xlim(*span)
            if bound is not None:
                for level in (-bound, bound):
                    ax.axhline(level, color=LIMIT_COLOR, linestyle="--", linewidth=1.0, gid=_LIMIT_GID)
            name = "dv_p/dt" if ax is ax_dv else "dω_p/dt"
            _peak_note(ax, _abs_peak(name, unit, values, bound))
        ax_dv.tick_params(labelbottom=False)
        ax_dw.set_xlabel("t [s]")
        right.text(
            0.08,
            0.42,
            f"Finite differences (numpy.gradient) of v_p and ω_p\n"
            f"at the {t.size} samples of the trajectory (Δt = {traj.T / max(t.size - 1, 1):.3g} s).\n"
            "The planner bounds them on its timing grid;\n"
            "jumps mark switches between active limits.",
            fontsize="small",
            va="top",
            color="0.25",
        )
    bounds = [
        f"|v_p| ≤ {pusher.max_speed:g} m/s",
        f"|ω_p| ≤ {pusher.max_turn_rate:g} rad/s",
        f"|c| ≤ a/2 = {model.contact_limit:g} m",
        "v_n ≥ 0",
    ]
    if pusher.max_accel is not None:
        bounds.append(f"|dv_p/dt| ≤ {pusher.max_accel:g} m/s²")
    if pusher.max_angular_accel is not None:
        bounds.append(f"|dω_p/dt| ≤ {pusher.max_angular_accel:g} rad/s²")
    status = "" if plan.success else f" [{plan.status}]"
    fig.suptitle(
        f"Plan profiles{status}: T = {plan.T:.4g} s, path length {plan.path_length:.3f} m\n"
        f"dashed red: limits ({', '.join(bounds)})"
    )
    return fig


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
    >>> from flatpush.planning.scenario import default_scenario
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
    # PillowWriter gives each frame int(1000 / fps) ms and the GIF stores whole centiseconds
    hold_s = 0.5
    used = max(1, min(rate, 50, int((budget - 1) / (play + hold_s))))
    delay = (1000 // used) // 10  # frame delay [cs]
    n_hold = max(1, round(100.0 * hold_s / delay))
    n_motion = max(2, min(budget - n_hold, round(100.0 * play / delay) + 1))
    shown = (n_motion - 1) * delay / 100.0  # playback time of the motion [s]
    speed = T / shown if shown > 0 else 1.0
    times = np.linspace(float(traj.t[0]), float(traj.t[-1]), n_motion)
    cols = [np.interp(times, traj.t, traj.states[:, j]) for j in range(traj.states.shape[1])]
    frames = np.column_stack(cols)
    if abs(speed - 1.0) < 0.02:
        pace = "real time (1×)"
    elif speed < 1.0:
        pace = f"slow motion: {speed:.2g}× real time"
    else:
        pace = f"fast forward: {speed:.2g}× real time"

    model = plan.scenario.model()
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

    corners = slider_outline(frames[:, 0], frames[:, 1], frames[:, 2], model.width, model.length)
    heads = np.column_stack([-np.sin(frames[:, 2]), np.cos(frames[:, 2])])
    fronts = frames[:, :2] + 0.5 * model.length * heads
    centres = model.pusher_position(frames[:, :4])
    reach = model.pusher_radius if model.pusher_radius > 0 else 0.1 * model.length
    tips = centres + reach * np.column_stack([-np.sin(frames[:, 6]), np.cos(frames[:, 6])])
    k_trail = np.searchsorted(traj.t, times, side="right")

    def update(i: int) -> None:
        outline.set_verts([corners[i]])  # type: ignore[attr-defined]
        front.set_segments([np.stack([frames[i, :2], fronts[i]])])  # type: ignore[attr-defined]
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
        noise); all of the same reference. Each needs ``controller``, ``t``, ``slider``
        (true poses), ``commands``, ``contact``, ``reference`` and ``metrics``.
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
    >>> from flatpush.planning.scenario import PusherLimits
    >>> from flatpush.timing import trapezoidal_speed
    >>> p = example_path(1)
    >>> ref = Reference(SliderPusher(1.0, 1.0, 0.2), p, trapezoidal_speed(p, 20.0),
    ...                 PusherLimits(0.2, 2.0, 2.0), n_table=401)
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
    ref = runs[0].reference
    model = ref.model
    planned = ref.states[:, :2]
    ax.plot(planned[:, 0], planned[:, 1], "--", color="0.2", lw=1.4, label="plan", zorder=3)
    colors = ["tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange"]
    draw_slider(model, ref.states[-1:, :3], ax, color="0.2", fill=0.0, linewidth=1.0, zorder=3)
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
        axd["dev"].plot(t, ref.deviation(xy), color=color, lw=1.1, label=run.controller)
        axd["vp"].step(t, run.commands[:, 0], where="post", color=color, lw=1.0)
        axd["om"].step(t, run.commands[:, 1], where="post", color=color, lw=1.0)
    lim = ref.limits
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


__all__ += ["plot_execution"]  # appended with plot_execution (kept apart from the list above)
