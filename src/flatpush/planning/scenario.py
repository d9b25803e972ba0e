"""The scenario file of the planner: slider, pusher, start and goal, obstacles.

A scenario is a YAML (or JSON) mapping::

    slider: {width: 1.0, length: 1.0, beta: uniform}   # beta: uniform | limit_surface | number > 0
    # or a convex polygon, vertices counter-clockwise about its centre of mass:
    # slider: {polygon: [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]], beta: uniform}
    pusher: {radius: 0.2, max_speed: 20.0, max_turn_rate: 5.0}  # optional: max_accel, max_angular_accel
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
(the same as a rectangle's for face 0). Its centroid must lie within
:data:`flatpush.polygon.CENTROID_TOLERANCE` of its size from the origin.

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
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import yaml
from numpy.typing import NDArray

from .._validate import _is_real_scalar
from ..errors import InvalidInputError
from ..limits import Limits
from ..model import SliderPusher, wrap_angle
from ..polygon import ConvexPolygon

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

BETA_NAMES = ("uniform", "limit_surface")
"""The named geometric factors accepted for ``slider.beta``."""

DEFAULT_CLEARANCE = 0.01
"""Clearance [m] used when a scenario gives none."""

SAME_POSITION = 1e-6
"""Distance between start and goal, relative to the slider's larger side, below which the
slider counts as already at the goal's position."""

_DEFAULT_SOURCE = "<scenario>"

_TOP_REQUIRED = ("slider", "pusher", "start", "goal")
_TOP_OPTIONAL = ("clearance", "obstacles", "workspace", "margins", "pusher_start")
_SLIDER_KEYS = ((), ("width", "length", "polygon", "beta"))
_PUSHER_START_KEYS = (("x", "y", "heading"), ())
_PUSHER_KEYS = (("radius", "max_speed", "max_turn_rate"), ("max_accel", "max_angular_accel"))
_POSE_KEYS = (("x", "y"), ("heading",))
_MARGIN_KEYS = ((), ("contact", "limits"))
_WORKSPACE_KEYS = (("xmin", "xmax", "ymin", "ymax"), ())
_SUFFIXES = (".yaml", ".yml", ".json")


# --------------------------------------------------------------------------------------
# value checks: each names the field by its path and returns the cleaned value
# --------------------------------------------------------------------------------------


