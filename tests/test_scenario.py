"""Tests of the scenario file format (flatpush.scenario)."""

from __future__ import annotations

import copy
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon, box

from flatpush.errors import InvalidInputError
from flatpush.limits import Limits
from flatpush.model import SliderPusher
from flatpush.planning import Scenario, load_scenario, parse_scenario
from flatpush.scenario import (
    Margins,
    Pose,
    PusherSpec,
    SliderSpec,
    Workspace,
    default_scenario,
)
from flatpush.scenario import checks as scenario_module

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
VALID_EXAMPLES = [
    "accel-limits.yaml",
    "box-into-slot.yaml",
    "box-turn-in-place.yaml",
    "goal-in-obstacle.yaml",
    "pentagon-half-turn.yaml",
    "pocket.yaml",
    "slalom.yaml",
    "tabletop.yaml",
    "triangle-around-block.yaml",
    "tee-around-block.yaml",
    "two-blocks.yaml",
    "u-turn.yaml",
]


def base() -> dict[str, Any]:
    """A valid scenario mapping (two-blocks, with a workspace and headings)."""
    return {
        "slider": {"width": 1.0, "length": 1.0, "beta": "uniform"},
        "pusher": {"radius": 0.2, "max_speed": 20.0, "max_turn_rate": 5.0},
        "start": {"x": 0.0, "y": 0.0, "heading": 0.0},
        "goal": {"x": 8.0, "y": 8.0},
        "clearance": 0.01,
        "obstacles": [
            [[2.0, 2.5], [4.5, 2.5], [4.5, 4.0], [2.0, 4.0]],
            [[4.0, 5.0], [6.5, 5.0], [6.5, 6.5], [4.0, 6.5]],
        ],
        "workspace": {"xmin": -2, "xmax": 10, "ymin": -2, "ymax": 10},
    }


def with_(path: str, value: Any, data: dict[str, Any] | None = None) -> dict[str, Any]:
    """A copy of ``data`` (default :func:`base`) with the dotted ``path`` set to ``value``."""
    out = copy.deepcopy(base() if data is None else data)
    *parents, last = path.split(".")
    node: Any = out
    for key in parents:
        node = node[key]
    node[last] = value
    return out


def without(path: str) -> dict[str, Any]:
    out = base()
    *parents, last = path.split(".")
    node: Any = out
    for key in parents:
        node = node[key]
    del node[last]
    return out


def raises(data: Any, message: str) -> None:
    """``parse_scenario(data)`` raises InvalidInputError whose message is exactly ``message``."""
    with pytest.raises(InvalidInputError, match=f"^{re.escape(message)}$"):
        parse_scenario(data)


# --------------------------------------------------------------------------------------
# the example files
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", VALID_EXAMPLES)
def test_examples_parse(name: str) -> None:
    s = load_scenario(EXAMPLES / name)
    assert isinstance(s, Scenario)
    assert isinstance(s.model(), SliderPusher)
    assert parse_scenario(s.to_dict()) == s
    assert all(p.ndim == 2 and p.shape[1] == 2 and p.shape[0] >= 3 for p in s.obstacles)


def test_all_example_files_are_covered() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.yaml")) == sorted([*VALID_EXAMPLES, "bad-width.yaml"])


def test_bad_width_names_the_field_and_file() -> None:
    path = EXAMPLES / "bad-width.yaml"
    with pytest.raises(InvalidInputError, match=r"slider\.width: expected a number > 0, got -1\.0$") as info:
        load_scenario(path)
    assert str(info.value).startswith(str(path))


def test_goal_in_obstacle_parses() -> None:
    s = load_scenario(EXAMPLES / "goal-in-obstacle.yaml")
    assert Polygon(s.obstacles[0]).contains(Point(s.goal.x, s.goal.y))


