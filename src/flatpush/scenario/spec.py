"""The scenario's data: slider, pusher, poses, margins, workspace and the scenario itself."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError
from ..geometry import body_points_at
from ..limits import Limits
from ..model import SliderPusher, wrap_angle
from ..outline import Outline
from ..polygon import ConvexPolygon
from .checks import (
    beta_value,
    cached_slider_shape,
    number,
    show_value,
    simple_polygon,
    slider_shape,
)

__all__ = [
    "DEFAULT_CLEARANCE",
    "MAX_MARGIN",
    "SAME_POSITION",
    "Margins",
    "Pose",
    "PusherSpec",
    "PusherStart",
    "Scenario",
    "SliderSpec",
    "Workspace",
]

DEFAULT_CLEARANCE = 0.01
"""Clearance [m] used when a scenario gives none."""

SAME_POSITION = 1e-6
"""Distance between start and goal, relative to the slider's larger side, below which the
slider counts as already at the goal's position."""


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
        Polygon vertices [m] in the body frame, counter-clockwise, convex or not
        (:class:`flatpush.outline.Outline`); ``width`` and ``length`` then follow from it
        (build one with :meth:`of_polygon`).
    face : int
        The face :meth:`Scenario.model` pushes, 0 by default (the planner's face search
        sets it for each push).
    center : (x, y), optional
        The centre of the limit surface (the flat output) in the body frame [m]; by default
        the area centroid, or the origin itself where the centroid lies within
        :data:`flatpush.polygon.CENTROID_TOLERANCE` of it.
    parts : tuple of polygons, optional
        Convex parts whose union is the polygon (:func:`flatpush.outline.outline_from_parts`),
        as given; ``polygon`` is then their outline.

    Examples
    --------
    >>> SliderSpec(1, 1)
    SliderSpec(width=1.0, length=1.0, beta='uniform', polygon=None, face=0, center=None, parts=None)
    >>> SliderSpec.of_polygon([[-1, -1], [2, -1], [-1, 2]]).width
    3.0
    """

    width: float
    length: float
    beta: str | float = "uniform"
    polygon: tuple[tuple[float, float], ...] | None = None
    face: int = 0
    center: tuple[float, float] | None = None
    parts: tuple[tuple[tuple[float, float], ...], ...] | None = None

    def __post_init__(self) -> None:
        if self.polygon is not None or self.parts is not None:
            ring = slider_shape(self.polygon, self.center, self.parts).ring
            extent = np.ptp(ring, axis=0)
            object.__setattr__(self, "polygon", _points(ring))
            if self.parts is not None:
                object.__setattr__(self, "parts", tuple(_points(p) for p in self.parts))
            if self.center is not None:
                object.__setattr__(self, "center", tuple(float(v) for v in np.asarray(self.center)))
            object.__setattr__(self, "width", float(extent[0]))
            object.__setattr__(self, "length", float(extent[1]))
        elif self.center is not None:
            raise InvalidInputError(
                "slider.center: expected a polygon slider (a rectangle's centre is its middle)"
            )
        object.__setattr__(self, "width", number("slider.width", self.width, "> 0"))
        object.__setattr__(self, "length", number("slider.length", self.length, "> 0"))
        object.__setattr__(self, "beta", beta_value("slider.beta", self.beta))
        if not isinstance(self.face, int) or not 0 <= self.face < len(self.shape.vertices):
            raise InvalidInputError(
                f"slider.face: expected a face index of the slider, got {show_value(self.face)}"
            )
        self.shape.beta(self.beta)  # refuses uniform pressure about a centre off the centroid

    @classmethod
    def of_polygon(cls, vertices: Any, beta: str | float = "uniform", center: Any = None) -> SliderSpec:
        """The slider of a polygon's vertices [m] (and its centre)."""
        return cls(1.0, 1.0, beta, polygon=vertices, center=center)

    @property
    def shape(self) -> ConvexPolygon | Outline:
        """The slider about its centre: a :class:`~flatpush.polygon.ConvexPolygon` (a
        rectangle's four corners where no polygon is given) when it is convex with its
        centre at the origin, else an :class:`~flatpush.outline.Outline` with the centre
        at the origin."""
        if self.polygon is None:
            return ConvexPolygon.rectangle(self.width, self.length)
        return cached_slider_shape(self.polygon, self.center, self.parts).shape

    @property
    def is_polygon(self) -> bool:
        """Whether the slider was given as a polygon."""
        return self.polygon is not None

    @property
    def offset(self) -> NDArray[np.float64]:
        """The centre of the limit surface in the body frame [m], shape (2,): zero where the
        body origin is the centre."""
        if self.polygon is None:
            return np.zeros(2)
        return cached_slider_shape(self.polygon, self.center, self.parts).offset

    @property
    def origin_is_center(self) -> bool:
        """Whether the body origin is the centre of the limit surface."""
        return not np.any(self.offset)

    def origin_at(self, x_s: Any, y_s: Any, theta_s: Any) -> NDArray[np.float64]:
        """The body origin's position at poses of the centre [m], shape ``(..., 2)``:
        ``p_s - R(theta_s) offset``."""
        return body_points_at(x_s, y_s, theta_s, -self.offset[None, :])[..., 0, :]

    def center_at(self, x_o: Any, y_o: Any, theta: Any) -> NDArray[np.float64]:
        """The centre's position at poses of the body origin [m], shape ``(..., 2)``:
        ``p_o + R(theta) offset``."""
        return body_points_at(x_o, y_o, theta, self.offset[None, :])[..., 0, :]

    def on_face(self, k: int) -> SliderSpec:
        """The same slider, pushed on face ``k``."""
        return replace(self, face=k)