def _show(value: object, limit: int = 60) -> str:
    """A short, one-line rendering of an offending value, in the file's terms."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, Mapping):
        text = f"a mapping {dict(value)!r}"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _number(path: str, value: object, bound: str = "", finite_hint: str = "") -> float:
    """Return ``value`` as a finite float; ``bound`` is ``''``, ``'> 0'`` or ``'>= 0'``."""
    want = f" {bound}" if bound else finite_hint
    if not _is_real_scalar(value):
        raise InvalidInputError(f"{path}: expected a number{want}, got {_show(value)}")
    out = float(value)  # type: ignore[arg-type]
    if not math.isfinite(out):
        raise InvalidInputError(f"{path}: expected a finite number{want}, got {out!r}")
    if (bound == "> 0" and out <= 0.0) or (bound == ">= 0" and out < 0.0):
        raise InvalidInputError(f"{path}: expected a number{want}, got {out!r}")
    return out


def _optional_positive(path: str, value: object) -> float | None:
    return None if value is None else _number(path, value, "> 0")


def _beta(path: str, value: object) -> str | float:
    if isinstance(value, str) and value in BETA_NAMES:
        return value
    if _is_real_scalar(value) and math.isfinite(float(value)) and float(value) > 0.0:  # type: ignore[arg-type]
        return float(value)  # type: ignore[arg-type]
    shown = repr(float(value)) if _is_real_scalar(value) else _show(value)  # type: ignore[arg-type]
    raise InvalidInputError(f"{path}: expected 'uniform', 'limit_surface' or a number > 0, got {shown}")


def _section(path: str, value: object, keys: tuple[tuple[str, ...], tuple[str, ...]]) -> Mapping[str, Any]:
    """Check that ``value`` is a mapping with all required and no unknown keys."""
    required, optional = keys
    allowed = (*required, *optional)
    if not isinstance(value, Mapping):
        raise InvalidInputError(
            f"{path}: expected a mapping with keys {', '.join(allowed)}, got {_show(value)}"
        )
    for key in value:
        if key not in allowed:
            raise InvalidInputError(f"{path}.{key}: unknown key (expected one of: {', '.join(allowed)})")
    for key in required:
        if key not in value:
            raise InvalidInputError(f"{path}.{key}: missing required key")
    return value


def _polygon(path: str, value: object) -> NDArray[np.float64]:
    """Check one obstacle and return its vertices as a read-only (n, 2) array.

    A closing vertex equal to the first is dropped; the polygon must have at least three
    vertices, no repeated consecutive vertices, non-zero area and no self-intersections.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise InvalidInputError(f"{path}: expected a list of [x, y] vertices, got {_show(value)}")
    rows: list[tuple[float, float]] = []
    for j, vertex in enumerate(value):
        if isinstance(vertex, np.ndarray):
            vertex = vertex.tolist()
        if (
            isinstance(vertex, (str, bytes))
            or not isinstance(vertex, Sequence)
            or len(vertex) != 2
            or not all(_is_real_scalar(v) and math.isfinite(float(v)) for v in vertex)
        ):
            raise InvalidInputError(
                f"{path}[{j}]: expected a pair [x, y] of finite numbers, got {_show(vertex)}"
            )
        rows.append((float(vertex[0]), float(vertex[1])))
    closed = len(rows) >= 2 and rows[0] == rows[-1]
    if closed:
        rows.pop()
    n = len(rows)
    if n < 3:
        note = " (after dropping the closing vertex)" if closed else ""
        raise InvalidInputError(f"{path}: expected at least 3 vertices, got {n}{note}")
    verts = np.array(rows, dtype=np.float64)
    for j in range(n):
        k = j + 1 if j + 1 < n else 0
        if rows[j] == rows[k]:
            x, y = rows[j]  # k == 0 only if the input was closed, so [j + 1] is the input index
            raise InvalidInputError(
                f"{path}: vertices [{j}] and [{j + 1}] coincide at ({x:.6g}, {y:.6g}); "
                "expected distinct consecutive vertices"
            )
    centred = verts - verts.mean(axis=0)
    sing = np.linalg.svd(centred, compute_uv=False)
    if sing[1] <= 1e-9 * sing[0]:
        raise InvalidInputError(
            f"{path}: degenerate polygon: all {n} vertices are collinear (zero area); "
            "expected a polygon with non-zero area"
        )
    reason = shapely.is_valid_reason(shapely.Polygon(verts))
    if reason != "Valid Geometry":
        match = re.match(r"^(?:Ring )?Self-intersection\[(\S+) (\S+)\]", reason)
        if match:
            x, y = float(match.group(1)), float(match.group(2))
            raise InvalidInputError(f"{path}: polygon is self-intersecting at ({x:.6g}, {y:.6g})")
        raise InvalidInputError(f"{path}: invalid polygon ({reason}); expected a simple polygon")
    verts.setflags(write=False)
    return verts


def _convex(path: str, value: object) -> ConvexPolygon:
    """The slider's polygon: a simple polygon (:func:`_polygon`) that is convex,
    counter-clockwise and centred on its centroid (:class:`ConvexPolygon`)."""
    verts = _polygon(path, value)
    try:
        return ConvexPolygon(np.array(verts))
    except InvalidInputError as exc:
        text = str(exc)
        raise InvalidInputError(text if text.startswith(path) else f"{path}: {text}") from None


# --------------------------------------------------------------------------------------
# the data
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SliderSpec:
    """The slider: a rectangle of width a (the pushed face) and length b, or a polygon.

    Parameters
    ----------
    width : float
        Slider width a [m], > 0; for a polygon, its extent along the body x-axis.
    length : float
        Slider length b [m] along the direction of pushing, > 0; for a polygon, its extent
        along the body y-axis.
    beta : {'uniform', 'limit_surface'} or float
        Geometric factor (see :class:`flatpush.model.SliderPusher`), default ``'uniform'``,
        computed for the polygon where one is given.
    polygon : tuple of (x, y), optional
        Convex polygon vertices [m], counter-clockwise about the centre of mass
        (:class:`flatpush.polygon.ConvexPolygon`); ``width`` and ``length`` then follow
        from it (build one with :meth:`of_polygon`).
    face : int
        The face :meth:`Scenario.model` pushes, 0 by default (the planner's face search
        sets it for each push).

    Examples
    --------
    >>> SliderSpec(1, 1)
    SliderSpec(width=1.0, length=1.0, beta='uniform', polygon=None, face=0)
    >>> SliderSpec.of_polygon([[-1, -1], [2, -1], [-1, 2]]).width
    3.0
    """

    width: float
    length: float
    beta: str | float = "uniform"
    polygon: tuple[tuple[float, float], ...] | None = None
    face: int = 0

    def __post_init__(self) -> None:
        if self.polygon is not None:
            shape = _convex("slider.polygon", self.polygon)
            extent = np.ptp(shape.vertices, axis=0)
            object.__setattr__(self, "polygon", tuple((float(x), float(y)) for x, y in shape.vertices))
            object.__setattr__(self, "width", float(extent[0]))
            object.__setattr__(self, "length", float(extent[1]))
        object.__setattr__(self, "width", _number("slider.width", self.width, "> 0"))
        object.__setattr__(self, "length", _number("slider.length", self.length, "> 0"))
        object.__setattr__(self, "beta", _beta("slider.beta", self.beta))
        if not isinstance(self.face, int) or not 0 <= self.face < len(self.shape.vertices):
            raise InvalidInputError(
                f"slider.face: expected a face index of the slider, got {_show(self.face)}"
            )

    @classmethod
    def of_polygon(cls, vertices: Any, beta: str | float = "uniform") -> SliderSpec:
        """The slider of a convex polygon's vertices [m]."""
        return cls(1.0, 1.0, beta, polygon=vertices)

    @property
    def shape(self) -> ConvexPolygon:
        """The slider as a :class:`~flatpush.polygon.ConvexPolygon` (a rectangle's four
        corners where no polygon is given)."""
        if self.polygon is None:
            return ConvexPolygon.rectangle(self.width, self.length)
        return ConvexPolygon(np.array(self.polygon))

    @property
    def is_polygon(self) -> bool:
        """Whether the slider was given as a polygon."""
        return self.polygon is not None

    def on_face(self, k: int) -> SliderSpec:
        """The same slider, pushed on face ``k``."""
        return replace(self, face=k)


