"""The result of the planner, and the files that keep it.

A :class:`Plan` is saved as a directory of two files, ``trajectory.csv`` (the states and
inputs sampled in time) and ``plan.json`` (:meth:`Plan.to_dict`: status, spline, timing,
statistics, verification and scenario); :meth:`Plan.save` and :meth:`Plan.load` write
and read them.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._json import jsonable
from .._validate import check_member, check_output_dir
from .._version import __version__
from ..errors import InfeasibleError, InvalidInputError
from ..paths import BSplinePath
from ..scenario import Pose, Scenario, parse_scenario
from ..timing import PiecewiseZTimeLaw, piecewise_z
from ..trajectory import Trajectory, sampled_push
from .verify.checks import VerificationReport

if TYPE_CHECKING:
    from .path.problem import GeometricResult
    from .timing.optimal import TimingResult

__all__ = ["PLAN_FILES", "Plan", "PlanStatus", "Segment"]

#: The files of a saved plan.
PLAN_FILES = ("trajectory.csv", "plan.json")


class PlanStatus(StrEnum):
    """How a plan ended; each member equals its string, as ``plan.json`` writes it."""

    #: Both steps succeeded and the verification passed.
    SUCCESS = "success"
    #: The start pose collides or leaves the workspace.
    INFEASIBLE_START = "infeasible_start"
    #: The goal pose collides or leaves the workspace.
    INFEASIBLE_GOAL = "infeasible_goal"
    #: No route between start and goal is wide enough for the slider.
    NO_ROUTE = "no_route"
    #: Step 1 (the shortest path) failed on every candidate route.
    GEOMETRIC_FAILED = "geometric_failed"
    #: Step 2 (the timing) failed on the path.
    TIMING_FAILED = "timing_failed"
    #: The plan misses a check of the verification.
    VERIFICATION_FAILED = "verification_failed"
    #: ``PlannerOptions.time_limit`` ran out.
    TIME_LIMIT = "time_limit"
    #: The face search found no sequence of pushes.
    NO_SEQUENCE = "no_sequence"


def _spline_doc(path: BSplinePath) -> dict[str, Any]:
    return {
        "degree": path.degree,
        "knots": path.knots,
        "control_points": path.control_points,
        "domain": list(path.domain),
    }


def _spline_of(doc: Mapping[str, Any]) -> BSplinePath:
    return BSplinePath(
        np.asarray(doc["knots"], dtype=np.float64),
        np.asarray(doc["control_points"], dtype=np.float64),
        int(doc["degree"]),
    )


def _pose_doc(pose: Pose, turn: float) -> dict[str, Any]:
    """A pose's entry, its heading turned by ``turn`` (from a face frame to the body's)."""
    return {"x": pose.x, "y": pose.y, "heading": None if pose.heading is None else pose.heading + turn}


def _push_of(scenario: Scenario, entry: Mapping[str, Any]) -> Plan:
    """A push of a multi-face plan, from its ``segments`` entry of ``plan.json``."""
    start, goal = (Pose(entry[k]["x"], entry[k]["y"], entry[k]["heading"]) for k in ("start", "goal"))
    face = scenario.pushed_on_face(int(entry["face"]), start, goal)
    path, law = _spline_of(entry["spline"]), piecewise_z(entry["timing"]["grid"], entry["timing"]["z"])
    trajectory, _ = sampled_push(face.model(), path, law)
    return Plan(True, PlanStatus.SUCCESS, "", law.T, face, trajectory=trajectory, path=path, time_law=law)


@dataclass(frozen=True)
class Segment:
    """One segment of a plan: a push on one face, or a transit of the pusher.

    Attributes
    ----------
    kind : {'push', 'transit'}
    face : int
        The pushed face; -1 for a transit (as the ``face`` column of ``trajectory.csv``).
    t_start, t_end : float
        [s].
    to_face : int
        The face the segment pushes or the transit reaches.
    """

    kind: str
    face: int
    t_start: float
    t_end: float
    to_face: int = 0

    def to_dict(self) -> dict[str, Any]:
        """The segment's entry in ``plan.json``."""
        return {
            "kind": self.kind,
            "face": self.face,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "to_face": self.to_face,
        }

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> Segment:
        """The segment of a :meth:`to_dict` entry."""
        face = int(doc["face"])
        return cls(
            str(doc["kind"]), face, float(doc["t_start"]), float(doc["t_end"]), int(doc.get("to_face", face))
        )


