"""Reading a scenario: from a mapping, a YAML or JSON text, a file, or the built-in default."""

from __future__ import annotations

import copy
import json
import os
import re
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from .._validate import _is_real_scalar
from ..errors import InvalidInputError
from ..limits import DRIVES, Limits
from .checks import number, optional_positive, section, show_value
from .spec import DEFAULT_CLEARANCE, Margins, Pose, PusherSpec, PusherStart, Scenario, SliderSpec, Workspace

__all__ = ["default_scenario", "load_scenario", "parse_scenario"]


_DEFAULT_SOURCE = "<scenario>"

_TOP_REQUIRED = ("slider", "pusher", "start", "goal")
_TOP_OPTIONAL = ("clearance", "obstacles", "workspace", "margins", "pusher_start")
_SLIDER_KEYS = ((), ("width", "length", "polygon", "parts", "center", "beta"))
_PUSHER_START_KEYS = (("x", "y"), ("heading",))
_PUSHER_KEYS = (("radius", "max_speed"), ("max_turn_rate", "max_accel", "max_angular_accel", "drive"))
_POSE_KEYS = (("x", "y"), ("heading",))
_MARGIN_KEYS = ((), ("contact", "limits"))
_WORKSPACE_KEYS = (("xmin", "xmax", "ymin", "ymax"), ())
_SUFFIXES = (".yaml", ".yml", ".json")


def _margins(value: object) -> Margins:
    if _is_real_scalar(value):
        return Margins(value, value)  # type: ignore[arg-type]
    if not isinstance(value, Mapping):
        raise InvalidInputError(
            f"margins: expected a number or a mapping with keys contact, limits, got {show_value(value)}"
        )
    sec = section("margins", value, _MARGIN_KEYS)
    return Margins(sec.get("contact", 0.0) or 0.0, sec.get("limits", 0.0) or 0.0)


def _pose(path: str, value: object, at: Pose | None = None) -> Pose:
    """A pose; with ``at``, one that gives only a heading stands at ``at``'s position."""
    if at is not None and isinstance(value, Mapping) and "heading" in value and not {"x", "y"} & set(value):
        section(path, value, ((), ("heading",)))
        return Pose(at.x, at.y, number(f"{path}.heading", value["heading"], finite_hint=" (radians)"))
    sec = section(path, value, _POSE_KEYS)
    x = number(f"{path}.x", sec["x"])
    y = number(f"{path}.y", sec["y"])
    heading = sec.get("heading")
    if heading is not None:
        heading = number(f"{path}.heading", heading, finite_hint=" (radians)")
    return Pose(x, y, heading)


def _pusher(keys: Mapping[str, Any]) -> PusherSpec:
    """The pusher of a scenario file's ``pusher`` section, each value checked under its
    ``pusher.`` name."""
    drive = keys.get("drive")
    drive = "unicycle" if drive is None else drive
    if drive not in DRIVES:
        raise InvalidInputError(f"pusher.drive: expected 'unicycle' or 'holonomic', got {show_value(drive)}")
    speed = number("pusher.max_speed", keys["max_speed"], "> 0")
    accel = optional_positive("pusher.max_accel", keys.get("max_accel"))
    if drive == "holonomic":
        for key in ("max_turn_rate", "max_angular_accel"):
            if keys.get(key) is not None:
                raise InvalidInputError(
                    f"pusher.{key}: expected none for a holonomic pusher (it has no heading; "
                    "max_accel bounds its whole acceleration)"
                )
        return PusherSpec(keys["radius"], Limits.holonomic(speed, accel))
    if "max_turn_rate" not in keys:
        raise InvalidInputError("pusher.max_turn_rate: missing required key")
    limits = Limits(
        speed,
        number("pusher.max_turn_rate", keys["max_turn_rate"], "> 0"),
        accel,
        optional_positive("pusher.max_angular_accel", keys.get("max_angular_accel")),
    )
    return PusherSpec(keys["radius"], limits)


def _slider(value: object) -> SliderSpec:
    sec = section("slider", value, _SLIDER_KEYS)
    beta = sec.get("beta")
    beta = "uniform" if beta is None else beta
    shapes = [key for key in ("polygon", "parts") if key in sec]
    if shapes:
        for key in ("width", "length", "parts"):
            if key in sec and key != shapes[0]:
                raise InvalidInputError(
                    f"slider.{key}: expected either width and length, a polygon or parts, not both"
                )
        center = sec.get("center")
        if center is not None:
            center = _center(center)
        if "parts" in sec:
            return SliderSpec(1.0, 1.0, beta, center=center, parts=sec["parts"])
        return SliderSpec.of_polygon(sec["polygon"], beta, center=center)
    for key in ("width", "length"):
        if key not in sec:
            raise InvalidInputError(f"slider.{key}: missing required key")
    if sec.get("center") is not None:
        raise InvalidInputError(
            "slider.center: expected a polygon or parts with it (a rectangle's centre is its middle)"
        )
    return SliderSpec(sec["width"], sec["length"], beta)


def _center(value: object) -> tuple[float, float]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 2:
        raise InvalidInputError(f"slider.center: expected [x, y], got {show_value(value)}")
    return number("slider.center[0]", value[0]), number("slider.center[1]", value[1])


def _centre_pose(slider: SliderSpec, path: str, pose: Pose) -> Pose:
    """The centre's pose of a body origin's ``pose`` (the file's), where they differ."""
    if slider.origin_is_center:
        return pose
    if pose.heading is None:
        raise InvalidInputError(
            f"{path}.heading: expected a heading where slider.center is off the body origin "
            "(the centre's position depends on it)"
        )
    x, y = slider.center_at(pose.x, pose.y, pose.heading)
    return Pose(float(x), float(y), pose.heading)


def _build(data: object) -> Scenario:
    allowed = (*_TOP_REQUIRED, *_TOP_OPTIONAL)
    if not isinstance(data, Mapping):
        raise InvalidInputError(
            f"expected a mapping with keys {', '.join(allowed)} at top level, got {show_value(data)}"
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
    pusher = section("pusher", data["pusher"], _PUSHER_KEYS)
    pusher_limits = _pusher(pusher)
    origin = _pose("start", data["start"])
    start = _centre_pose(slider_spec, "start", origin)
    goal = _centre_pose(slider_spec, "goal", _pose("goal", data["goal"], at=origin))
    pusher_start = data.get("pusher_start")
    if pusher_start is not None:
        ps = section("pusher_start", pusher_start, _PUSHER_START_KEYS)
        heading = ps.get("heading")
        if heading is None:  # a holonomic pusher has none
            if not pusher_limits.limits.is_holonomic:
                raise InvalidInputError("pusher_start.heading: missing required key")
            heading = 0.0
        pusher_start = PusherStart(ps["x"], ps["y"], heading)
    clearance = data.get("clearance")
    clearance = DEFAULT_CLEARANCE if clearance is None else clearance
    obstacles = data.get("obstacles")
    obstacles = [] if obstacles is None else obstacles
    if isinstance(obstacles, (str, bytes)) or not isinstance(obstacles, Sequence):
        raise InvalidInputError(f"obstacles: expected a list of polygons, got {show_value(obstacles)}")
    workspace = data.get("workspace")
    if workspace is not None:
        ws = section("workspace", workspace, _WORKSPACE_KEYS)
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