@dataclass(frozen=True)
class PusherSpec:
    """The pusher disk and the limits on its unicycle motion (:attr:`limits`).

    Parameters
    ----------
    radius : float
        Radius r of the disk [m], >= 0 (0 is a point pusher).
    max_speed : float
        Bound on the pusher speed ``|v_p|`` [m/s], > 0.
    max_turn_rate : float
        Bound on the pusher turn rate ``|omega_p|`` [rad/s], > 0.
    max_accel : float or None
        Bound on ``|dv_p/dt|`` [m/s^2], > 0; None for no bound.
    max_angular_accel : float or None
        Bound on ``|domega_p/dt|`` [rad/s^2], > 0; None for no bound.

    Examples
    --------
    >>> PusherSpec(0.2, 20, 5).limits
    Limits(max_speed=20.0, max_turn_rate=5.0, max_accel=None, max_angular_accel=None)
    """

    radius: float
    max_speed: float
    max_turn_rate: float
    max_accel: float | None = None
    max_angular_accel: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _number("pusher.radius", self.radius, ">= 0"))
        object.__setattr__(self, "max_speed", _number("pusher.max_speed", self.max_speed, "> 0"))
        object.__setattr__(self, "max_turn_rate", _number("pusher.max_turn_rate", self.max_turn_rate, "> 0"))
        object.__setattr__(self, "max_accel", _optional_positive("pusher.max_accel", self.max_accel))
        object.__setattr__(
            self,
            "max_angular_accel",
            _optional_positive("pusher.max_angular_accel", self.max_angular_accel),
        )

    @property
    def limits(self) -> Limits:
        """The limits on the pusher's inputs, as the planner and the controllers take them."""
        return Limits(self.max_speed, self.max_turn_rate, self.max_accel, self.max_angular_accel)

    def scaled(self, factor: float) -> PusherSpec:
        """The same pusher with every limit multiplied by ``factor`` > 0."""

        def times(value: float | None) -> float | None:
            return None if value is None else factor * value

        return PusherSpec(
            self.radius,
            factor * self.max_speed,
            factor * self.max_turn_rate,
            times(self.max_accel),
            times(self.max_angular_accel),
        )


@dataclass(frozen=True)
class Pose:
    """A slider position [m] and, optionally, its heading theta_s [rad].

    The heading is the direction of the slider's body y-axis (the direction of pushing),
    as in the paper: at heading ``theta`` the slider moves along ``(-sin theta, cos theta)``.
    None leaves the heading free.

    Examples
    --------
    >>> Pose(8, 8)
    Pose(x=8.0, y=8.0, heading=None)
    """

    x: float
    y: float
    heading: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _number("x", self.x))
        object.__setattr__(self, "y", _number("y", self.y))
        if self.heading is not None:
            object.__setattr__(self, "heading", _number("heading", self.heading, finite_hint=" (radians)"))

    @property
    def position(self) -> NDArray[np.float64]:
        """``(x, y)`` as an array of shape (2,) [m]."""
        return np.array([self.x, self.y], dtype=np.float64)


MAX_MARGIN = 0.9
"""The largest share of a range that :class:`Margins` may reserve."""