def test_example_fields() -> None:
    s = load_scenario(EXAMPLES / "accel-limits.yaml")
    assert s.slider == SliderSpec(1.0, 0.6, 0.35)
    assert s.pusher == PusherSpec(0.1, Limits(2.0, 1.5, 1.0, 2.0))
    assert s.start == Pose(0.0, 0.0, -math.pi / 2)
    assert s.goal == Pose(9.0, 6.0, None)
    assert s.clearance == 0.1
    assert s.workspace is None
    assert s.model().beta == 0.35 and s.model().beta_model == "given"
    slalom = load_scenario(EXAMPLES / "slalom.yaml")
    assert slalom.workspace == Workspace(-5.0, 5.0, -2.0, 19.0)
    assert slalom.slider.beta == "limit_surface"
    assert slalom.model().beta_model == "limit_surface"
    assert slalom.raw["start"] == {"x": 0.0, "y": 0.0, "heading": 0.0}


# --------------------------------------------------------------------------------------
# the data model
# --------------------------------------------------------------------------------------


def test_defaults_and_types() -> None:
    data = base()
    del data["clearance"], data["obstacles"], data["workspace"], data["slider"]["beta"]
    s = parse_scenario(data)
    assert s.clearance == 0.01
    assert s.obstacles == ()
    assert s.workspace is None
    assert s.slider.beta == "uniform"
    assert s.pusher.limits.max_accel is None and s.pusher.limits.max_angular_accel is None
    assert s.goal.heading is None and s.start.heading == 0.0
    assert isinstance(s.workspace, type(None))


def test_integers_become_floats() -> None:
    s = parse_scenario(with_("goal", {"x": 8, "y": 8, "heading": 1}))
    assert type(s.goal.x) is float and type(s.goal.heading) is float
    assert type(s.workspace.xmin) is float  # type: ignore[union-attr]
    assert s.obstacles[0].dtype == np.float64


def test_nulls_mean_absent() -> None:
    data = base()
    data["clearance"] = None
    data["obstacles"] = None
    data["workspace"] = None
    data["slider"]["beta"] = None
    data["pusher"]["max_accel"] = None
    data["start"]["heading"] = None
    s = parse_scenario(data)
    assert (s.clearance, s.obstacles, s.workspace, s.slider.beta) == (0.01, (), None, "uniform")
    assert s.pusher.limits.max_accel is None and s.start.heading is None


def test_closing_vertex_is_dropped() -> None:
    square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    s = parse_scenario(with_("obstacles", [[*square, [0.0, 0.0]]]))
    np.testing.assert_array_equal(s.obstacles[0], square)


def test_obstacles_kept_as_given_and_read_only() -> None:
    clockwise = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]
    s = parse_scenario(with_("obstacles", [clockwise]))
    np.testing.assert_array_equal(s.obstacles[0], clockwise)
    with pytest.raises(ValueError, match="read-only"):
        s.obstacles[0][0, 0] = 5.0


def test_non_convex_obstacle_accepted() -> None:
    ell = [[0, 0], [3, 0], [3, 1], [1, 1], [1, 3], [0, 3]]
    s = parse_scenario(with_("obstacles", [ell]))
    assert Polygon(s.obstacles[0]).area == pytest.approx(5.0)


def test_raw_is_the_mapping_as_read_and_detached() -> None:
    data = base()
    s = parse_scenario(data)
    assert s.raw == data
    data["goal"]["x"] = 1.0
    assert s.raw["goal"]["x"] == 8.0
    json.dumps(s.raw)


def test_model() -> None:
    m = parse_scenario(base()).model()
    assert (m.width, m.length, m.pusher_radius, m.beta_model) == (1.0, 1.0, 0.2, "uniform")
    m2 = parse_scenario(with_("slider.beta", 0.3)).model()
    assert m2.beta == 0.3


