"""Plans that switch faces: pushes on the faces of a polygon, joined by pusher transits.

A push on face k is the paper's problem in the face frame (:meth:`ConvexPolygon.pushed_on`),
planned by :func:`flatpush.planning.planner.plan` with the start and goal headings turned
by ``psi_k``; its states' headings are turned back by ``-psi_k``. A transit moves the
pusher around the resting slider to the next push's contact (:mod:`.transit`).

The search considers

* one push, on any face the contact range lets go straight (:meth:`ConvexPolygon.pushable`);
* two pushes on different faces, switching at a pose from a coarse grid around the start
  and the goal: positions on two rings (:data:`SWITCH_RINGS`) and headings every 30
  degrees, with the start's and the goal's;

each preceded by a transit where the pusher does not start on the first face. It ranks the
candidates by an estimate of their time (Dubins paths of each face's least turning radius,
timed at the pusher's limits, plus each transit's exact time about a slider on its own),
plans the most promising ones exactly, segment by segment, keeps the fastest and
verifies it on its samples (:func:`verify_segments`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray

from ...flatness import mean_accelerations
from ...geometry import body_points_at
from ...model import SliderPusher
from ...scenario import Pose, Scenario
from ...trajectory import TRANSIT_FACE, Trajectory, trajectory_from_path
from .. import clock
from ..options import PlannerOptions
from ..result import Plan, PlanStatus, Segment
from ..verify.checks import Check, VerificationReport, least_clearances
from .assembly import Piece, assemble
from .dubins import dubins_length
from .transit import TransitMotion, transit_gap, transit_motion

__all__ = ["face_scenario", "plan_faces", "verify_segments"]

#: Multi-face candidates planned exactly, at most, after the single pushes: the search
#: stops after this many that succeed, or after :data:`MAX_ATTEMPTS` attempts.
EXACT_CANDIDATES = 2
MAX_ATTEMPTS = 8

#: Radii of the switching poses' rings about the middle of start and goal, in units of
#: the larger of their distance and the slider's size. Closer switching poses make short
#: pushes with large turns, which take step 1 far longer to plan, if it plans them at all.
SWITCH_RINGS = np.array([1.0, 2.0])

#: Headings of the switching poses' grid [rad].
SWITCH_HEADINGS = np.deg2rad(np.arange(0.0, 360.0, 30.0))

#: The planner of one push: ``plan_push(scenario, options) -> Plan``.
PushPlanner = Callable[[Scenario, PlannerOptions], Plan]

#: Share of each face's contact range the estimate's turning radius uses.
ESTIMATE_CONTACT_SHARE = 0.8


def face_scenario(scenario: Scenario, k: int, start: Pose, goal: Pose) -> Scenario:
    """The push on face ``k`` from ``start`` to ``goal`` (slider headings): the scenario
    whose model is face k's, its headings the face frame's (``theta_s + psi_k``;
    :meth:`Scenario.pushed_on_face`)."""
    return scenario.pushed_on_face(k, start, goal)


@dataclass(frozen=True)
class _Candidate:
    """A sequence of pushes: their faces and the slider poses between them."""

    faces: tuple[int, ...]
    poses: tuple[Pose, ...]
    estimate: float


@dataclass(frozen=True, eq=False)
class _Piece:
    """One planned segment: its own table in the slider's (body) headings, and the
    segment to assemble (:mod:`.assembly`)."""

    kind: str
    face: int
    trajectory: Trajectory
    segment: Piece
    plan: Plan | None = None


def _direction(theta: float | None, psi: float, fallback: float) -> float:
    """The direction of motion (from the x-axis) of a push at slider heading ``theta``."""
    return fallback if theta is None else theta + psi + 0.5 * math.pi


class _Search:
    """The face search of one scenario."""

    def __init__(
        self, scenario: Scenario, options: PlannerOptions, plan_push: PushPlanner, deadline: float
    ) -> None:
        self.scenario, self.options, self.plan_push, self.deadline = scenario, options, plan_push, deadline
        self.shape = scenario.slider.shape
        r = scenario.pusher.radius
        self.faces = [k for k in range(len(self.shape.vertices)) if self.shape.pushable(k, r)]
        self.face_models: dict[int, SliderPusher] = {
            k: self.shape.pushed_on(k, r, scenario.slider.beta) for k in self.faces
        }
        self.lim = scenario.for_planning().pusher.limits
        self.gap = transit_gap(scenario.clearance, min(scenario.slider.width, scenario.slider.length))
        self.switch_cost = {
            (a, b): self._transit_estimate(a, b) for a in self.faces for b in self.faces if a != b
        }
        self.failures: list[str] = []
        self._pushes: dict[tuple[int, Pose, Pose], _Piece | None] = {}  # pushes shared by candidates

    # -- estimates -------------------------------------------------------------------------
    def _radius(self, k: int) -> float:
        m = self.face_models[k]
        lo, hi = m.contact_range
        return m.beta**2 / (ESTIMATE_CONTACT_SHARE * min(-lo, hi))

    def _transit_estimate(self, a: int, b: int) -> float:
        """The transit from face a to face b of a slider on its own, at c = 0 [s]."""
        ma, mb = self.face_models[a], self.face_models[b]
        psi_a, psi_b = self.shape.face(a).psi, self.shape.face(b).psi
        start = [*ma.pusher_position([0.0, 0.0, psi_a, 0.0]), psi_a]
        motion = transit_motion(mb, [0.0, 0.0, psi_b], start, 0.0, psi_b, self.lim, gap=self.gap)
        return math.inf if motion is None else motion.T

    def _push_estimate(self, k: int, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """Estimated push times [s] on face k between rows ``(x, y, phi)`` of a and b."""
        R = self._radius(k)
        d = dubins_length(a, b, R)
        lim = self.lim
        arc = d.turning * R
        t = (d.length - arc) / lim.max_speed + d.turning * max(R / lim.max_speed, 1.0 / lim.max_turn_rate)
        if lim.max_accel is not None:
            t = t + 2.0 * lim.max_speed / lim.max_accel
        return np.asarray(t)

    def _lead_estimate(self, k: int) -> float:
        """The transit before a first push on face k [s]: none where the pusher is on it.
        From a given pusher start, or from a face 0 that no push can use, half the longest
        switch between faces."""
        if self.scenario.pusher_start is None and 0 in self.faces:
            return 0.0 if k == 0 else self.switch_cost.get((0, k), math.inf)
        return 0.5 * max(self.switch_cost.values(), default=0.0)

    def candidates(self) -> list[_Candidate]:
        """Every sequence, by increasing estimate; the single pushes first where equal.

        Two pushes need the start's heading (the first push's start and the transits
        depend on it)."""
        out = self._single_pushes()
        if self.scenario.start.heading is not None and self.options.face_switching:
            out += self._two_pushes()
        return sorted(out, key=lambda c: (c.estimate, len(c.faces)))

    def _single_pushes(self) -> list[_Candidate]:
        """One push on each face, where start and goal positions differ (a push needs a
        route between two positions: a turn in place takes two pushes). With the start's
        heading free and the pusher on face 0, only face 0."""
        s, g = self.scenario.start, self.scenario.goal
        chord = math.atan2(g.y - s.y, g.x - s.x)
        free_start = s.heading is None and self.scenario.pusher_start is None
        out: list[_Candidate] = []
        if math.hypot(g.x - s.x, g.y - s.y) <= 0.25 * self.shape.size:
            return out
        for k in self.faces:
            if free_start and k != 0:
                continue
            psi = self.shape.face(k).psi
            a = np.array([s.x, s.y, _direction(s.heading, psi, chord)])
            b = np.array([g.x, g.y, _direction(g.heading, psi, chord)])
            out.append(_Candidate((k,), (s, g), float(self._push_estimate(k, a, b)) + self._lead_estimate(k)))
        return out

    def _two_pushes(self) -> list[_Candidate]:
        """Two pushes on different faces, through the switching poses of the coarse grid:
        the four best of each face pair by the estimate."""
        s, g = self.scenario.start, self.scenario.goal
        assert s.heading is not None
        chord = math.atan2(g.y - s.y, g.x - s.x)
        size = self.shape.size
        span = max(math.hypot(g.x - s.x, g.y - s.y), size)
        mid = np.array([0.5 * (s.x + g.x), 0.5 * (s.y + g.y)])
        ring = np.deg2rad(np.arange(0.0, 360.0, 45.0))
        centres = [mid] + [
            mid + rho * np.array([math.cos(u), math.sin(u)]) for rho in SWITCH_RINGS * span for u in ring
        ]
        headings = np.unique(
            np.concatenate([SWITCH_HEADINGS, [s.heading] + ([] if g.heading is None else [g.heading])])
        )
        centres = [
            q
            for q in centres
            if min(math.hypot(q[0] - s.x, q[1] - s.y), math.hypot(q[0] - g.x, q[1] - g.y)) > 0.25 * size
        ]
        grid = np.array([[x, y, h] for x, y in centres for h in headings])
        out: list[_Candidate] = []
        for k1 in self.faces:
            for k2 in self.faces:
                if k1 == k2:
                    continue
                p1, p2 = self.shape.face(k1).psi, self.shape.face(k2).psi
                a = np.array([s.x, s.y, _direction(s.heading, p1, chord)])
                b = np.array([g.x, g.y, _direction(g.heading, p2, chord)])
                m1 = np.column_stack([grid[:, :2], grid[:, 2] + p1 + 0.5 * math.pi])
                m2 = np.column_stack([grid[:, :2], grid[:, 2] + p2 + 0.5 * math.pi])
                est = self._push_estimate(k1, a[None], m1) + self._push_estimate(k2, m2, b[None])
                est = est + self.switch_cost[(k1, k2)] + self._lead_estimate(k1)
                for i in np.argsort(est)[:4]:
                    mid_pose = Pose(float(grid[i, 0]), float(grid[i, 1]), float(grid[i, 2]))
                    out.append(_Candidate((k1, k2), (s, mid_pose, g), float(est[i])))
        return out

    # -- exact plans -----------------------------------------------------------------------
    def _push(self, k: int, start: Pose, goal: Pose) -> _Piece | None:
        """The push on face k from ``start`` to ``goal``, planned once per search."""
        key = (k, start, goal)
        if key not in self._pushes:
            self._pushes[key] = self._plan_push(k, start, goal)
        return self._pushes[key]

    def _plan_push(self, k: int, start: Pose, goal: Pose) -> _Piece | None:
        remaining = self.deadline - clock.now()
        if remaining <= 0.0:
            return None
        opts = replace(
            self.options, time_limit=remaining, face_switching=False, n_samples=None, sample_rate=None
        )
        try:
            sub = self.plan_push(face_scenario(self.scenario, k, start, goal), opts)
        except Exception as exc:  # an infeasible sub-problem, e.g. the same pose twice
            self.failures.append(f"push on face {k}: {exc}")
            return None
        if not sub.success or sub.trajectory is None:
            self.failures.append(f"push on face {k}: {sub.status} ({sub.message})")
            return None
        traj = sub.trajectory
        psi = self.shape.face(k).psi
        states = traj.states.copy()
        states[:, 2] -= psi
        body = Trajectory(traj.t, states, traj.inputs, face=np.full(traj.t.shape, k, dtype=np.int64))
        assert sub.path is not None and sub.time_law is not None and sub.verification is not None
        model, path, law = sub.scenario.model(), sub.path, sub.time_law
        own = sub.verification.replay[0].error
        segment = Piece(
            "push",
            k,
            law.T,
            lambda t: trajectory_from_path(model, path, law, t=np.clip(t, 0.0, law.T)),
            psi=psi,
            model=model,
            timing=law,
            spacing=law.T / max(own.rows - 1, 1),
        )
        return _Piece("push", k, body, segment, plan=sub)

    def _transit(
        self, k: int, slider: NDArray[np.float64], pusher: NDArray[np.float64], nxt: _Piece
    ) -> _Piece | None:
        """The transit to the contact where push ``nxt`` on face k starts."""
        psi = self.shape.face(k).psi
        c0, heading0 = float(nxt.trajectory.c[0]), float(nxt.trajectory.theta_p[0])
        pose = np.array([slider[0], slider[1], slider[2] + psi])
        motion = transit_motion(
            self.face_models[k], pose, pusher, c0, heading0, self.lim, self.scenario.obstacles, self.gap
        )
        if motion is None:
            self.failures.append(f"transit to face {k}: no collision-free way")
            return None
        rest = slider[:3].copy()
        segment = Piece("transit", k, motion.T, lambda t: _transit_rows(motion, rest, t))
        own = np.linspace(0.0, motion.T, max(51, math.ceil(motion.T / 0.01) + 1))
        return _Piece("transit", k, _transit_rows(motion, rest, own), segment)

    def evaluate(self, cand: _Candidate) -> list[_Piece] | None:
        """The segments of a candidate, planned exactly, or None."""
        pushes: list[_Piece] = []
        for i, k in enumerate(cand.faces):
            piece = self._push(k, cand.poses[i], cand.poses[i + 1])
            if piece is None:
                return None
            pushes.append(piece)
        pieces: list[_Piece] = []
        ps = self.scenario.pusher_start
        first = pushes[0]
        if ps is not None or first.face != 0:
            s0 = first.trajectory.states[0]
            if ps is not None:
                pusher = np.array([ps.x, ps.y, ps.heading])
            else:  # on face 0, at its foot where the face holds it, pushing along its normal
                f0 = self.shape.face(0, self.scenario.pusher.radius)
                centre = f0.pusher_centre(min(max(0.0, f0.c_min), f0.c_max), self.scenario.pusher.radius)
                xy = body_points_at(s0[0], s0[1], s0[2], [centre])[0]
                pusher = np.array([xy[0], xy[1], s0[2] + f0.psi])
            lead = self._transit(first.face, s0, pusher, first)
            if lead is None:
                return None
            pieces.append(lead)
        for i, push in enumerate(pushes):
            pieces.append(push)
            if i + 1 < len(pushes):
                end = push.trajectory.states[-1]
                way = self._transit(pushes[i + 1].face, end[:3], end[4:7], pushes[i + 1])
                if way is None:
                    return None
                pieces.append(way)
        return pieces


def _transit_rows(motion: TransitMotion, slider: NDArray[np.float64], t: NDArray[np.float64]) -> Trajectory:
    """A transit's rows at times ``t`` [s]: the slider resting at ``slider``, c NaN."""
    n = t.size
    pose_p, rates = motion.sample(t)
    states = np.column_stack([np.tile(slider, (n, 1)), np.full(n, np.nan), pose_p[:, :2], pose_p[:, 2]])
    inputs = np.column_stack([np.zeros((n, 2)), rates])
    return Trajectory(t, states, inputs, face=np.full(n, TRANSIT_FACE, dtype=np.int64))