def _points(vertices: Any) -> tuple[tuple[float, float], ...]:
    return tuple((float(x), float(y)) for x, y in np.asarray(vertices, dtype=np.float64))


@dataclass(frozen=True)
class PusherSpec:
    """The pusher disk and the limits on its motion, as a unicycle or a holonomic disk.

    Parameters
    ----------
    radius : float
        Radius r of the disk [m], >= 0 (0 is a point pusher).
    limits : Limits
        The limits on the pusher's inputs, as the planner and the controllers take them.

    Examples
    --------
    >>> PusherSpec(0.2, Limits(20, 5)).limits
    Limits(max_speed=20.0, max_turn_rate=5.0, max_accel=None, max_angular_accel=None, drive='unicycle')
    """

    radius: float
    limits: Limits

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", number("pusher.radius", self.radius, ">= 0"))
        if not isinstance(self.limits, Limits):
            raise InvalidInputError(f"pusher.limits: expected a Limits, got {type(self.limits).__name__}")

    def scaled(self, factor: float) -> PusherSpec:
        """The same pusher with every limit multiplied by ``factor`` > 0."""
        return replace(self, limits=self.limits.scaled(factor))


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
        object.__setattr__(self, "x", number("x", self.x))
        object.__setattr__(self, "y", number("y", self.y))
        if self.heading is not None:
            object.__setattr__(self, "heading", number("heading", self.heading, finite_hint=" (radians)"))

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
            value = number(f"margins.{name}", getattr(self, name), finite_hint=f" in [0, {MAX_MARGIN:g}]")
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
        object.__setattr__(self, "x", number("pusher_start.x", self.x))
        object.__setattr__(self, "y", number("pusher_start.y", self.y))
        object.__setattr__(
            self, "heading", number("pusher_start.heading", self.heading, finite_hint=" (radians)")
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
            object.__setattr__(self, name, number(f"workspace.{name}", getattr(self, name)))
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
        Slider positions [m] and optional headings [rad] (body y-axis, as in the paper):
        the positions of the centre of the limit surface, the flat output. A scenario file
        gives those of the body origin; :func:`parse_scenario` converts them
        (:meth:`SliderSpec.center_at`) and :meth:`to_dict` back (:meth:`file_pose`).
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
    >>> s = Scenario(SliderSpec(1, 1), PusherSpec(0.2, Limits(20, 5)), Pose(0, 0), Pose(8, 8))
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
                    f"{name}: expected a {kind.__name__}, got {show_value(getattr(self, name))}"
                )
        if self.workspace is not None and not isinstance(self.workspace, Workspace):
            raise InvalidInputError(
                f"workspace: expected a Workspace or None, got {show_value(self.workspace)}"
            )
        if not isinstance(self.margins, Margins):
            raise InvalidInputError(f"margins: expected a Margins, got {show_value(self.margins)}")
        if self.pusher_start is not None and not isinstance(self.pusher_start, PusherStart):
            raise InvalidInputError(
                f"pusher_start: expected a PusherStart or None, got {show_value(self.pusher_start)}"
            )
        object.__setattr__(self, "clearance", number("clearance", self.clearance, ">= 0"))
        obstacles = self.obstacles
        if isinstance(obstacles, (str, bytes)) or not isinstance(obstacles, (Sequence, np.ndarray)):
            raise InvalidInputError(f"obstacles: expected a list of polygons, got {show_value(obstacles)}")
        object.__setattr__(
            self,
            "obstacles",
            tuple(simple_polygon(f"obstacles[{i}]", poly) for i, poly in enumerate(obstacles)),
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
        >>> from flatpush.scenario import default_scenario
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
        a rectangle; for a polygon, its vertices and convex parts about the centre of the
        limit surface, with face 0's contact range where it contains the foot (its outline
        is what drawings and geometry use)."""
        if not self.slider.is_polygon:
            return replace(self, slider=self.slider.on_face(0)).model()
        shape = self.slider.shape
        f = shape.face(0)
        contact = (f.c_min, f.c_max) if f.c_min < 0.0 < f.c_max else (-shape.size, shape.size)
        beta, kind = shape.beta(self.slider.beta)
        return SliderPusher.from_outline(shape.vertices, contact, self.pusher.radius, beta, kind, shape.parts)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable mapping in the scenario schema; parsing it gives an equal scenario.

        Optional entries that are unset (headings, acceleration limits, workspace) are
        left out.

        Examples
        --------
        >>> from flatpush.scenario import default_scenario, parse_scenario
        >>> d = default_scenario().to_dict()
        >>> d["start"], d["pusher"]
        ({'x': 0.0, 'y': 0.0}, {'radius': 0.2, 'max_speed': 20.0, 'max_turn_rate': 5.0})
        >>> parse_scenario(d) == default_scenario()
        True
        """

        limits = self.pusher.limits
        pusher: dict[str, Any] = {"radius": self.pusher.radius, "max_speed": limits.max_speed}
        if limits.is_holonomic:
            pusher["drive"] = limits.drive
        else:
            pusher["max_turn_rate"] = limits.max_turn_rate
        if limits.max_accel is not None:
            pusher["max_accel"] = limits.max_accel
        if limits.max_angular_accel is not None:
            pusher["max_angular_accel"] = limits.max_angular_accel
        spec = self.slider
        slider: dict[str, Any] = {"width": spec.width, "length": spec.length}
        if spec.parts is not None:
            slider = {"parts": [[list(v) for v in part] for part in spec.parts]}
        elif spec.polygon is not None:
            slider = {"polygon": [list(v) for v in spec.polygon]}
        if spec.center is not None:
            slider["center"] = list(spec.center)
        out: dict[str, Any] = {
            "slider": {**slider, "beta": spec.beta},
            "pusher": pusher,
            "start": self.file_pose(self.start),
            "goal": self.file_pose(self.goal),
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

    def file_pose(self, pose: Pose) -> dict[str, float]:
        """A pose of the centre as a scenario file gives it: the body origin's position
        (:meth:`SliderSpec.origin_at`) and the heading where there is one."""
        x, y = pose.x, pose.y
        if not self.slider.origin_is_center and pose.heading is not None:
            x, y = (float(v) for v in self.slider.origin_at(x, y, pose.heading))
        out = {"x": x, "y": y}
        if pose.heading is not None:
            out["heading"] = pose.heading
        return out

    def with_margins(self, margins: Margins) -> Scenario:
        """The same scenario with other :attr:`margins` (its :attr:`raw` rewritten to match)."""
        if not isinstance(margins, Margins):
            raise InvalidInputError(f"margins: expected a Margins, got {show_value(margins)}")
        raw = {key: value for key, value in self.raw.items() if key != "margins"}
        if margins.any:
            raw["margins"] = {"contact": margins.contact, "limits": margins.limits}
        return replace(self, margins=margins, raw=raw)

    def with_pusher(self, pusher: PusherSpec) -> Scenario:
        """The same scenario with another pusher (its :attr:`raw` rewritten to match)."""
        if not isinstance(pusher, PusherSpec):
            raise InvalidInputError(f"pusher: expected a PusherSpec, got {show_value(pusher)}")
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