def test_round_trip_and_json_serialisable() -> None:
    data = base()
    data["pusher"].update(max_accel=3.0, max_angular_accel=4.0)
    s = parse_scenario(data)
    d = s.to_dict()
    assert json.loads(json.dumps(d)) == d
    again = parse_scenario(d)
    assert again == s
    assert again.to_dict() == d
    assert set(d) == {"slider", "pusher", "start", "goal", "clearance", "obstacles", "workspace"}
    assert "heading" not in d["goal"] and d["start"]["heading"] == 0.0


def test_equality_ignores_raw_but_not_obstacles() -> None:
    s = parse_scenario(base())
    closed = base()
    closed["obstacles"][0].append(closed["obstacles"][0][0])
    assert parse_scenario(closed) == s  # different raw, same scenario
    moved = with_("obstacles", [[[2.0, 2.5], [4.5, 2.5], [4.5, 4.1], [2.0, 4.0]], base()["obstacles"][1]])
    assert parse_scenario(moved) != s
    assert parse_scenario(with_("obstacles", [])) != s
    assert s != "not a scenario"


def test_direct_construction_validates_and_fills_raw() -> None:
    s = Scenario(
        SliderSpec(1, 1),
        PusherSpec(0.2, Limits(20, 5)),
        Pose(0, 0),
        Pose(8, 8),
        obstacles=(np.array([[0, 1], [1, 1], [1, 2]]),),
    )
    assert s.raw == s.to_dict()
    assert s.obstacles[0].shape == (3, 2)
    with pytest.raises(InvalidInputError, match=r"^slider\.width: expected a number > 0, got 0\.0$"):
        SliderSpec(0.0, 1.0)
    with pytest.raises(InvalidInputError, match=r"^x: expected a finite number, got nan$"):
        Pose(float("nan"), 0.0)
    with pytest.raises(InvalidInputError, match=r"^heading: expected a number \(radians\), got 'up'$"):
        Pose(0.0, 0.0, "up")  # type: ignore[arg-type]
    with pytest.raises(
        InvalidInputError, match=r"^slider: expected a SliderSpec, got a mapping \{'width': 1\.0\}$"
    ):
        Scenario({"width": 1.0}, PusherSpec(0.2, Limits(20, 5)), Pose(0, 0), Pose(8, 8))  # type: ignore[arg-type]
    with pytest.raises(
        InvalidInputError, match=r"^workspace: expected a Workspace or None, got \(0, 1, 0, 1\)$"
    ):
        Scenario(
            SliderSpec(1, 1),
            PusherSpec(0.2, Limits(20, 5)),
            Pose(0, 0),
            Pose(8, 8),
            workspace=(0, 1, 0, 1),  # type: ignore[arg-type]
        )
    with pytest.raises(InvalidInputError, match=r"^obstacles: expected a list of polygons, got 5$"):
        Scenario(SliderSpec(1, 1), PusherSpec(0.2, Limits(20, 5)), Pose(0, 0), Pose(8, 8), obstacles=5)  # type: ignore[arg-type]


def test_pose_position_and_workspace_contains() -> None:
    np.testing.assert_array_equal(Pose(1.0, 2.0).position, [1.0, 2.0])
    ws = Workspace(0, 1, 0, 1)
    assert ws.contains(0.0, 1.0) and not ws.contains(1.5, 0.5)


