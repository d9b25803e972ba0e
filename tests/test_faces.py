"""Polygon sliders with face switching: scenarios, transits, multi-face plans and outputs.

Every plan is checked here against the model (the pushes simulated from the plan's
inputs) and the geometry (shapely distances of the sampled slider and pusher), not
against the planner's own report.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely
from scipy.integrate import solve_ivp
from scipy.interpolate import interp1d

import flatpush as fp
from flatpush.cli import main
from flatpush.errors import InvalidInputError
from flatpush.limits import Limits
from flatpush.planning.faces.transit import transit_motion
from flatpush.planning.options import PlannerOptions
from flatpush.polygon import ConvexPolygon, FaceModel
from flatpush.scenario import parse_scenario
from flatpush.trajectory import Trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
BOX = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _scenario(**changes: object) -> dict[str, object]:
    base: dict[str, object] = {
        "slider": {"polygon": BOX},
        "pusher": {"radius": 0.2, "max_speed": 2.0, "max_turn_rate": 3.0},
        "start": {"x": 0.0, "y": 0.0, "heading": 0.0},
        "goal": {"heading": math.pi / 2},
    }
    base.update(changes)
    return base


@pytest.fixture(scope="module")
def turned() -> fp.Plan:
    """The box turned by 90 degrees in place."""
    plan = fp.plan(fp.load_scenario(EXAMPLES / "box-turn-in-place.yaml"))
    assert plan.success, plan.message
    return plan


# -- the scenario ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("polygon", "message"),
    [
        ([[-1, -1], [1, 1], [1, -1], [-1, 1]], "self-intersecting"),
        ([[0, 0], [1, 0], [2, 0], [1, 1]], "lies on a straight line"),
        ([[0, 0], [1, 1], [2, 2]], "degenerate polygon"),
        ([[-1, -1], [-1, 1], [1, 1], [1, -1]], "counter-clockwise"),
    ],
)
def test_bad_polygons_exit_2(tmp_path: Path, polygon: list[list[float]], message: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(_scenario(slider={"polygon": polygon})), encoding="utf-8")
    code, _, err = _run(["plan", str(path), "-o", str(tmp_path / "out")])
    assert code == 2 and "slider.polygon" in err and message in err and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


def test_polygon_and_width_exclude_each_other() -> None:
    with pytest.raises(
        InvalidInputError, match=r"slider\.width: expected either width and length, a polygon or parts"
    ):
        parse_scenario(_scenario(slider={"polygon": BOX, "width": 1.0}))
    with pytest.raises(InvalidInputError, match=r"pusher_start\.heading: missing required key"):
        parse_scenario(_scenario(pusher_start={"x": 0.0, "y": -0.7}))


def test_goal_of_a_heading_only_stands_at_the_start() -> None:
    s = parse_scenario(_scenario(start={"x": 1.0, "y": 2.0, "heading": 0.0}))
    assert (s.goal.x, s.goal.y, s.goal.heading) == (1.0, 2.0, math.pi / 2)
    assert parse_scenario(s.to_dict()) == s


# -- the model on face k ---------------------------------------------------------------------
def test_rectangle_face_0_is_todays_model() -> None:
    today = fp.SliderPusher(1.0, 0.6, 0.2, beta="uniform")
    face0 = ConvexPolygon.rectangle(1.0, 0.6).pushed_on(0, 0.2, "uniform")
    assert face0.outline == today.outline and face0.contact_range == today.contact_range
    assert face0.alpha == today.alpha and math.isclose(face0.beta, today.beta, rel_tol=1e-12)


def test_rectangle_on_face_0_plans_as_before() -> None:
    s = fp.load_scenario(EXAMPLES / "two-blocks.yaml")
    default = fp.plan(s)
    single = fp.plan(s, PlannerOptions(face_switching=False))
    assert default.success and default.T == single.T and default.segments == ()
    assert [seg.kind for seg in default.all_segments] == ["push"]


# -- transits --------------------------------------------------------------------------------
def test_transit_avoids_slider_and_obstacle_within_the_limits() -> None:
    box = ConvexPolygon.rectangle(1.0, 1.0)
    model = box.pushed_on(2, 0.2)  # the far face
    psi = box.face(2).psi
    wall = [[0.8, -0.3], [2.0, -0.3], [2.0, 2.0], [0.8, 2.0]]  # blocks the way round the right
    lim = Limits(1.0, 2.0, 3.0, 6.0)
    motion = transit_motion(model, [0.0, 0.0, psi], [0.0, -0.7, 0.0], 0.0, psi, lim, [wall])
    assert motion is not None
    t = np.linspace(0.0, motion.T, 4001)
    pose, rates = motion.sample(t)
    disks = shapely.buffer(shapely.points(pose[:, :2]), 0.2 - 1e-9)
    slider = shapely.Polygon(box.vertices)
    assert np.all(shapely.distance(disks, shapely.Polygon(wall)) > 0.0)
    touching = shapely.area(shapely.intersection(disks, slider))
    assert np.max(touching) < 1e-9  # never overlaps the slider: at most touches it
    assert (
        np.allclose(pose[-1, :2], [0.0, 0.7]) and abs(math.remainder(pose[-1, 2] - psi, 2 * math.pi)) < 1e-12
    )
    assert np.max(np.abs(rates[:, 0])) <= 1.0 + 1e-12 and np.max(np.abs(rates[:, 1])) <= 2.0 + 1e-12
    accel = np.abs(np.diff(rates, axis=0)) / np.diff(t)[:, None]
    assert np.max(accel[:, 0]) <= 3.0 * 1.01 and np.max(accel[:, 1]) <= 6.0 * 1.01
    # the path goes round the left, where the wall leaves room
    assert np.min(pose[:, 0]) < -0.5


def test_transit_blocked_is_none() -> None:
    box = ConvexPolygon.rectangle(1.0, 1.0)
    cage = [[-0.5, 0.51], [0.5, 0.51], [0.5, 2.0], [-0.5, 2.0]]  # the far face against a wall
    lim = Limits(1.0, 2.0)
    assert (
        transit_motion(box.pushed_on(2, 0.2), [0, 0, math.pi], [0, -0.7, 0], 0.0, math.pi, lim, [cage])
        is None
    )


# -- multi-face plans ------------------------------------------------------------------------
def _check_plan(plan: fp.Plan) -> None:
    """Independent checks of a multi-face plan: the goal, the geometry, the model."""
    s, traj = plan.scenario, plan.trajectory
    assert traj is not None
    shape = s.slider.shape
    end = traj.states[-1]
    assert math.hypot(end[0] - s.goal.x, end[1] - s.goal.y) < 1e-6 * shape.size
    if s.goal.heading is not None:
        assert abs(math.remainder(end[2] - s.goal.heading, 2 * math.pi)) < 1e-6
    polys = shapely.polygons(
        np.einsum(
            "nij,kj->nki",
            np.stack(
                [np.cos(traj.theta_s), -np.sin(traj.theta_s), np.sin(traj.theta_s), np.cos(traj.theta_s)], -1
            ).reshape(-1, 2, 2),
            shape.vertices,
        )
        + traj.states[:, None, :2]
    )
    disks = shapely.buffer(shapely.points(traj.states[:, 4:6]), s.pusher.radius, quad_segs=32)
    assert np.max(shapely.area(shapely.intersection(polys, disks))) < 1e-6 * shape.size**2
    for obstacle in s.obstacles:
        ob = shapely.Polygon(obstacle)
        assert np.min(shapely.distance(polys, ob)) >= s.clearance * (1 - 1e-6)
        assert np.min(shapely.distance(disks, ob)) >= s.clearance * (1 - 1e-3)
    assert np.max(np.abs(traj.v_p)) <= s.pusher.limits.max_speed * (1 + 1e-6)
    assert np.max(np.abs(traj.omega_p)) <= s.pusher.limits.max_turn_rate * (1 + 1e-6)
    beta = s.model().beta
    for seg in plan.all_segments:
        inside = (traj.t >= seg.t_start) & (traj.t <= seg.t_end) & (traj.faces == seg.face)
        if seg.kind == "transit":
            assert np.all(np.isnan(traj.c[inside])) and np.all(traj.contact_inputs[inside] == 0.0)
            assert np.ptp(traj.states[inside, :3], axis=0).max() == 0.0
            continue
        # the push replayed through eq. (dk) of its face, from the plan's inputs
        t, x, u = traj.t[inside], traj.states[inside, :4], traj.contact_inputs[inside]
        model = FaceModel(shape.face(seg.face), beta, s.pusher.radius)
        ui = interp1d(t, u, axis=0)

        def rhs(tt: float, y: np.ndarray, m: FaceModel = model, ui: interp1d = ui) -> list[float]:
            vt, vn = ui(tt)
            return list(m.rates(y[2], y[3], vt, vn))

        sim = solve_ivp(
            rhs, (t[0], t[-1]), x[0], t_eval=t, rtol=1e-9, atol=1e-11, max_step=(t[-1] - t[0]) / 400
        )
        err = np.abs(sim.y.T - x)
        assert np.max(err[:, :2]) < 0.02 * shape.size and np.max(err[:, 2]) < 0.02, np.max(err, axis=0)


def test_box_turned_in_place(turned: fp.Plan) -> None:
    kinds = [seg.kind for seg in turned.all_segments]
    assert kinds == ["push", "transit", "push"]
    assert turned.verification is not None and turned.verification.ok
    _check_plan(turned)


def test_box_into_slot_goes_sideways() -> None:
    plan = fp.plan(fp.load_scenario(EXAMPLES / "box-into-slot.yaml"))
    assert plan.success, plan.message
    pushes = [seg.face for seg in plan.all_segments if seg.kind == "push"]
    assert pushes == [3]  # the left face: the box moves along +x at heading 0
    _check_plan(plan)


def test_no_sequence_exits_3(tmp_path: Path) -> None:
    box = [[2.0, -2.0], [3.0, -2.0], [3.0, 2.0], [2.0, 2.0]]
    walled = [[-3.0, -3.0], [3.0, -3.0], [3.0, -2.5], [-3.0, -2.5]]
    ring = [
        box,
        walled,
        [[-3, 2.5], [3, 2.5], [3, 3], [-3, 3]],
        [[-3, -2.5], [-2.5, -2.5], [-2.5, 2.5], [-3, 2.5]],
    ]
    data = _scenario(goal={"x": 4.5, "y": 0.0, "heading": 0.0}, obstacles=ring)
    path = tmp_path / "closed.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    code, _, err = _run(["plan", str(path), "-o", str(tmp_path / "out"), "--no-plots"])
    assert code == 3 and "Traceback" not in err and "error: no feasible plan" in err, err


def test_segments_in_plan_json_and_csv(turned: fp.Plan, tmp_path: Path) -> None:
    turned.save(tmp_path)
    doc = json.loads((tmp_path / "plan.json").read_text(encoding="utf-8"))
    segments = doc["segments"]
    assert [s["kind"] for s in segments] == ["push", "transit", "push"]
    assert segments[0]["t_start"] == 0.0 and math.isclose(segments[-1]["t_end"], doc["T"])
    assert all(a["t_end"] == b["t_start"] for a, b in itertools.pairwise(segments))
    with open(tmp_path / "trajectory.csv", encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    assert header[-1] == "face" and header[:-1] == [
        "t",
        "x_s",
        "y_s",
        "theta_s",
        "c",
        "x_p",
        "y_p",
        "theta_p",
        "v_t",
        "v_n",
        "v_p",
        "omega_p",
    ]
    back = Trajectory.from_csv(tmp_path / "trajectory.csv")
    transit = back.faces == -1
    assert transit.any() and np.all(np.isnan(back.c[transit])) and np.all(back.v_t[transit] == 0.0)
    assert set(back.faces[~transit].tolist()) == {s["face"] for s in segments if s["kind"] == "push"}
    loaded = fp.Plan.load(tmp_path)
    assert [s.kind for s in loaded.segments] == ["push", "transit", "push"]


def test_plots_and_viewer_show_faces_and_transits(turned: fp.Plan, tmp_path: Path) -> None:
    from flatpush.plotting.plan import plot_plan
    from flatpush.plotting.profiles import plot_plan_profiles
    from flatpush.viewer import viewer_data

    ax = plot_plan(turned)
    assert "pusher transit (slider at rest)" in ax.get_legend_handles_labels()[1]
    assert "3 segments: push 0, transit, push 1" in ax.get_title()
    fig = plot_plan_profiles(turned)
    assert "c within the pushed face" in fig.get_suptitle()
    turned.save(tmp_path)
    data = viewer_data(tmp_path)
    assert data["scene"]["outline"] == BOX
    faces, c = data["planned"]["face"], data["planned"]["c"]
    assert -1 in faces and all((v is None) == (f == -1) for v, f in zip(c, faces, strict=True))


def _check_box_into_slot_run(out: Path) -> None:
    """The run of box-into-slot.yaml in ``out``: the transit, then the sideways push on face
    3, the goal reached within 5% of the size, checked from execution.csv itself."""
    with open(out / "execution.csv", encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    table = np.loadtxt(out / "execution.csv", delimiter=",", skiprows=1, ndmin=2)
    col = {name: table[:, i] for i, name in enumerate(header)}
    assert header[-1] == "face" and set(np.unique(col["face"]).tolist()) == {-1.0, 3.0}
    # independently of the run's own report: the final pose against the goal
    scenario = fp.load_scenario(EXAMPLES / "box-into-slot.yaml")
    error = math.hypot(col["x_s"][-1] - scenario.goal.x, col["y_s"][-1] - scenario.goal.y)
    assert error <= 0.05 * scenario.slider.shape.size
    assert abs(math.remainder(col["theta_s"][-1] - scenario.goal.heading, 2 * math.pi)) <= 0.05
    # the slider rests during the transit: it moves less than a millimetre
    transit = col["face"] == -1
    assert np.ptp(col["x_s"][transit]) < 1e-3 and np.ptp(col["y_s"][transit]) < 1e-3
    doc = json.loads((out / "execution.json").read_text(encoding="utf-8"))
    assert doc["status"] == "reached" and doc["obstacle_contacts"] == 0
    assert [s["kind"] for s in doc["segments"]] == ["transit", "push"]


def test_box_into_slot_closed_loop_in_the_model(tmp_path: Path) -> None:
    """The model simulator pushes any face: the plan runs there as in MuJoCo."""
    out = tmp_path / "run"
    code, _, err = _run(["execute", str(EXAMPLES / "box-into-slot.yaml"), "-o", str(out)])
    assert code == 0, err
    _check_box_into_slot_run(out)


def test_box_into_slot_closed_loop_in_mujoco(tmp_path: Path) -> None:
    """The transit and the sideways push, run in MuJoCo."""
    pytest.importorskip("mujoco")
    out = tmp_path / "run"
    code, _, err = _run(["execute", str(EXAMPLES / "box-into-slot.yaml"), "--sim", "mujoco", "-o", str(out)])
    assert code == 0, err
    _check_box_into_slot_run(out)


def test_saved_plan_keeps_its_pushes(turned: fp.Plan, tmp_path: Path) -> None:
    turned.save(tmp_path)
    loaded = fp.Plan.load(tmp_path)
    assert [p.scenario.slider.face for p in loaded.pushes] == [p.scenario.slider.face for p in turned.pushes]
    for again, push in zip(loaded.pushes, turned.pushes, strict=True):
        assert again.trajectory is not None and push.trajectory is not None
        assert math.isclose(again.T, push.T, rel_tol=1e-12)
        np.testing.assert_allclose(
            again.trajectory.states[[0, -1]], push.trajectory.states[[0, -1]], atol=1e-9
        )
    with pytest.raises(InvalidInputError, match="switches faces"):
        fp.replan(turned, (0.01, 0.0))


def _drive(word: str, pieces: np.ndarray, radius: float) -> np.ndarray:
    """The end pose of a car path of three pieces (L, R arcs by angle, S by length) from the origin."""
    pose = np.zeros(3)
    for letter, amount in zip(word, pieces, strict=True):
        if letter == "S":
            pose = pose + np.array([amount * math.cos(pose[2]), amount * math.sin(pose[2]), 0.0])
            continue
        side = 1.0 if letter == "L" else -1.0
        centre = pose[:2] + side * radius * np.array([-math.sin(pose[2]), math.cos(pose[2])])
        heading = pose[2] + side * amount
        pose = np.array(
            [*(centre + side * radius * np.array([math.sin(heading), -math.cos(heading)])), heading]
        )
    return pose


def test_dubins_never_longer_than_a_path_that_reaches_the_goal(rng: np.random.Generator) -> None:
    """Random paths of the six words: the shortest Dubins length is at most theirs, and
    a straight drive or a half turn is found exactly."""
    from flatpush.planning.faces.dubins import dubins_length

    radius = 0.7
    for i in range(300):
        word = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")[i % 6]
        pieces = rng.uniform(0.1, 2.0, 3)
        if word[1] != "S":
            pieces[1] = rng.uniform(math.pi + 0.1, 2 * math.pi - 0.1)
        length = sum(p if w == "S" else p * radius for w, p in zip(word, pieces, strict=True))
        goal = _drive(word, pieces, radius)
        assert float(dubins_length([0.0, 0.0, 0.0], goal, radius).length) <= length + 1e-9
    assert math.isclose(float(dubins_length([0, 0, 0], [3, 0, 0], radius).length), 3.0)
    half = dubins_length([0, 0, 0], [0, 2 * radius, math.pi], radius)
    assert math.isclose(float(half.length), math.pi * radius) and math.isclose(float(half.turning), math.pi)


# -- non-convex sliders, their centre and their body origin ----------------------------------
TEE = EXAMPLES / "tee-around-block.yaml"
TEE_PARTS = [
    [[-0.3, 0.0], [0.3, 0.0], [0.3, 0.15], [-0.3, 0.15]],
    [[-0.075, 0.15], [0.075, 0.15], [0.075, 0.6], [-0.075, 0.6]],
]


@pytest.fixture(scope="module")
def tee_plan() -> fp.Plan:
    """The T pushed around a block, from the example."""
    plan = fp.plan(fp.load_scenario(TEE))
    assert plan.success, plan.message
    return plan


def test_tee_poses_are_the_body_origin_and_the_plan_the_centre() -> None:
    s = fp.load_scenario(TEE)
    assert s.slider.offset.tolist() == [0.0, 0.225]
    # start: origin (0, 0) at heading 0; goal: origin (3, 2.5) at heading pi/2 turns the
    # centre's offset (0, 0.225) to (-0.225, 0)
    assert (s.start.x, s.start.y, s.start.heading) == (0.0, 0.225, 0.0)
    assert s.goal.x == pytest.approx(3.0 - 0.225, abs=1e-9) and s.goal.y == pytest.approx(2.5, abs=1e-7)
    back = parse_scenario(s.to_dict())
    assert back.to_dict()["start"] == s.to_dict()["start"] == {"x": 0.0, "y": 0.0, "heading": 0.0}
    assert math.hypot(back.goal.x - s.goal.x, back.goal.y - s.goal.y) < 1e-12


def test_tee_plan_keeps_its_true_outline_clear(tee_plan: fp.Plan, tmp_path: Path) -> None:
    _check_plan(tee_plan)
    model = tee_plan.scenario.body_model()
    # the collision rows stand for the T by its two parts, whose union is the T itself
    from flatpush.planning.path.footprint import body_parts

    parts = shapely.union_all([shapely.Polygon(p) for p in body_parts(model)])
    assert parts.symmetric_difference(shapely.Polygon(model.vertices)).area < 1e-12
    # trajectory.csv: x_s, y_s the centre, x_o, y_o the body origin, from the file's start to its goal
    tee_plan.save(tmp_path)
    with open(tmp_path / "trajectory.csv", encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    table = np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1)
    col = {name: table[:, header.index(name)] for name in header}
    assert header[-2:] == ["x_o", "y_o"]
    th = col["theta_s"]
    np.testing.assert_allclose(col["x_o"], col["x_s"] + 0.225 * np.sin(th), atol=1e-8)
    np.testing.assert_allclose(col["y_o"], col["y_s"] - 0.225 * np.cos(th), atol=1e-8)
    assert np.allclose([col["x_o"][0], col["y_o"][0]], [0.0, 0.0], atol=1e-8)
    assert np.allclose([col["x_o"][-1], col["y_o"][-1]], [3.0, 2.5], atol=1e-6)
    assert Trajectory.from_csv(tmp_path / "trajectory.csv").t.size == table.shape[0]


@pytest.mark.parametrize(
    ("slider", "goal", "message"),
    [
        ({"polygon": [[0, 0], [2, 0], [0, 1], [2, 1]]}, None, "slider.polygon: polygon is self-intersecting"),
        ({"parts": [TEE_PARTS[0], [[5, 5], [6, 5], [6, 6]]]}, None, "slider.parts: expected parts that join"),
        (
            {"parts": TEE_PARTS, "center": [0, 0.225]},
            None,
            "slider.beta: expected a number where slider.center",
        ),
        (
            {"parts": TEE_PARTS, "center": [0.2, 0.4], "beta": 0.3},
            None,
            "slider.center: expected a point inside",
        ),
        (
            {"parts": TEE_PARTS, "center": [0, 0.225], "beta": 0.3},
            {"x": 1, "y": 1},
            "goal.heading: expected a heading",
        ),
        ({"width": 1, "length": 1, "center": [0, 0]}, None, "slider.center: expected a polygon"),
        ({"polygon": BOX, "parts": TEE_PARTS}, None, "slider.parts: expected either"),
    ],
)
def test_bad_non_convex_sliders_exit_2(
    tmp_path: Path, slider: dict[str, object], goal: dict[str, object] | None, message: str
) -> None:
    data = _scenario(slider=slider, **({} if goal is None else {"goal": goal}))
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    code, _, err = _run(["plan", str(path), "-o", str(tmp_path / "out")])
    assert code == 2 and message in err and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


def test_tee_faces_in_the_model_simulator() -> None:
    """The execution's model simulator pushes the T's faces over their contact ranges."""
    from flatpush.execution.base import _faces_of

    s = fp.load_scenario(TEE)
    faces = {f.index: f for f in _faces_of(s.body_model())}
    shape = s.slider.shape
    for k, f in faces.items():
        ranged = shape.face(k, s.pusher.radius)
        assert (f.c_min, f.c_max) == (ranged.c_min, ranged.c_max)
    # beside the stem the bar's inner faces stop the disk's radius short of it
    inner = [f for f in faces.values() if abs(f.normal[1] - 1.0) < 1e-12 and abs(f.foot[1] + 0.075) < 1e-9]
    assert len(inner) == 2
    for f in inner:
        assert min(abs(f.c_min), abs(f.c_max)) == pytest.approx(0.075 + 0.075, abs=1e-6)


@pytest.mark.parametrize(
    "name", ["pentagon-half-turn.yaml", "triangle-around-block.yaml", "box-into-slot.yaml", "two-blocks.yaml"]
)
def test_convex_sliders_keep_their_frame_and_rows(name: str) -> None:
    """A convex slider centred on its centroid is planned as before: about its origin, its
    collision rows from its bounding box (``bench/examples_digest.py`` compares the plans
    themselves with another revision's)."""
    from flatpush.planning.path.footprint import body_parts

    s = fp.load_scenario(EXAMPLES / name)
    assert isinstance(s.slider.shape, ConvexPolygon) and s.slider.origin_is_center
    for k in range(len(s.slider.shape.vertices)):
        model = s.slider.on_face(k)
        m = replace(s, slider=model).model() if s.slider.shape.pushable(k) else None
        if m is None:
            continue
        (box,) = body_parts(m)
        np.testing.assert_array_equal(box, m.box_corners)
        assert m.parts == (m.outline,)


def test_a_centre_near_the_origin_is_the_origin_convex_or_not() -> None:
    """Without ``center``, any polygon whose centroid lies within CENTROID_TOLERANCE of the
    origin has its centre there; one farther off has it at its centroid, and its poses are
    the body origin's."""
    arrow = [[-1.0, -1.0], [1.0, -1.0], [0.2, 0.0], [1.0, 1.0], [-1.0, 1.0]]  # not convex
    centroid = np.array(shapely.Polygon(arrow).centroid.coords[0])
    moved = (np.array(arrow) - centroid + [1e-4, 0.0]).tolist()  # within 1e-3 of the size
    near = parse_scenario(_scenario(slider={"polygon": moved}))
    assert near.slider.origin_is_center and (near.start.x, near.start.y) == (0.0, 0.0)
    far = parse_scenario(_scenario(slider={"polygon": arrow}))
    np.testing.assert_allclose(far.slider.offset, centroid, atol=1e-12)
    np.testing.assert_allclose([far.start.x, far.start.y], centroid, atol=1e-12)  # heading 0