def _worst(name: str, values: NDArray[np.float64], t: NDArray[np.float64], limit: float, tol: float) -> Check:
    """The check that ``values`` (at times ``t``) stay at most ``limit`` up to ``tol``."""
    k = int(np.argmax(values))
    return Check(name, float(values[k]), limit, "max", bool(values[k] <= limit + tol), float(t[k]))


def _push_checks(shape: Any, seg: Segment, traj: Trajectory, radius: float, tol: float) -> list[Check]:
    """The disk touches face ``seg.face`` within its ends, from the sampled poses alone."""
    f = shape.face(seg.face, radius)
    x, t = traj.states, traj.t
    th = x[:, 2]
    rel = x[:, 4:6] - x[:, :2]
    local = np.column_stack(
        [np.cos(th) * rel[:, 0] + np.sin(th) * rel[:, 1], -np.sin(th) * rel[:, 0] + np.cos(th) * rel[:, 1]]
    )
    gap = np.abs(local @ f.normal - (f.distance + radius))
    along = local @ f.direction
    name = f"push {seg.t_start:.3f}-{seg.t_end:.3f} s"
    return [
        _worst(f"{name}: contact on face {seg.face}", gap, t, 0.0, tol),
        _worst(
            f"{name}: |c| within face {seg.face}", np.maximum(f.c_min - along, along - f.c_max), t, 0.0, tol
        ),
    ]


