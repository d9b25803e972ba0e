"""Drawing primitives: the slider, the pusher, polygons, flat paths and snapshots to scale,
figures without pyplot, and saving them."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .._validate import check_int
from ..errors import InvalidInputError
from ..flatness import STATE_NAMES
from ..model import SliderPusher
from ..outline import Outline
from ..polygon import ConvexPolygon

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure, FigureBase
    from matplotlib.typing import LineStyleType

    from ..paths import FlatPath

__all__ = [
    "LIMIT_COLOR",
    "QUANTITY_LABELS",
    "draw_faces",
    "draw_flat_path",
    "draw_polygons",
    "draw_pusher",
    "draw_slider",
    "draw_snapshots",
    "legend_handle",
    "new_figure",
    "plot_pressure",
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
    corners = model.outline_at(pose[:, 0], pose[:, 1], pose[:, 2])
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
        ``p_s + R(theta_s) (c, -(b/2 + r))`` (:meth:`SliderPusher.pusher_position`), or
        at ``(x_p, y_p)`` in columns 4 and 5 where given (a trajectory's states).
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
    centres = x[:, 4:6] if x.shape[1] >= 6 else model.pusher_position(x[:, :4])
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


def draw_faces(
    shape: ConvexPolygon | Outline,
    poses: npt.ArrayLike,
    faces: npt.ArrayLike,
    ax: Axes | None = None,
    *,
    color: Any = "C0",
    alpha: npt.ArrayLike = 1.0,
    linewidth: float = 3.5,
    zorder: float = 2.9,
) -> Axes:
    """Draw the face in contact, thick, at slider poses: face k from vertex k to k + 1.

    Parameters
    ----------
    shape : ConvexPolygon or Outline
        The slider about its centre (:attr:`flatpush.scenario.SliderSpec.shape`).
    poses : array_like, shape (n, >= 3)
        ``(x_s, y_s, theta_s)`` [m, m, rad].
    faces : array_like of int, shape (n,)
        The face in contact at each pose; -1 (a transit) draws nothing.
    ax, color, alpha, linewidth, zorder
        As :func:`draw_slider`.

    Returns
    -------
    Axes
    """
    from matplotlib.collections import LineCollection

    ax = _axes(ax)
    pose = _rows("poses", poses, 3)
    k = np.asarray(faces, dtype=np.int64).ravel()
    edge = _rgba(color, alpha, pose.shape[0])
    pushed = k >= 0
    if np.any(pushed):
        corners = shape.outline(pose[pushed, 0], pose[pushed, 1], pose[pushed, 2])
        n = corners.shape[1]
        rows = np.arange(corners.shape[0])
        segs = np.stack([corners[rows, k[pushed]], corners[rows, (k[pushed] + 1) % n]], axis=1)
        ax.add_collection(
            LineCollection(list(segs), colors=edge[pushed], linewidths=linewidth, zorder=zorder),
            autolim=False,
        )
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