def test_default_scenario() -> None:
    s = default_scenario()
    assert (s.start.x, s.start.y, s.goal.x, s.goal.y) == (0.0, 0.0, 8.0, 8.0)
    assert s.slider == SliderSpec(1.0, 1.0, "uniform")
    assert s.pusher == PusherSpec(0.2, Limits(20.0, 5.0))
    assert s.clearance == 0.01
    assert s.workspace == Workspace(-2.0, 10.0, -2.0, 10.0)
    assert 3 <= len(s.obstacles) <= 4
    polys = [Polygon(p) for p in s.obstacles]
    assert any(abs(p.convex_hull.area - p.area) > 1e-9 for p in polys)  # some non-convex
    # The straight line is blocked ...
    assert any(p.intersects(LineString([(0, 0), (8, 8)])) for p in polys)
    # ... the 1 x 1 slider squares at start and goal keep >= 0.3 from every polygon ...
    for x, y in [(0.0, 0.0), (8.0, 8.0)]:
        assert min(box(x - 0.5, y - 0.5, x + 0.5, y + 0.5).distance(p) for p in polys) >= 0.3
    # ... and a route exists with room: the free space eroded by the reach of slider and
    # pusher around the slider's centre (b/2 + r = 0.7, half-diagonal 0.71; 0.9 with the
    # disk) plus clearance joins start and goal.
    reach = 0.5 * s.slider.length + 2 * s.pusher.radius + s.clearance + 0.09
    ws = s.workspace
    assert ws is not None
    free = box(ws.xmin, ws.ymin, ws.xmax, ws.ymax).buffer(-reach, join_style="mitre")
    free = free.difference(shapely.union_all([p.buffer(reach) for p in polys]))
    parts = list(getattr(free, "geoms", [free]))
    assert any(part.contains(Point(0, 0)) and part.contains(Point(8, 8)) for part in parts)


# --------------------------------------------------------------------------------------
# input formats and files
# --------------------------------------------------------------------------------------