def _transit_checks(seg: Segment, traj: Trajectory, lim: Any, tol: float) -> list[Check]:
    """The slider rests; the pusher's accelerations (finite differences) keep their limits."""
    name = f"transit {seg.t_start:.3f}-{seg.t_end:.3f} s"
    moved = np.max(np.abs(traj.states[:, :3] - traj.states[0, :3]), axis=1)
    checks = [_worst(f"{name}: slider at rest", moved, traj.t, 0.0, tol)]
    step = np.diff(traj.t)
    keep = step > 0.0
    if lim.is_holonomic:
        if lim.max_accel is not None and np.any(keep):
            rate = mean_accelerations(traj.t, traj.inputs[:, 2], traj.states[:, 6])[keep]
            checks.append(
                _worst(f"{name}: |a_p|", rate, traj.t[1:][keep], lim.max_accel, 1e-6 * lim.max_accel)
            )
        return checks
    for label, column, bound in (("dv_p/dt", 2, lim.max_accel), ("domega_p/dt", 3, lim.max_angular_accel)):
        if bound is not None and np.any(keep):
            rate = np.abs(np.diff(traj.inputs[:, column]))[keep] / step[keep]
            checks.append(_worst(f"{name}: |{label}|", rate, traj.t[1:][keep], bound, 1e-6 * bound))
    return checks


