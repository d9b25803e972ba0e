"""Push-T's model pieces, checked without the environment: pushes, the agent, transits, plans."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from shapely.geometry import LineString, Point, box

from flatpush.model import wrap_angle
from flatpush.pusht import tee
from flatpush.pusht.agent import AgentModel
from flatpush.pusht.episode import PushTController
from flatpush.pusht.planner import PushPlanner, pose_error
from flatpush.pusht.pushes import arc_poses, body_to_world
from flatpush.pusht.transit import TransitMap


def _quasi_static(
    pose: np.ndarray, point: np.ndarray, normal: np.ndarray, travel: float, n: int = 4000
) -> np.ndarray:
    """RK4 of the ellipsoidal limit surface's twist for a force along -normal at ``point``.

    The force F = -n and its moment m = p x F about the centre give the body twist
    (F, m / beta^2); its speed is scaled to a unit speed of the centre.
    """
    force = -normal
    moment = point[0] * force[1] - point[1] * force[0]

    def rate(q: np.ndarray) -> np.ndarray:
        c, s = np.cos(q[2]), np.sin(q[2])
        v = np.array([c * force[0] - s * force[1], s * force[0] + c * force[1]])
        return np.array([v[0], v[1], moment / tee.BETA**2]) / np.hypot(*force)

    q = np.array(pose, float)
    h = travel / n
    for _ in range(n):
        k1 = rate(q)
        k2 = rate(q + h / 2 * k1)
        k3 = rate(q + h / 2 * k2)
        k4 = rate(q + h * k3)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return q


@pytest.mark.parametrize("face_index", range(8))
def test_a_push_at_a_fixed_offset_follows_the_limit_surface_model(face_index: int) -> None:
    face = next(f for f in tee.tee_outline().contact_faces(tee.AGENT_RADIUS) if f.index == face_index)
    start = np.array([250.0, 240.0, 0.7])
    for c in np.linspace(face.c_min, face.c_max, 3):
        point = face.contact_point(c)
        reference = _quasi_static(start, point, face.normal, 80.0)
        pose = arc_poses(start, face.normal, np.array(c / tee.BETA**2), np.array(80.0))
        assert pose[:2] == pytest.approx(reference[:2], abs=1e-6)
        assert wrap_angle(pose[2] - reference[2]) == pytest.approx(0.0, abs=1e-9)


def test_the_agent_model_is_the_environment_s_pd_law_and_its_inverse_hits_targets() -> None:
    agent = AgentModel()
    p, v, u = np.array([100.0, 200.0]), np.array([30.0, -50.0]), np.array([180.0, 150.0])
    pp, vv = p.copy(), v.copy()
    for _ in range(10):
        vv = vv + (100.0 * (u - pp) - 20.0 * vv) * 0.01
        pp = pp + vv * 0.01
    end, velocity = agent.end_state(p, v, u)
    assert end == pytest.approx(pp, abs=1e-9)
    assert velocity == pytest.approx(vv, abs=1e-9)
    # a target the PD law can reach in one step with the velocity it leads to
    target, target_velocity = agent.end_state(p, v, np.array([120.0, 260.0]))
    action = agent.action(p, v, target, target_velocity)
    assert action == pytest.approx([120.0, 260.0], abs=1e-6)


@pytest.mark.parametrize("seed", range(6))
def test_a_transit_keeps_the_agent_clear_of_the_tee(seed: int) -> None:
    rng = np.random.default_rng(seed)
    origin = np.array([*rng.uniform(150, 350, 2), rng.uniform(-np.pi, np.pi)])
    world = tee.world_polygon(origin)
    clearance = tee.AGENT_RADIUS + 8.0
    transit = TransitMap(world, clearance, (1.0, 1.0, 511.0, 511.0))
    pose = tee.center_pose(origin)
    faces = tee.tee_outline().contact_faces(tee.AGENT_RADIUS)
    start = rng.uniform(20, 490, 2)
    while world.distance(Point(start)) < clearance:
        start = rng.uniform(20, 490, 2)
    face = faces[seed % len(faces)]
    c = 0.5 * (face.c_min + face.c_max)
    normal = body_to_world(np.array([0.0, 0.0, pose[2]]), face.normal)
    goal = body_to_world(pose, face.pusher_centre(c, tee.AGENT_RADIUS)) + 4.0 * normal
    way = transit.path(start, goal, normal, 10.0)
    assert way is not None
    path, stops = way
    assert path[0] == pytest.approx(start) and path[-1] == pytest.approx(goal)
    assert stops[-1] == len(path) - 1
    # every leg but the last stays out of the grown T; the last runs along the face's normal
    for a, b in itertools.pairwise(path[:-1]):
        assert LineString([a, b]).distance(world) >= clearance - 1e-6
    last = path[-1] - path[-2]
    assert abs(last[0] * normal[1] - last[1] * normal[0]) < 1e-6 * np.hypot(*last)
    assert LineString([path[-2], path[-1]]).distance(world) >= tee.AGENT_RADIUS + 4.0 - 1e-6


@pytest.mark.parametrize("seed", range(5))
def test_plans_keep_the_tee_inside_the_walls_and_reach_the_goal_in_the_model(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    controller = PushTController()
    planner: PushPlanner = controller.planner
    origin = np.array([*rng.uniform(120, 390, 2), rng.uniform(-np.pi, np.pi)])
    pose = tee.center_pose(origin)
    agent = rng.uniform(60, 450, 2)
    walls = box(*tee.WALL_BOX)
    outline = tee.tee_outline()
    contacts = planner.contacts
    # follow the receding horizon in the model: each plan's pushes replayed from where the last left
    for _ in range(12):
        plan = planner.plan(pose, agent, controller.goal)
        if not plan.pushes:
            break
        for push in plan.pushes:
            j = int(np.flatnonzero((contacts.face == push.face) & (contacts.offset == push.offset))[0])
            started_inside = walls.contains(tee.world_polygon(tee.origin_pose(pose)))
            face = next(f for f in outline.contact_faces(tee.AGENT_RADIUS) if f.index == push.face)
            for s in np.linspace(0.0, push.travel, 12):
                q = arc_poses(pose, face.normal, np.array(push.offset / tee.BETA**2), np.array(s))
                t = tee.world_polygon(tee.origin_pose(q))
                # inside the walls all along, unless the push started outside them
                assert walls.buffer(1e-6).contains(t) or not started_inside
            pose = arc_poses(pose, face.normal, np.array(push.offset / tee.BETA**2), np.array(push.travel))
            agent = body_to_world(pose, contacts.pusher[j])
    assert pose_error(pose, controller.goal, tee.BETA) <= planner.settings.tolerance + 1e-9
    assert tee.coverage(tee.origin_pose(pose)) > 0.98