def test_json_file(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    path.write_text(json.dumps(base()), encoding="utf-8")
    assert load_scenario(path) == parse_scenario(base())


def test_yml_suffix_and_str_path(tmp_path: Path) -> None:
    path = tmp_path / "s.yml"
    path.write_text((EXAMPLES / "two-blocks.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    assert load_scenario(str(path)) == load_scenario(EXAMPLES / "two-blocks.yaml")


def test_yaml_exponents_are_numbers(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    text = (EXAMPLES / "two-blocks.yaml").read_text(encoding="utf-8")
    path.write_text(
        text.replace("max_speed: 20.0", "max_speed: 2e1").replace("clearance: 0.01", "clearance: 1.0e-2")
    )
    s = load_scenario(path)
    assert s.pusher.limits.max_speed == 20.0 and s.clearance == 0.01


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    with pytest.raises(InvalidInputError, match=f"^{re.escape(str(path))}: no such scenario file$"):
        load_scenario(path)


def test_unreadable_file(tmp_path: Path) -> None:
    path = tmp_path / "dir.yaml"
    path.mkdir()
    with pytest.raises(
        InvalidInputError, match=f"^{re.escape(str(path))}: cannot read the scenario file \\(.+\\)$"
    ):
        load_scenario(path)


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_bytes(b"slider: \xff\xfe\n")
    with pytest.raises(
        InvalidInputError, match=r"s\.yaml: cannot read the scenario file \(not UTF-8 text\)$"
    ):
        load_scenario(path)


def test_bad_suffix(tmp_path: Path) -> None:
    path = tmp_path / "s.txt"
    path.write_text("{}", encoding="utf-8")
    with pytest.raises(
        InvalidInputError,
        match=r"s\.txt: expected a scenario file ending in \.yaml, \.yml, \.json, got '\.txt'$",
    ):
        load_scenario(path)


def test_yaml_syntax_error(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("slider: {width: 1.0\npusher: [\n", encoding="utf-8")
    with pytest.raises(
        InvalidInputError, match=f"^{re.escape(str(path))}: invalid YAML at line \\d+, column \\d+: .+$"
    ) as info:
        load_scenario(path)
    assert "\n" not in str(info.value)


def test_yaml_duplicate_key(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("slider: {width: 1.0, width: 2.0}\n", encoding="utf-8")
    with pytest.raises(
        InvalidInputError, match=r"s\.yaml: invalid YAML at line 1, column 22: found duplicate key 'width'$"
    ):
        load_scenario(path)


def test_yaml_merge_keys_still_work(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    text = (EXAMPLES / "two-blocks.yaml").read_text(encoding="utf-8")
    text = text.replace("start: {x: 0.0, y: 0.0}", "start: &origin {x: 0.0, y: 0.0}")
    text = text.replace("goal: {x: 8.0, y: 8.0}", "goal: {<<: *origin, x: 8.0, y: 8.0}")
    path.write_text(text, encoding="utf-8")
    assert load_scenario(path).goal == Pose(8.0, 8.0)


def test_empty_yaml(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("# nothing\n", encoding="utf-8")
    with pytest.raises(
        InvalidInputError, match=r"s\.yaml: expected a scenario mapping, got an empty document$"
    ):
        load_scenario(path)


def test_json_syntax_error(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    path.write_text('{"slider": {"width": 1.0,}}', encoding="utf-8")
    with pytest.raises(
        InvalidInputError, match=r"s\.json: invalid JSON at line 1, column 26: Expecting property name"
    ):
        load_scenario(path)


def test_json_duplicate_key(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    path.write_text('{"slider": {"width": 1.0, "width": 2.0}}', encoding="utf-8")
    with pytest.raises(InvalidInputError, match=r"s\.json: invalid JSON: duplicate key 'width'$"):
        load_scenario(path)


def test_json_nan_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    path.write_text(json.dumps(with_("pusher.radius", float("nan"))), encoding="utf-8")
    with pytest.raises(
        InvalidInputError, match=r"s\.json: pusher\.radius: expected a finite number >= 0, got nan$"
    ):
        load_scenario(path)


def test_yaml_non_finite_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    text = (EXAMPLES / "two-blocks.yaml").read_text(encoding="utf-8")
    path.write_text(text.replace("max_speed: 20.0", "max_speed: .inf"), encoding="utf-8")
    with pytest.raises(InvalidInputError, match=r"pusher\.max_speed: expected a finite number > 0, got inf$"):
        load_scenario(path)
    path.write_text(text.replace("{x: 8.0, y: 8.0}", "{x: .nan, y: 8.0}"), encoding="utf-8")
    with pytest.raises(InvalidInputError, match=r"goal\.x: expected a finite number, got nan$"):
        load_scenario(path)


def test_source_prefix() -> None:
    with pytest.raises(
        InvalidInputError, match=r"^here\.yaml: slider\.width: expected a number > 0, got -1\.0$"
    ):
        parse_scenario(with_("slider.width", -1.0), source="here.yaml")


# --------------------------------------------------------------------------------------
# one test per validation message
# --------------------------------------------------------------------------------------

TOP_KEYS = "slider, pusher, start, goal, clearance, obstacles, workspace, margins, pusher_start"
PUSHER_KEYS = "radius, max_speed, max_turn_rate, max_accel, max_angular_accel, drive"


def test_top_level_not_a_mapping() -> None:
    raises([1, 2], f"expected a mapping with keys {TOP_KEYS} at top level, got [1, 2]")


def test_unknown_top_level_key() -> None:
    raises(with_("foo", 1), f"unknown key 'foo' at top level (expected one of: {TOP_KEYS})")


@pytest.mark.parametrize("section", ["slider", "pusher", "start", "goal"])
def test_missing_section(section: str) -> None:
    raises(without(section), f"{section}: missing required section")


@pytest.mark.parametrize("section", ["slider", "pusher", "start", "goal", "workspace"])
def test_section_not_a_mapping(section: str) -> None:
    keys = {
        "slider": "width, length, polygon, parts, center, beta",
        "pusher": PUSHER_KEYS,
        "start": "x, y, heading",
        "goal": "x, y, heading",
        "workspace": "xmin, xmax, ymin, ymax",
    }[section]
    raises(with_(section, [0, 0]), f"{section}: expected a mapping with keys {keys}, got [0, 0]")


def test_unknown_nested_key() -> None:
    data = base()
    data["pusher"]["speed"] = 3.0
    raises(data, f"pusher.speed: unknown key (expected one of: {PUSHER_KEYS})")
    raises(with_("start.theta", 0.0), "start.theta: unknown key (expected one of: x, y, heading)")


@pytest.mark.parametrize(
    "path",
    [
        "slider.width",
        "slider.length",
        "pusher.radius",
        "pusher.max_speed",
        "pusher.max_turn_rate",
        "start.x",
        "goal.y",
        "workspace.ymax",
    ],
)
def test_missing_key(path: str) -> None:
    raises(without(path), f"{path}: missing required key")


@pytest.mark.parametrize(
    ("path", "want"),
    [
        ("slider.width", "> 0"),
        ("slider.length", "> 0"),
        ("pusher.max_speed", "> 0"),
        ("pusher.max_turn_rate", "> 0"),
        ("pusher.max_accel", "> 0"),
        ("pusher.max_angular_accel", "> 0"),
        ("pusher.radius", ">= 0"),
        ("clearance", ">= 0"),
    ],
)
def test_out_of_range(path: str, want: str) -> None:
    raises(with_(path, -1.0), f"{path}: expected a number {want}, got -1.0")
    if want == "> 0":
        raises(with_(path, 0), f"{path}: expected a number > 0, got 0.0")
    else:
        assert parse_scenario(with_(path, 0))  # 0 is allowed: a point pusher, no margin


def test_exact_message_for_negative_width() -> None:
    raises(with_("slider.width", -1.0), "slider.width: expected a number > 0, got -1.0")


@pytest.mark.parametrize(
    ("value", "shown"),
    [
        ("1.0", "'1.0'"),
        (True, "true (a boolean)"),
        (None, "null"),
        ([1.0], "[1.0]"),
        ({"a": 1}, "a mapping {'a': 1}"),
    ],
)
def test_wrong_type(value: Any, shown: str) -> None:
    raises(
        with_("pusher.max_speed", value),
        f"pusher.max_speed: expected a number > 0, got {shown}",
    )


def test_long_values_are_shortened() -> None:
    with pytest.raises(InvalidInputError) as info:
        parse_scenario(with_("slider.width", "x" * 500))
    assert len(str(info.value)) < 120 and str(info.value).endswith("...")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite(value: float) -> None:
    raises(with_("slider.width", value), f"slider.width: expected a finite number > 0, got {value!r}")
    raises(with_("clearance", value), f"clearance: expected a finite number >= 0, got {value!r}")
    raises(with_("start.y", value), f"start.y: expected a finite number, got {value!r}")
    raises(with_("goal.heading", value), f"goal.heading: expected a finite number (radians), got {value!r}")
    raises(with_("workspace.xmin", value), f"workspace.xmin: expected a finite number, got {value!r}")


def test_coordinate_and_heading_types() -> None:
    raises(with_("start.x", "0"), "start.x: expected a number, got '0'")
    raises(with_("goal.heading", "north"), "goal.heading: expected a number (radians), got 'north'")
    raises(with_("goal.heading", False), "goal.heading: expected a number (radians), got false (a boolean)")


@pytest.mark.parametrize(
    ("value", "shown"),
    [("ellipse", "'ellipse'"), (-0.5, "-0.5"), (0, "0.0"), (math.nan, "nan"), (True, "true (a boolean)")],
)
def test_bad_beta(value: Any, shown: str) -> None:
    raises(
        with_("slider.beta", value),
        f"slider.beta: expected 'uniform', 'limit_surface' or a number > 0, got {shown}",
    )


def test_workspace_bounds_in_order() -> None:
    raises(with_("workspace.xmax", -3), "workspace.xmax: expected a number > xmin = -2.0, got -3.0")
    raises(with_("workspace.ymax", -2), "workspace.ymax: expected a number > ymin = -2.0, got -2.0")


def test_start_and_goal_inside_workspace() -> None:
    raises(
        with_("start.x", 12.0),
        "start: expected a point inside the workspace (x in [-2, 10], y in [-2, 10]), got (12, 0)",
    )
    raises(
        with_("goal.y", -2.5),
        "goal: expected a point inside the workspace (x in [-2, 10], y in [-2, 10]), got (8, -2.5)",
    )
    assert parse_scenario(with_("goal.y", 10.0)).goal.y == 10.0  # boundary is inside


def test_goal_where_the_slider_already_is() -> None:
    data = with_("goal", {"x": 0.0, "y": 0.0})
    expected = (
        "goal: expected a position more than 1e-06 m from the start's, or a heading other than "
        "the start's (modulo 2 pi) with both given; got (0, 0), where the slider already is"
    )
    raises(data, expected)
    raises(with_("start.heading", 0.5, data), expected)  # no goal heading asked
    raises(with_("goal.heading", 0.5 + 2 * np.pi, with_("start.heading", 0.5, data)), expected)
    # the same position with another heading is a loop to plan; a micron away is a push
    assert parse_scenario(with_("goal.heading", 0.6, with_("start.heading", 0.5, data))).goal.heading == 0.6
    assert parse_scenario(with_("goal.x", 2e-6, data)).goal.x == 2e-6


def test_obstacles_not_a_list() -> None:
    raises(with_("obstacles", {"a": 1}), "obstacles: expected a list of polygons, got a mapping {'a': 1}")
    raises(with_("obstacles", "square"), "obstacles: expected a list of polygons, got 'square'")


def test_obstacle_not_a_list() -> None:
    raises(
        with_("obstacles", [[[0, 0], [1, 0], [0, 1]], 3.0]),
        "obstacles[1]: expected a list of [x, y] vertices, got 3.0",
    )


@pytest.mark.parametrize(
    ("vertex", "shown"),
    [
        ([1.0], "[1.0]"),
        ([1.0, 2.0, 3.0], "[1.0, 2.0, 3.0]"),
        ([1.0, "a"], "[1.0, 'a']"),
        ([True, 1.0], "[True, 1.0]"),
        ([math.nan, 1.0], "[nan, 1.0]"),
        ("xy", "'xy'"),
        (None, "null"),
    ],
)
def test_bad_vertex(vertex: Any, shown: str) -> None:
    poly = [[0.0, 0.0], [1.0, 0.0], vertex, [0.0, 1.0]]
    raises(
        with_("obstacles", [poly]), f"obstacles[0][2]: expected a pair [x, y] of finite numbers, got {shown}"
    )


def test_too_few_vertices() -> None:
    good = [[0, 0], [1, 0], [0, 1]]
    raises(with_("obstacles", [good, [[0, 0], [1, 1]]]), "obstacles[1]: expected at least 3 vertices, got 2")
    raises(
        with_("obstacles", [[[0, 0], [1, 1], [0, 0]]]),
        "obstacles[0]: expected at least 3 vertices, got 2 (after dropping the closing vertex)",
    )
    raises(with_("obstacles", [[]]), "obstacles[0]: expected at least 3 vertices, got 0")


def test_repeated_consecutive_vertex() -> None:
    raises(
        with_("obstacles", [[[0, 0], [1, 0], [1, 0], [0, 1]]]),
        "obstacles[0]: vertices [1] and [2] coincide at (1, 0); expected distinct consecutive vertices",
    )
    # closed twice: the last given vertex repeats the (dropped) closing one
    raises(
        with_("obstacles", [[[0, 0], [1, 0], [0, 1], [0, 0], [0, 0]]]),
        "obstacles[0]: vertices [3] and [4] coincide at (0, 0); expected distinct consecutive vertices",
    )


def test_collinear_polygon() -> None:
    raises(
        with_("obstacles", [[[0, 0], [1, 1], [2, 2], [3, 3]]]),
        "obstacles[0]: degenerate polygon: all 4 vertices are collinear (zero area); "
        "expected a polygon with non-zero area",
    )


@pytest.mark.parametrize(
    ("poly", "where"),
    [
        ([[0, 0], [2, 2], [2, 0], [0, 2]], "(1, 1)"),  # bow tie
        ([[0, 0], [4, 0], [4, 4], [1, -1], [0, 4]], None),  # an edge crosses another
        ([[0, 0], [2, 0], [2, 2], [1, 0], [0, 2]], "(1, 0)"),  # touches itself at a vertex
    ],
)
def test_self_intersecting_polygon(poly: list[list[float]], where: str | None) -> None:
    obstacles = [[[5, 5], [6, 5], [6, 6]], [[5, 7], [6, 7], [6, 8]], poly]
    with pytest.raises(
        InvalidInputError, match=r"^obstacles\[2\]: polygon is self-intersecting at \(\S+, \S+\)$"
    ) as info:
        parse_scenario(with_("obstacles", obstacles))
    if where is not None:
        assert str(info.value).endswith(where)


def test_other_invalid_polygon(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(
        scenario_module.shapely, "is_valid_reason", lambda geom: "Hole lies outside shell[0 0]"
    )
    raises(
        with_("obstacles", [[[0, 0], [1, 0], [0, 1]]]),
        "obstacles[0]: invalid polygon (Hole lies outside shell[0 0]); expected a simple polygon",
    )


def test_messages_are_one_line() -> None:
    bad: list[Any] = [
        with_("slider.width", "a\nb"),
        with_("obstacles", [[[0, 0], [2, 2], [2, 0], [0, 2]]]),
        with_("foo", 1),
        [1],
    ]
    for data in bad:
        with pytest.raises(InvalidInputError) as info:
            parse_scenario(data)
        assert "\n" not in str(info.value)


def test_margins_parse_as_a_number_or_a_mapping() -> None:
    both = parse_scenario({**base(), "margins": 0.25})
    assert both.margins == Margins(0.25, 0.25)
    one = parse_scenario({**base(), "margins": {"contact": 0.4}})
    assert one.margins == Margins(0.4, 0.0)
    assert parse_scenario(one.to_dict()) == one
    assert parse_scenario(base()).margins == Margins()


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (1.0, "margins.contact: expected a number in [0, 0.9], got 1.0"),
        ({"limits": -0.1}, "margins.limits: expected a number in [0, 0.9], got -0.1"),
        ({"speed": 0.1}, "margins.speed: unknown key (expected one of: contact, limits)"),
        ("lots", "margins: expected a number or a mapping with keys contact, limits, got 'lots'"),
    ],
)
def test_bad_margins_are_refused(value: object, message: str) -> None:
    with pytest.raises(InvalidInputError) as err:
        parse_scenario({**base(), "margins": value})
    assert str(err.value) == message


def test_for_planning_scales_every_limit_once() -> None:
    data = base()
    data["pusher"] = {**data["pusher"], "max_accel": 10.0, "max_angular_accel": 4.0}
    s = parse_scenario({**data, "margins": {"contact": 0.3, "limits": 0.2}})
    inner = s.for_planning()
    assert inner.pusher.limits == s.pusher.scaled(0.8).limits
    assert inner.margins == Margins(0.3, 0.0)
    assert inner.for_planning() is inner


def test_a_pusher_holds_its_limits_and_scales_them() -> None:
    pusher = PusherSpec(0.1, Limits(2.0, 1.5, 1.0, 2.0))
    slower = pusher.scaled(0.5)
    assert slower.radius == 0.1 and slower.limits == Limits(1.0, 0.75, 0.5, 1.0)
    assert PusherSpec(0.1, Limits(2.0, 1.5)).scaled(2.0).limits == Limits(4.0, 3.0)
    with pytest.raises(InvalidInputError, match=r"^pusher.limits: expected a Limits, got tuple$"):
        PusherSpec(0.1, (2.0, 1.5))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"^pusher.radius: expected a number >= 0"):
        PusherSpec(-0.1, Limits(2.0, 1.5))