def verify_segments(
    scenario: Scenario, trajectory: Trajectory, segments: tuple[Segment, ...], pushes: list[Plan]
) -> VerificationReport:
    """Check a multi-face plan on its samples, independently of how it was planned.

    On every sample: the slider's polygon and the pusher's disk clear every obstacle by
    the clearance, and the disk does not overlap the slider. During each push the disk
    touches the named face within its ends. During each transit the slider rests and the
    pusher's accelerations keep their limits. The pusher's speed and turn rate keep their
    limits throughout. Each push's own model replay and limits on fine grids are its
    sub-plan's verification, included here.
    """
    shape = scenario.slider.shape
    states, t = trajectory.states, trajectory.t
    r = scenario.pusher.radius
    tol = 1e-6 * shape.size
    body = scenario.body_model()
    checks: list[Check] = []
    slider_d, slider_at, pusher_d, pusher_at = least_clearances(
        body, scenario.obstacles, states[:, :3], states[:, 4:6]
    )
    for i in range(len(scenario.obstacles)):
        for name, least, at in (("slider", slider_d[i], slider_at[i]), ("pusher", pusher_d[i], pusher_at[i])):
            ok = bool(least >= scenario.clearance - tol)
            checks.append(
                Check(
                    f"obstacle {i}: {name} clearance",
                    float(least),
                    scenario.clearance,
                    "min",
                    ok,
                    float(t[at]),
                )
            )
    polys = shapely.polygons(body.outline_at(states[:, 0], states[:, 1], states[:, 2]))
    centres = shapely.points(states[:, 4:6])
    gap = np.where(shapely.contains(polys, centres), -r, shapely.distance(polys, centres) - r)
    checks.append(_worst("pusher-slider penetration", -gap, t, 0.0, tol))
    faces = trajectory.faces
    for seg in segments:
        inside = (t >= seg.t_start - 1e-12) & (t <= seg.t_end + 1e-12) & (faces == seg.face)
        part = Trajectory(t[inside], states[inside], trajectory.inputs[inside])
        if seg.kind == "push":
            checks += _push_checks(shape, seg, part, r, tol)
        else:
            checks += _transit_checks(seg, part, scenario.pusher.limits, tol)
    lim = scenario.pusher.limits
    limited = [("speed |v_p|", 2, lim.max_speed)]
    if not lim.is_holonomic:
        limited.append(("turn rate |omega_p|", 3, lim.max_turn_rate))
    for name, column, bound in limited:
        checks.append(_worst(name, np.abs(trajectory.inputs[:, column]), t, bound, 1e-6 * bound))
    for p in pushes:
        assert p.verification is not None
        checks += [
            replace(c, name=f"face {p.scenario.slider.face} push: {c.name}") for c in p.verification.checks
        ]
    return VerificationReport(all(c.ok for c in checks), tuple(checks), t.size, t.size)


