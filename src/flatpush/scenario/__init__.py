"""The scenario file of the planner: slider, pusher, start and goal, obstacles.

A scenario is a YAML (or JSON) mapping::

    slider: {width: 1.0, length: 1.0, beta: uniform}   # beta: uniform | limit_surface | number > 0
    # or any simple polygon, vertices counter-clockwise, or convex parts that share edges,
    # optionally with the centre of the limit surface [m] (then beta a number):
    # slider: {polygon: [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]], beta: uniform}
    # slider: {parts: [[[-3, 0], [3, 0], [3, 1], [-3, 1]], [[-1, 1], [1, 1], [1, 4], [-1, 4]]],
    #          center: [0, 1.5], beta: 1.4}
    pusher: {radius: 0.2, max_speed: 20.0, max_turn_rate: 5.0}  # optional: max_accel, max_angular_accel
    # or a holonomic disk, with no heading: {drive: holonomic, radius, max_speed, max_accel}
    start: {x: 0.0, y: 0.0}            # optional: heading [rad]
    goal: {x: 8.0, y: 8.0, heading: 0.0}   # or only a heading: turned where it starts
    pusher_start: {x: 0.0, y: -0.7, heading: 0.0}   # optional: by default in contact with face 0
    clearance: 0.01                    # optional, default 0.01 [m]
    obstacles:                         # optional, default []: polygons as [x, y] vertex lists
      - [[2.0, 2.5], [4.5, 2.5], [4.5, 4.0], [2.0, 4.0]]
    workspace: {xmin: -2, xmax: 10, ymin: -2, ymax: 10}   # optional
    margins: {contact: 0.3, limits: 0.2}   # optional, default 0: shares kept free for feedback

Units are metres, seconds and radians. ``heading`` is the slider's heading theta_s as in
the paper: the direction of the body y-axis, which is the direction of pushing, so a
slider at heading ``theta`` moves along ``(-sin theta, cos theta)`` (heading 0 pushes
towards +y). It is the conventional x-axis heading minus pi/2
(:func:`flatpush.model.heading_from_x_axis`). A missing heading leaves it free for the
planner.

A rectangle of width a and length b is the polygon ``(-a/2, -b/2), (a/2, -b/2), (a/2, b/2),
(-a/2, b/2)``; face k runs from vertex k to vertex k + 1, and face 0 is the one pushed
without face switching. A polygon slider's heading is its body frame's rotation
(the same as a rectangle's for face 0). Its centre of the limit surface (the flat output)
is ``center``, by default the area centroid, or the origin itself where the centroid lies
within :data:`flatpush.polygon.CENTROID_TOLERANCE` of its size from it. Where the centre is
off the body origin, ``start`` and ``goal`` are the body origin's poses and need headings;
:class:`Scenario` holds the centre's.

``margins`` reserves a share of the contact offset's range ``|c| <= a/2`` and of every
pusher limit for feedback: the plan keeps ``|c| <= (1 - contact) a/2`` and its inputs
within ``(1 - limits)`` times each limit, so that a controller executing it has that much
authority left where the model is wrong. One number sets both shares.

Optional keys may also be given as ``null``, which means the same as leaving them out.
Obstacles may be convex or not, in either orientation, and may repeat the first vertex at
the end (the duplicate is dropped); they must be simple polygons with non-zero area.
Whether the start or goal collides with an obstacle is not checked here: that is
infeasibility, which the planner reports.

Every problem raises :class:`~flatpush.errors.InvalidInputError` with a one-line message
that names the field by its path (``slider.width``, ``obstacles[1][0]``) and says what
was expected, e.g. ``slider.width: expected a number > 0, got -1.0``.

The package holds the value checks (:mod:`.checks`), the data (:mod:`.spec`), reading
(:mod:`.files`) and generated fields of obstacles (:mod:`.fields`).
"""

from __future__ import annotations

from .checks import BETA_NAMES
from .files import default_scenario, load_scenario, parse_scenario
from .spec import MAX_MARGIN, Margins, Pose, PusherSpec, PusherStart, Scenario, SliderSpec, Workspace

__all__ = [
    "BETA_NAMES",
    "MAX_MARGIN",
    "Margins",
    "Pose",
    "PusherSpec",
    "PusherStart",
    "Scenario",
    "SliderSpec",
    "Workspace",
    "default_scenario",
    "load_scenario",
    "parse_scenario",
]