@dataclass(frozen=True, eq=False)
class Plan:
    """The result of :func:`plan`.

    Attributes
    ----------
    success : bool
        True when both steps succeeded and verification passed.
    status : PlanStatus
        How the plan ended; a string of :class:`PlanStatus` is converted.
    message : str
    T : float
        Duration [s] (``inf`` without a timing).
    trajectory : Trajectory or None
        Every state and input sampled uniformly in time on [0, T].
    path : BSplinePath or None
        The planned path, tau in [0, 1] (step 1's, or the joint stage's where faster).
    initial_path : BSplinePath or None
        The initial guess of the chosen candidate.
    geometric : GeometricResult or None
    timing : TimingResult or None
    time_law : PiecewiseZTimeLaw or None
        The time law of the trajectory (after step 2's slow-down between the nodes).
    verification : VerificationReport or None
    scenario : Scenario
    stats : dict
        Wall times of each step [s], candidate routes, solver statistics.
    segments : tuple of Segment
        The pushes and transits in turn; empty for one push on face 0 (see
        :attr:`all_segments`).
    pushes : tuple of Plan
        A multi-face plan's pushes, each planned in its face's frame
        (:func:`flatpush.planning.faces.search.face_scenario`); empty otherwise.
    """

    success: bool
    status: PlanStatus
    message: str
    T: float
    scenario: Scenario
    trajectory: Trajectory | None = None
    path: BSplinePath | None = None
    initial_path: BSplinePath | None = None
    geometric: GeometricResult | None = None
    timing: TimingResult | None = None
    time_law: PiecewiseZTimeLaw | None = None
    verification: VerificationReport | None = None
    stats: dict[str, Any] = field(default_factory=dict)
    segments: tuple[Segment, ...] = ()
    pushes: tuple[Plan, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", check_member("status", self.status, PlanStatus))

    @property
    def all_segments(self) -> tuple[Segment, ...]:
        """:attr:`segments`, or one push on face 0 over [0, T] for a single-face plan."""
        if self.segments or not math.isfinite(self.T):
            return self.segments
        return (Segment("push", 0, 0.0, self.T, 0),)

    @property
    def path_length(self) -> float:
        """Arc length of the slider's path [m], over all pushes of a multi-face plan
        (``nan`` without a path)."""
        if self.pushes:
            return float(sum(p.path_length for p in self.pushes))
        return self.path.length if self.path is not None else float("nan")

    @property
    def extent(self) -> str:
        """What the plan covers, for titles: ``'path length 12.130 m'``, or for a plan with
        face switches its segments, e.g. ``'3 segments: push 0, transit, push 1'``."""
        if not self.segments:
            return f"path length {self.path_length:.3f} m" if self.path is not None else "no path"
        kinds = ", ".join(f"push {s.face}" if s.kind == "push" else "transit" for s in self.segments)
        return f"{len(self.segments)} segment{'s' if len(self.segments) > 1 else ''}: {kinds}"

    def raise_if_failed(self) -> Plan:
        """Return ``self`` on success, else raise :class:`~flatpush.errors.InfeasibleError`."""
        if not self.success:
            raise InfeasibleError(f"{self.status}: {self.message}")
        return self

    # -- the plan.json document and the plan directory ------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The ``plan.json`` document: status, T [s], path length [m], the spline, the
        timing, each stage's statistics, the verification report and the scenario."""
        out: dict[str, Any] = {
            "flatpush_version": __version__,
            "status": self.status,
            "success": self.success,
            "message": self.message,
            "T": self.T,
            "path_length": self.path_length,
        }
        if self.path is not None:
            out["spline"] = _spline_doc(self.path)
        segments = [seg.to_dict() for seg in self.all_segments]
        pushes = iter(self.pushes)
        for entry in segments if self.pushes else ():  # each push's own plan, to execute it again
            if entry["kind"] == "push":
                push = next(pushes)
                assert push.path is not None and push.time_law is not None
                psi = self.scenario.slider.shape.face(entry["face"]).psi
                entry["spline"] = _spline_doc(push.path)
                entry["timing"] = {"grid": push.time_law.grid, "z": push.time_law.z}
                entry["start"], entry["goal"] = (
                    _pose_doc(pose, -psi) for pose in (push.scenario.start, push.scenario.goal)
                )
        out["segments"] = segments
        out["steps"] = self.stats
        if self.time_law is not None:
            out["timing"] = {"grid": self.time_law.grid, "z": self.time_law.z}
        out["verification"] = None if self.verification is None else self.verification.to_dict()
        out["scenario"] = dict(self.scenario.raw)
        return jsonable(out)

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any], source: str = "plan.json") -> Plan:
        """The plan of a :meth:`to_dict` document, without its trajectory (see :meth:`load`)
        and the solvers' own results.

        Raises
        ------
        InvalidInputError
            Naming ``source`` when the document is not a plan's.
        """
        try:
            scenario = parse_scenario(doc["scenario"], source=source)
            spline = doc.get("spline")
            path = None if spline is None else _spline_of(spline)
            timing = doc.get("timing")
            law = None if timing is None else piecewise_z(timing["grid"], timing["z"])
            entries = list(doc.get("segments") or ())
            pushes = tuple(
                _push_of(scenario, entry)
                for entry in entries
                if entry["kind"] == "push" and "spline" in entry
            )
            report = doc.get("verification")
            verification = None if report is None else VerificationReport.from_dict(report)
            T = doc.get("T")
            return cls(
                success=bool(doc["success"]),
                status=PlanStatus(doc["status"]),
                message=str(doc.get("message", "")),
                T=float("inf") if T is None else float(T),
                scenario=scenario,
                path=path,
                time_law=law,
                verification=verification,
                stats=dict(doc.get("steps") or {}),
                segments=tuple(Segment.from_dict(x) for x in entries) if pushes else (),
                pushes=pushes,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"{source}: expected a plan.json written by flatpush, got {exc!r}"
            ) from exc

    def save(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Write ``trajectory.csv`` and ``plan.json`` into ``directory`` (created if missing).

        Returns
        -------
        list of Path
            The two files.
        """
        if self.trajectory is None:
            raise InvalidInputError(f"plan: expected a plan with a trajectory, got status '{self.status}'")
        out = check_output_dir("directory", directory)
        out.mkdir(parents=True, exist_ok=True)
        written = [out / PLAN_FILES[0], out / PLAN_FILES[1]]
        slider, states = self.scenario.slider, self.trajectory.states
        origin = (
            None if slider.origin_is_center else slider.origin_at(states[:, 0], states[:, 1], states[:, 2])
        )
        self.trajectory.to_csv(written[0], origin, headless=self.scenario.pusher.limits.is_holonomic)
        with open(written[1], "w", encoding="utf-8") as fh:
            json.dump(self.to_dict(), fh, indent=2)
        return written

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> Plan:
        """The plan that :meth:`save` wrote into ``directory`` (or its ``plan.json`` file
        itself); the trajectory is read from ``trajectory.csv`` where it is there, else
        sampled from the spline and the timing.

        Raises
        ------
        InvalidInputError
            When there is no readable ``plan.json``.
        """
        where = Path(directory)
        file = where / PLAN_FILES[1] if where.is_dir() else where
        if not file.exists():
            raise InvalidInputError(f"{file}: expected the plan.json of 'flatpush plan -o DIR', not found")
        try:
            with open(file, encoding="utf-8") as fh:
                doc = json.load(fh)
        except (OSError, json.JSONDecodeError) as exc:
            raise InvalidInputError(f"{file}: expected a readable plan.json, got {exc}") from exc
        if not isinstance(doc, dict):
            raise InvalidInputError(f"{file}: expected a plan.json written by flatpush")
        plan = cls.from_dict(doc, source=str(file))
        csv = file.with_name(PLAN_FILES[0])
        if csv.exists():
            return replace(plan, trajectory=Trajectory.from_csv(csv))
        if plan.path is not None and plan.time_law is not None:  # sampled as the planner does
            trajectory, _ = sampled_push(plan.scenario.model(), plan.path, plan.time_law)
            return replace(plan, trajectory=trajectory)
        return plan