def plan_faces(scenario: Scenario, options: PlannerOptions, say: Any, plan_push: PushPlanner) -> Plan:
    """The fastest plan of up to two pushes on any faces, with the transits between them.

    Parameters
    ----------
    scenario : Scenario
    options : PlannerOptions
        The budget ``time_limit`` covers the whole search; each push gets what is left.
    say : callable
        Called with a line of progress text.
    plan_push : callable
        ``plan_push(scenario, options) -> Plan``: the planner of one push on the face of
        ``scenario.slider.face`` (:func:`flatpush.planning.planner.plan` with
        ``face_switching=False``).
    """
    t_start = clock.now()
    deadline = t_start + options.time_limit
    search = _Search(scenario, options, plan_push, deadline)
    stats: dict[str, Any] = {"faces": search.faces}
    if not search.faces:
        return Plan(
            False,
            PlanStatus.NO_SEQUENCE,
            "no face of the slider can push straight",
            math.inf,
            scenario,
            stats=stats,
        )
    cands = search.candidates()
    say(f"face search: {len(cands)} candidate sequences over faces {search.faces}")
    best: tuple[float, list[_Piece]] | None = None
    planned = attempts = 0
    singles = [c for c in cands if len(c.faces) == 1]
    doubles = [c for c in cands if len(c.faces) > 1]
    for cand in singles + doubles:
        if clock.now() > deadline:
            break
        if best is not None and cand.estimate > best[0]:
            continue
        if len(cand.faces) > 1:
            if planned >= EXACT_CANDIDATES or attempts >= MAX_ATTEMPTS:
                continue
            attempts += 1
        pieces = search.evaluate(cand)
        if pieces is None:
            continue
        planned += len(cand.faces) > 1
        total = sum(p.trajectory.T for p in pieces)
        say(
            f"faces {list(cand.faces)}: {len(pieces)} segments, T = {total:.4f} s (estimate {cand.estimate:.3f} s)"
        )
        if best is None or total < best[0]:
            best = (total, pieces)
    stats["wall_time_total"] = clock.now() - t_start
    stats["face_candidates"] = len(cands)
    if best is None:
        why = "; ".join(dict.fromkeys(search.failures)) or "the time limit ran out"
        return Plan(
            False,
            PlanStatus.NO_SEQUENCE,
            f"no sequence of pushes and transits within the search limits: {why}",
            math.inf,
            scenario,
            stats=stats,
        )
    total, pieces = best
    table = assemble([p.segment for p in pieces], options.sampling)
    trajectory, segments = table.trajectory, table.segments
    pushes = [p.plan for p in pieces if p.plan is not None]
    report = replace(verify_segments(scenario, trajectory, segments, pushes), replay=table.replay)
    stats["segments"] = [s.to_dict() for s in segments]
    if report.ok:
        kinds = ", ".join(f"{s.kind} {s.face}" if s.kind == "push" else "transit" for s in segments)
        count = f"{len(segments)} segment{'s' if len(segments) > 1 else ''}"
        status, message = PlanStatus.SUCCESS, f"planned {count} ({kinds}) in T = {trajectory.T:.4f} s"
    else:
        status, message = PlanStatus.VERIFICATION_FAILED, str(report.failure)
    return Plan(
        report.ok,
        status,
        message,
        trajectory.T,
        scenario,
        trajectory=trajectory,
        verification=report,
        stats=stats,
        segments=segments,
        pushes=tuple(pushes),
    )