@dataclass(frozen=True)
class Margins:
    """Shares of the contact range and of the pusher's limits that a plan leaves free.

    Attributes
    ----------
    contact : float
        Share of ``a/2`` kept free: the plan keeps ``|c| <= (1 - contact) a/2``, in
        ``[0, MAX_MARGIN]``.
    limits : float
        Share of every pusher limit (speed, turn rate, accelerations) kept free, in
        ``[0, MAX_MARGIN]``.

    Examples
    --------
    >>> Margins(0.3, 0.2).scale
    0.8
    >>> Margins(contact=1.0)
    Traceback (most recent call last):
        ...
    flatpush.errors.InvalidInputError: margins.contact: expected a number in [0, 0.9], got 1.0
    """

    contact: float = 0.0
    limits: float = 0.0

    def __post_init__(self) -> None:
        for name in ("contact", "limits"):
            value = _number(f"margins.{name}", getattr(self, name), finite_hint=f" in [0, {MAX_MARGIN:g}]")
            if not 0.0 <= value <= MAX_MARGIN:
                raise InvalidInputError(
                    f"margins.{name}: expected a number in [0, {MAX_MARGIN:g}], got {value!r}"
                )
            object.__setattr__(self, name, value)

    @property
    def scale(self) -> float:
        """The factor on every pusher limit, ``1 - limits``."""
        return 1.0 - self.limits

    @property
    def any(self) -> bool:
        """Whether either share is set."""
        return self.contact > 0.0 or self.limits > 0.0


def _margins(value: object) -> Margins:
    if _is_real_scalar(value):
        return Margins(value, value)  # type: ignore[arg-type]
    if not isinstance(value, Mapping):
        raise InvalidInputError(
            f"margins: expected a number or a mapping with keys contact, limits, got {_show(value)}"
        )
    sec = _section("margins", value, _MARGIN_KEYS)
    return Margins(sec.get("contact", 0.0) or 0.0, sec.get("limits", 0.0) or 0.0)


@dataclass(frozen=True)
class PusherStart:
    """Where the pusher starts: its centre [m] and heading [rad] (its body y-axis).

    Examples
    --------
    >>> PusherStart(0, -0.7, 0)
    PusherStart(x=0.0, y=-0.7, heading=0.0)
    """

    x: float
    y: float
    heading: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _number("pusher_start.x", self.x))
        object.__setattr__(self, "y", _number("pusher_start.y", self.y))
        object.__setattr__(
            self, "heading", _number("pusher_start.heading", self.heading, finite_hint=" (radians)")
        )


