"""Drawing helpers: the one package of flatpush that imports matplotlib.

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

The package has one module per drawing: :mod:`.primitives`, :mod:`.plan`,
:mod:`.profiles`, :mod:`.animation` and :mod:`.execution`.
"""

from __future__ import annotations

from .animation import ANIMATION_SPAN, animate_plan
from .execution import plot_execution
from .plan import OBSTACLE_GID, plot_plan
from .primitives import (
    LIMIT_COLOR,
    QUANTITY_LABELS,
    LimitSpec,
    StateSamples,
    draw_flat_path,
    draw_polygons,
    draw_pusher,
    draw_slider,
    draw_snapshots,
    legend_handle,
    new_figure,
    plot_pressure,
    save_figure,
    snapshot_indices,
)
from .profiles import plot_plan_profiles, plot_profiles, profile_axes

__all__ = [
    "ANIMATION_SPAN",
    "LIMIT_COLOR",
    "OBSTACLE_GID",
    "QUANTITY_LABELS",
    "LimitSpec",
    "StateSamples",
    "animate_plan",
    "draw_flat_path",
    "draw_polygons",
    "draw_pusher",
    "draw_slider",
    "draw_snapshots",
    "legend_handle",
    "new_figure",
    "plot_execution",
    "plot_plan",
    "plot_plan_profiles",
    "plot_pressure",
    "plot_profiles",
    "profile_axes",
    "save_figure",
    "snapshot_indices",
]