@dataclass(frozen=True)
class Workspace:
    """The axis-aligned rectangle ``[xmin, xmax] x [ymin, ymax]`` [m] the slider stays in.

    Examples
    --------
    >>> Workspace(-2, 10, -2, 10).contains(0.0, 10.0)
    True
    """

    xmin: float
    xmax: float
    ymin: float
    ymax: float

    def __post_init__(self) -> None:
        for name in ("xmin", "xmax", "ymin", "ymax"):
            object.__setattr__(self, name, _number(f"workspace.{name}", getattr(self, name)))
        if not self.xmin < self.xmax:
            raise InvalidInputError(
                f"workspace.xmax: expected a number > xmin = {self.xmin!r}, got {self.xmax!r}"
            )
        if not self.ymin < self.ymax:
            raise InvalidInputError(
                f"workspace.ymax: expected a number > ymin = {self.ymin!r}, got {self.ymax!r}"
            )

    def contains(self, x: float, y: float) -> bool:
        """Whether the point ``(x, y)`` lies in the rectangle, boundary included."""
        return self.xmin <= x <= self.xmax and self.ymin <= y <= self.ymax

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` [m]."""
        return (self.xmin, self.xmax, self.ymin, self.ymax)


@dataclass(frozen=True, eq=False)
class Scenario:
    """A planning problem: which slider and pusher, from where to where, around what.

    Build one with :func:`parse_scenario`, :func:`load_scenario` or
    :func:`default_scenario`; constructing it directly validates the same way.
    Two scenarios compare equal when every field but :attr:`raw` does (obstacle vertices
    exactly).

    Parameters
    ----------
    slider : SliderSpec
        Slider width, length and geometric factor.
    pusher : PusherSpec
        Pusher radius and motion limits.
    start, goal : Pose
        Slider positions [m] and optional headings [rad] (body y-axis, as in the paper).
    obstacles : tuple of ndarray, each of shape (n_i, 2)
        Polygon vertices [m] as given (closing duplicate dropped), read-only, n_i >= 3.
    clearance : float
        Least distance [m] to keep between the slider and every obstacle, >= 0.
    workspace : Workspace or None
        Rectangle that contains start and goal; None for the unbounded plane.
    margins : Margins
        Shares of the contact range and of the limits the plan leaves to feedback.
    pusher_start : PusherStart or None
        Where the pusher starts; None for in contact with face 0 where the plan starts.
    raw : mapping
        The mapping the scenario was parsed from (for plan records); for a scenario built
        directly, its :meth:`to_dict`.

    Examples
    --------
    >>> s = Scenario(SliderSpec(1, 1), PusherSpec(0.2, 20, 5), Pose(0, 0), Pose(8, 8))
    >>> s.clearance, len(s.obstacles), round(s.model().alpha, 3)
    (0.01, 0, 0.7)
    """

    slider: SliderSpec
    pusher: PusherSpec
    start: Pose
    goal: Pose
    obstacles: tuple[NDArray[np.float64], ...] = ()
    clearance: float = DEFAULT_CLEARANCE
    workspace: Workspace | None = None
    margins: Margins = Margins()
    pusher_start: PusherStart | None = None
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        for name, kind in (("slider", SliderSpec), ("pusher", PusherSpec), ("start", Pose), ("goal", Pose)):
            if not isinstance(getattr(self, name), kind):
                raise InvalidInputError(
                    f"{name}: expected a {kind.__name__}, got {_show(getattr(self, name))}"
                )
        if self.workspace is not None and not isinstance(self.workspace, Workspace):
            raise InvalidInputError(f"workspace: expected a Workspace or None, got {_show(self.workspace)}")
        if not isinstance(self.margins, Margins):
            raise InvalidInputError(f"margins: expected a Margins, got {_show(self.margins)}")
        if self.pusher_start is not None and not isinstance(self.pusher_start, PusherStart):
            raise InvalidInputError(
                f"pusher_start: expected a PusherStart or None, got {_show(self.pusher_start)}"
            )
        object.__setattr__(self, "clearance", _number("clearance", self.clearance, ">= 0"))
        obstacles = self.obstacles
        if isinstance(obstacles, (str, bytes)) or not isinstance(obstacles, (Sequence, np.ndarray)):
            raise InvalidInputError(f"obstacles: expected a list of polygons, got {_show(obstacles)}")
        object.__setattr__(
            self, "obstacles", tuple(_polygon(f"obstacles[{i}]", poly) for i, poly in enumerate(obstacles))
        )
        ws = self.workspace
        if ws is not None:
            for name in ("start", "goal"):
                pose: Pose = getattr(self, name)
                if not ws.contains(pose.x, pose.y):
                    raise InvalidInputError(
                        f"{name}: expected a point inside the workspace (x in [{ws.xmin:g}, {ws.xmax:g}], "
                        f"y in [{ws.ymin:g}, {ws.ymax:g}]), got ({pose.x:g}, {pose.y:g})"
                    )
        self._check_goal_differs()
        if not self.raw:
            object.__setattr__(self, "raw", self.to_dict())

    def _check_goal_differs(self) -> None:
        """Reject a goal the slider is already at: its position within
        :data:`SAME_POSITION` of the slider's size from the start's, and no heading asked
        that differs from the start's (modulo 2 pi). A push needs a path to follow; the same
        position with two different headings is a loop, which the planner plans."""
        start, goal = self.start, self.goal
        tol = SAME_POSITION * max(self.slider.width, self.slider.length)
        if np.hypot(goal.x - start.x, goal.y - start.y) > tol:
            return
        if start.heading is not None and goal.heading is not None:
            if abs(float(wrap_angle(goal.heading - start.heading))) > 1e-9:
                return
        raise InvalidInputError(
            f"goal: expected a position more than {tol:.3g} m from the start's, or a heading "
            f"other than the start's (modulo 2 pi) with both given; got ({goal.x:g}, {goal.y:g}), "
            "where the slider already is"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return (
            self.slider == other.slider
            and self.pusher == other.pusher
            and self.start == other.start
            and self.goal == other.goal
            and self.clearance == other.clearance
            and self.workspace == other.workspace
            and self.margins == other.margins
            and self.pusher_start == other.pusher_start
            and len(self.obstacles) == len(other.obstacles)
            and all(np.array_equal(p, q) for p, q in zip(self.obstacles, other.obstacles, strict=True))
        )

    __hash__ = None  # type: ignore[assignment]

    def model(self) -> SliderPusher:
        """The slider-pusher model ``SliderPusher(width, length, radius, beta)``, or for a
        polygon, or another face than 0, the model of pushing :attr:`SliderSpec.face`
        (:meth:`flatpush.polygon.ConvexPolygon.pushed_on`, in the face's frame).

        Examples
        --------
        >>> round(default_scenario().model().beta, 4)
        0.4082
        """
        spec = self.slider
        if spec.polygon is None and spec.face == 0:
            return SliderPusher(spec.width, spec.length, self.pusher.radius, spec.beta)
        return spec.shape.pushed_on(spec.face, self.pusher.radius, spec.beta)

    def pushed_on_face(self, k: int, start: Pose, goal: Pose) -> Scenario:
        """The push on face ``k`` from ``start`` to ``goal`` (slider headings): the scenario
        whose :meth:`model` is face k's and whose headings are the face frame's,
        ``theta_s + psi_k``; the pusher starts in contact."""
        psi = self.slider.shape.face(k).psi

        def turned(p: Pose) -> Pose:
            return Pose(p.x, p.y, None if p.heading is None else p.heading + psi)

        return replace(
            self,
            slider=self.slider.on_face(k),
            start=turned(start),
            goal=turned(goal),
            pusher_start=None,
            raw={},
        )

    def body_model(self) -> SliderPusher:
        """The slider in its body frame, the frame of a plan's headings: :meth:`model` for
        a rectangle; for a polygon, its vertices as given, with face 0's contact range
        where it contains the foot (its outline is what drawings and geometry use)."""
        if not self.slider.is_polygon:
            return replace(self, slider=self.slider.on_face(0)).model()
        shape = self.slider.shape
        f = shape.face(0)
        contact = (f.c_min, f.c_max) if f.c_min < 0.0 < f.c_max else (-shape.size, shape.size)
        beta, kind = shape.beta(self.slider.beta)
        return SliderPusher.from_outline(shape.vertices, contact, self.pusher.radius, beta, kind)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable mapping in the scenario schema; parsing it gives an equal scenario.

        Optional entries that are unset (headings, acceleration limits, workspace) are
        left out.

        Examples
        --------
        >>> d = default_scenario().to_dict()
        >>> d["start"], d["pusher"]
        ({'x': 0.0, 'y': 0.0}, {'radius': 0.2, 'max_speed': 20.0, 'max_turn_rate': 5.0})
        >>> parse_scenario(d) == default_scenario()
        True
        """

        def pose(p: Pose) -> dict[str, float]:
            out = {"x": p.x, "y": p.y}
            if p.heading is not None:
                out["heading"] = p.heading
            return out

        pusher: dict[str, float] = {
            "radius": self.pusher.radius,
            "max_speed": self.pusher.max_speed,
            "max_turn_rate": self.pusher.max_turn_rate,
        }
        if self.pusher.max_accel is not None:
            pusher["max_accel"] = self.pusher.max_accel
        if self.pusher.max_angular_accel is not None:
            pusher["max_angular_accel"] = self.pusher.max_angular_accel
        out: dict[str, Any] = {
            "slider": (
                {"polygon": [list(v) for v in self.slider.polygon], "beta": self.slider.beta}
                if self.slider.polygon is not None
                else {"width": self.slider.width, "length": self.slider.length, "beta": self.slider.beta}
            ),
            "pusher": pusher,
            "start": pose(self.start),
            "goal": pose(self.goal),
            "clearance": self.clearance,
            "obstacles": [poly.tolist() for poly in self.obstacles],
        }
        if self.workspace is not None:
            ws = self.workspace
            out["workspace"] = {"xmin": ws.xmin, "xmax": ws.xmax, "ymin": ws.ymin, "ymax": ws.ymax}
        if self.margins.any:
            out["margins"] = {"contact": self.margins.contact, "limits": self.margins.limits}
        if self.pusher_start is not None:
            p = self.pusher_start
            out["pusher_start"] = {"x": p.x, "y": p.y, "heading": p.heading}
        return out

    def with_margins(self, margins: Margins) -> Scenario:
        """The same scenario with other :attr:`margins` (its :attr:`raw` rewritten to match)."""
        if not isinstance(margins, Margins):
            raise InvalidInputError(f"margins: expected a Margins, got {_show(margins)}")
        raw = {key: value for key, value in self.raw.items() if key != "margins"}
        if margins.any:
            raw["margins"] = {"contact": margins.contact, "limits": margins.limits}
        return replace(self, margins=margins, raw=raw)

    def with_pusher(self, pusher: PusherSpec) -> Scenario:
        """The same scenario with another pusher (its :attr:`raw` rewritten to match)."""
        if not isinstance(pusher, PusherSpec):
            raise InvalidInputError(f"pusher: expected a PusherSpec, got {_show(pusher)}")
        moved = replace(self, pusher=pusher, raw={})
        return replace(moved, raw={**self.raw, "pusher": moved.raw["pusher"]})

    def for_planning(self) -> Scenario:
        """The problem the planner solves: every pusher limit scaled by ``margins.scale``.

        The contact share stays in :attr:`margins` (step 1 and the joint stage read it);
        the limits share is spent, so that the result is its own planning problem.
        """
        if self.margins.limits == 0.0:
            return self
        return replace(
            self, pusher=self.pusher.scaled(self.margins.scale), margins=Margins(self.margins.contact), raw={}
        )


# --------------------------------------------------------------------------------------
# parsing and loading
# --------------------------------------------------------------------------------------


def _pose(path: str, value: object, at: Pose | None = None) -> Pose:
    """A pose; with ``at``, one that gives only a heading stands at ``at``'s position."""
    if at is not None and isinstance(value, Mapping) and "heading" in value and not {"x", "y"} & set(value):
        _section(path, value, ((), ("heading",)))
        return Pose(at.x, at.y, _number(f"{path}.heading", value["heading"], finite_hint=" (radians)"))
    sec = _section(path, value, _POSE_KEYS)
    x = _number(f"{path}.x", sec["x"])
    y = _number(f"{path}.y", sec["y"])
    heading = sec.get("heading")
    if heading is not None:
        heading = _number(f"{path}.heading", heading, finite_hint=" (radians)")
    return Pose(x, y, heading)


def _slider(value: object) -> SliderSpec:
    sec = _section("slider", value, _SLIDER_KEYS)
    beta = sec.get("beta")
    beta = "uniform" if beta is None else beta
    if "polygon" in sec:
        for key in ("width", "length"):
            if key in sec:
                raise InvalidInputError(
                    f"slider.{key}: expected either width and length or a polygon, not both"
                )
        return SliderSpec.of_polygon(_convex("slider.polygon", sec["polygon"]).vertices, beta)
    for key in ("width", "length"):
        if key not in sec:
            raise InvalidInputError(f"slider.{key}: missing required key")
    return SliderSpec(sec["width"], sec["length"], beta)


def _build(data: object) -> Scenario:
    allowed = (*_TOP_REQUIRED, *_TOP_OPTIONAL)
    if not isinstance(data, Mapping):
        raise InvalidInputError(
            f"expected a mapping with keys {', '.join(allowed)} at top level, got {_show(data)}"
        )
    for key in data:
        if key not in allowed:
            raise InvalidInputError(
                f"unknown key {key!r} at top level (expected one of: {', '.join(allowed)})"
            )
    for key in _TOP_REQUIRED:
        if key not in data:
            raise InvalidInputError(f"{key}: missing required section")
    slider_spec = _slider(data["slider"])
    pusher = _section("pusher", data["pusher"], _PUSHER_KEYS)
    pusher_limits = PusherSpec(
        pusher["radius"],
        pusher["max_speed"],
        pusher["max_turn_rate"],
        pusher.get("max_accel"),
        pusher.get("max_angular_accel"),
    )
    start = _pose("start", data["start"])
    goal = _pose("goal", data["goal"], at=start)
    pusher_start = data.get("pusher_start")
    if pusher_start is not None:
        ps = _section("pusher_start", pusher_start, _PUSHER_START_KEYS)
        pusher_start = PusherStart(ps["x"], ps["y"], ps["heading"])
    clearance = data.get("clearance")
    clearance = DEFAULT_CLEARANCE if clearance is None else clearance
    obstacles = data.get("obstacles")
    obstacles = [] if obstacles is None else obstacles
    if isinstance(obstacles, (str, bytes)) or not isinstance(obstacles, Sequence):
        raise InvalidInputError(f"obstacles: expected a list of polygons, got {_show(obstacles)}")
    workspace = data.get("workspace")
    if workspace is not None:
        ws = _section("workspace", workspace, _WORKSPACE_KEYS)
        workspace = Workspace(ws["xmin"], ws["xmax"], ws["ymin"], ws["ymax"])
    margins = data.get("margins")
    return Scenario(
        slider=slider_spec,
        pusher=pusher_limits,
        start=start,
        goal=goal,
        obstacles=tuple(obstacles),
        clearance=clearance,
        workspace=workspace,
        margins=Margins() if margins is None else _margins(margins),
        pusher_start=pusher_start,
        raw=copy.deepcopy(dict(data)),
    )


def parse_scenario(data: Mapping[str, Any], source: str = _DEFAULT_SOURCE) -> Scenario:
    """Validate a scenario mapping (as read from YAML or JSON) and build the :class:`Scenario`.

    Parameters
    ----------
    data : mapping
        The scenario in the schema of this module's docstring.
    source : str
        Where ``data`` came from (a file name); when given, error messages start with
        ``"<source>: "``.

    Returns
    -------
    Scenario
        With :attr:`Scenario.raw` a deep copy of ``data``.

    Raises
    ------
    InvalidInputError
        If a field is missing, unknown, of the wrong type or out of range; the one-line
        message names the field by its path (e.g. ``obstacles[1][0]``).

    Examples
    --------
    >>> s = parse_scenario({
    ...     "slider": {"width": 1.0, "length": 1.0, "beta": "uniform"},
    ...     "pusher": {"radius": 0.2, "max_speed": 20.0, "max_turn_rate": 5.0},
    ...     "start": {"x": 0, "y": 0}, "goal": {"x": 8, "y": 8, "heading": 0.0},
    ...     "obstacles": [[[2, 2.5], [4.5, 2.5], [4.5, 4], [2, 4], [2, 2.5]]],
    ... })
    >>> s.goal, s.obstacles[0].shape, s.clearance
    (Pose(x=8.0, y=8.0, heading=0.0), (4, 2), 0.01)
    >>> parse_scenario({"slider": {"width": -1.0, "length": 1.0}})
    Traceback (most recent call last):
        ...
    flatpush.errors.InvalidInputError: pusher: missing required section
    """
    try:
        return _build(data)
    except InvalidInputError as exc:
        if source == _DEFAULT_SOURCE:
            raise
        raise InvalidInputError(f"{source}: {exc}") from None


class _ScenarioLoader(yaml.SafeLoader):
    """Safe YAML loader that reads ``1e3`` as a float (YAML 1.2) and rejects duplicate keys."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
                seen.add(key)
            except TypeError:  # unhashable key: SafeLoader reports it below
                continue
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    None, None, f"found duplicate key {key!r}", key_node.start_mark
                )
        return super().construct_mapping(node, deep=deep)


_ScenarioLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+|[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?)$"),
    list("-+0123456789."),
)


def _json_object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise InvalidInputError(f"duplicate key {key!r}")
        out[key] = value
    return out


def _parse_text(text: str, source: str, fmt: str) -> Scenario:
    """Parse the scenario in ``text`` (``fmt`` is ``'json'`` or ``'yaml'``)."""
    data: object
    if fmt == "json":
        try:
            data = json.loads(text, object_pairs_hook=_json_object)
        except json.JSONDecodeError as exc:
            raise InvalidInputError(
                f"{source}: invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"
            ) from None
        except InvalidInputError as exc:
            raise InvalidInputError(f"{source}: invalid JSON: {exc}") from None
    else:
        try:
            data = yaml.load(text, Loader=_ScenarioLoader)  # a SafeLoader subclass: safe
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
            problem = "; ".join(p for p in (exc.context, exc.problem) if p) or "syntax error"
            raise InvalidInputError(f"{source}: invalid YAML{where}: {problem}") from None
        except yaml.YAMLError as exc:
            message = " ".join(str(exc).split())
            raise InvalidInputError(f"{source}: invalid YAML: {message}") from None
    if data is None:
        raise InvalidInputError(f"{source}: expected a scenario mapping, got an empty document")
    return parse_scenario(data, source=source)  # type: ignore[arg-type, unused-ignore]  # unused with mypy 2.5


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file (``.yaml``, ``.yml`` or ``.json``).

    Parameters
    ----------
    path : str or path-like
        The scenario file. ``.json`` files are read with :mod:`json` (for exact error
        positions), the others with a safe YAML loader.

    Returns
    -------
    Scenario

    Raises
    ------
    InvalidInputError
        If the file is missing, unreadable or not valid YAML/JSON, or the scenario is
        invalid; the message starts with the file name.

    Examples
    --------
    >>> load_scenario("no/such/file.yaml")
    Traceback (most recent call last):
        ...
    flatpush.errors.InvalidInputError: no/such/file.yaml: no such scenario file
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in _SUFFIXES:
        raise InvalidInputError(
            f"{p}: expected a scenario file ending in {', '.join(_SUFFIXES)}, got {suffix or 'no suffix'!r}"
        )
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InvalidInputError(f"{p}: no such scenario file") from None
    except UnicodeDecodeError:
        raise InvalidInputError(f"{p}: cannot read the scenario file (not UTF-8 text)") from None
    except OSError as exc:
        raise InvalidInputError(f"{p}: cannot read the scenario file ({exc.strerror or exc})") from None
    return _parse_text(text, str(p), "json" if suffix == ".json" else "yaml")


def default_scenario() -> Scenario:
    """The built-in scenario (package data ``flatpush/data/default.yaml``).

    It mirrors the paper's experiment: a = b = 1 m, r = 0.2 m, ``|v_p| <= 20`` m/s,
    ``|omega_p| <= 5`` rad/s, uniform-pressure beta, from (0, 0) to (8, 8) past four
    polygons (two of them non-convex) that block the straight line.

    Examples
    --------
    >>> s = default_scenario()
    >>> (s.start.x, s.start.y), (s.goal.x, s.goal.y), len(s.obstacles)
    ((0.0, 0.0), (8.0, 8.0), 4)
    """
    resource = resources.files("flatpush").joinpath("data").joinpath("default.yaml")
    return _parse_text(resource.read_text(encoding="utf-8"), "flatpush/data/default.yaml", "yaml")
