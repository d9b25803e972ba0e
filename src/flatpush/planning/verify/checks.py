"""Independent verification of a planned push on a fine grid.

Everything is recomputed from the path and the time law through the flat maps, and the
geometry is checked with shapely on the slider's polygon and the pusher's disk, against
every obstacle (not only those the optimiser constrained). Nothing here reads the solvers'
own bookkeeping.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely
from numpy.typing import NDArray

from ...flatness import INPUT_NAMES, STATE_NAMES, mean_accelerations, states_inputs_along_path
from ...model import SliderPusher, wrap_angle
from ...paths import FlatPath
from ...replay import ReplayError
from ...scenario import Scenario
from ...timing import TimeLaw
from ..obstacles import polygon_array

__all__ = [
    "Check",
    "PushReplay",
    "VerificationReport",
    "least_clearances",
    "obstacle_clearances",
    "signed_distance",
    "verify",
]

RTOL = 1e-6


@dataclass(frozen=True)
class Check:
    """One verified quantity: its worst value against its limit.

    Attributes
    ----------
    name : str
    worst : float
        The worst value found (a minimum for lower bounds, a maximum for upper bounds).
    limit : float
    kind : {'min', 'max'}
        Whether ``worst`` must stay above (``'min'``) or below (``'max'``) ``limit``.
    ok : bool
        Within the limit up to a relative tolerance of 1e-6.
    at : float
        Time [s] (or path coordinate, for geometry) of the worst value.
    detail : str
    """

    name: str
    worst: float
    limit: float
    kind: str
    ok: bool
    at: float
    detail: str = ""


@dataclass(frozen=True)
class PushReplay:
    """How the output trajectory's rows of one push replay it (:mod:`flatpush.replay`).

    Attributes
    ----------
    face : int
        The pushed face.
    t_start, t_end : float
        The push's times in the plan [s].
    error : ReplayError
    """

    face: int
    t_start: float
    t_end: float
    error: ReplayError

    def to_dict(self) -> dict[str, Any]:
        """The entry of ``plan.json``."""
        return {"face": self.face, "t_start": self.t_start, "t_end": self.t_end, **self.error.to_dict()}

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> PushReplay:
        """The entry of a :meth:`to_dict` document."""
        return cls(int(doc["face"]), float(doc["t_start"]), float(doc["t_end"]), ReplayError.from_dict(doc))


@dataclass(frozen=True)
class VerificationReport:
    """All checks of a plan, with the grid sizes used.

    ``replay`` says, for each push, how closely the rows of the output trajectory replay
    their motion under eq. (dk); it describes the table written, not the plan, and does
    not enter ``ok``.
    """

    ok: bool
    checks: tuple[Check, ...]
    n_geometry_samples: int
    n_time_samples: int
    replay: tuple[PushReplay, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form."""
        return {
            "ok": self.ok,
            "n_geometry_samples": self.n_geometry_samples,
            "n_time_samples": self.n_time_samples,
            "rtol": RTOL,
            "checks": [asdict(c) for c in self.checks],
            "replay": [r.to_dict() for r in self.replay],
        }

    @property
    def worst_replay(self) -> PushReplay | None:
        """The push whose rows replay worst, relative to the tolerances (None: no rows)."""
        return max(self.replay, key=lambda r: r.error.ratio, default=None)

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> VerificationReport:
        """The report of a :meth:`to_dict` document (JSON's nulls read as infinite worst values)."""

        def number(value: Any) -> float:
            return float("inf") if value is None else float(value)

        checks = tuple(
            Check(
                str(c["name"]),
                number(c["worst"]),
                number(c["limit"]),
                str(c["kind"]),
                bool(c["ok"]),
                number(c["at"]),
                str(c.get("detail", "")),
            )
            for c in doc["checks"]
        )
        replay = tuple(PushReplay.from_dict(r) for r in doc.get("replay") or ())
        return cls(
            bool(doc["ok"]), checks, int(doc["n_geometry_samples"]), int(doc["n_time_samples"]), replay
        )

    @property
    def failures(self) -> tuple[Check, ...]:
        """The checks that failed."""
        return tuple(c for c in self.checks if not c.ok)

    @property
    def failure(self) -> str | None:
        """The first failed check in one line, with its worst value and limit; None where
        every check passed."""
        if self.ok:
            return None
        worst = self.failures[0]
        return f"verification failed: {worst.name} = {worst.worst:.6g} against limit {worst.limit:.6g}"


def _check(
    name: str,
    values: NDArray[np.float64],
    where: NDArray[np.float64],
    limit: float,
    kind: str,
    scale: float,
    detail: str = "",
) -> Check:
    if kind == "max":
        k = int(np.argmax(values))
        ok = bool(values[k] <= limit + RTOL * scale)
    else:
        k = int(np.argmin(values))
        ok = bool(values[k] >= limit - RTOL * scale)
    return Check(name, float(values[k]), float(limit), kind, ok, float(where[k]), detail)


def signed_distance(geometries: object, obstacle: shapely.Polygon) -> NDArray[np.float64]:
    """Distance to ``obstacle``, negative where a geometry's interior overlaps it.

    shapely's distance is 0 for overlapping shapes, which would pass a zero clearance; an
    overlap counts here as minus the square root of the overlapping area (a point inside
    the obstacle as minus its distance to the boundary).
    """
    geoms = np.asarray(geometries, dtype=object)
    d = np.asarray(shapely.distance(geoms, obstacle), dtype=np.float64)
    inside = np.asarray(shapely.intersects(geoms, obstacle)) & ~np.asarray(shapely.touches(geoms, obstacle))
    if np.any(inside):
        area = np.asarray(shapely.area(shapely.intersection(geoms[inside], obstacle)), dtype=np.float64)
        depth = np.asarray(shapely.distance(geoms[inside], obstacle.exterior), dtype=np.float64)
        d[inside] = -np.where(area > 0, np.sqrt(area), np.maximum(depth, 1e-300))
    return d


def obstacle_clearances(
    model: SliderPusher,
    obstacles: Sequence[npt.ArrayLike],
    slider_poses: npt.ArrayLike,
    pusher_positions: npt.ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Signed distances of the slider's rectangle and the pusher's disk to each obstacle.

    Parameters
    ----------
    model : SliderPusher
        Its width, length and pusher radius [m].
    obstacles : sequence of array_like, shape (n_i, 2)
        Polygon vertices [m].
    slider_poses : array_like, shape (n, 3)
        ``(x_s, y_s, theta_s)`` [m, m, rad].
    pusher_positions : array_like, shape (n, 2)
        The pusher's centre [m].

    Returns
    -------
    (ndarray, ndarray), each shape (n_obstacles, n)
        Slider and pusher clearance [m], negative where they overlap an obstacle
        (:func:`signed_distance`).
    """
    poses = np.asarray(slider_poses, dtype=np.float64).reshape(-1, 3)
    centres = np.asarray(pusher_positions, dtype=np.float64).reshape(-1, 2)
    sliders = shapely.polygons(model.outline_at(poses[:, 0], poses[:, 1], poses[:, 2]))
    disks = shapely.points(centres)
    d_slider = np.empty((len(obstacles), poses.shape[0]))
    d_pusher = np.empty_like(d_slider)
    for i, vertices in enumerate(obstacles):
        obstacle = shapely.Polygon(np.asarray(vertices, dtype=np.float64))
        d_slider[i] = signed_distance(sliders, obstacle)
        d_pusher[i] = signed_distance(disks, obstacle) - model.pusher_radius
    return d_slider, d_pusher


def _bodies(
    model: SliderPusher, poses: NDArray[np.float64], centres: NDArray[np.float64]
) -> dict[str, tuple[NDArray[Any], float]]:
    """The slider's polygons at ``poses`` (n, 3) and the pusher's centres ``centres``
    (n, 2), each with the radius that its distance to an obstacle loses."""
    outline = model.outline_at(poses[:, 0], poses[:, 1], poses[:, 2])
    return {
        "slider": (shapely.polygons(outline), 0.0),
        "pusher": (shapely.points(centres), model.pusher_radius),
    }


def least_clearances(
    model: SliderPusher,
    obstacles: Sequence[npt.ArrayLike],
    slider_poses: npt.ArrayLike,
    pusher_positions: npt.ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.float64], NDArray[np.intp]]:
    """The least signed distance of the slider's rectangle and of the pusher's disk to each
    obstacle over all poses, and the pose where it occurs: the minima of
    :func:`obstacle_clearances`, from nearest-neighbour queries of an STR-tree of the poses
    (the exact signed distance over every pose only for an obstacle that a pose overlaps).

    Returns
    -------
    slider, slider_at, pusher, pusher_at : ndarray, each shape (n_obstacles,)
        Least clearances [m] and the indices of their poses.
    """
    poses = np.asarray(slider_poses, dtype=np.float64).reshape(-1, 3)
    centres = np.asarray(pusher_positions, dtype=np.float64).reshape(-1, 2)
    polygons = polygon_array(obstacles)
    out: list[NDArray[Any]] = []
    for geoms, radius in _bodies(model, poses, centres).values():
        least, at = np.full(polygons.size, np.inf), np.zeros(polygons.size, dtype=np.intp)
        if polygons.size:
            (obs, nearest), dist = shapely.STRtree(geoms).query_nearest(
                polygons, return_distance=True, all_matches=False
            )
            least[obs], at[obs] = dist, nearest
            for i in np.flatnonzero(least <= 0.0):  # overlaps: the depth of each pose
                depth = signed_distance(geoms, polygons[i])
                at[i] = int(np.argmin(depth))
                least[i] = depth[at[i]]
        out += [least - radius, at]
    return out[0], out[1], out[2], out[3]


#: The samples into which :func:`geometry_checks` cuts every cell where a clearance may dip
#: below its limit, or ``|c|`` rise above its bound, between the path samples.
BETWEEN_SAMPLES = 16

#: The share of the half face beyond which :func:`geometry_checks` samples ``|c|`` finer.
CONTACT_WATCH = 0.8


def _inside_cells(tau: NDArray[np.float64], cells: NDArray[np.intp]) -> NDArray[np.float64]:
    """The :data:`BETWEEN_SAMPLES` - 1 equidistant points inside each of the cells ``cells``
    of ``tau``."""
    frac = np.arange(1, BETWEEN_SAMPLES) / BETWEEN_SAMPLES
    return np.asarray((tau[cells, None] + np.diff(tau)[cells, None] * frac).ravel(), dtype=np.float64)


def _states_at(model: SliderPusher, path: FlatPath, tau: NDArray[np.float64]) -> NDArray[np.float64]:
    """The states of the flat maps at path coordinates ``tau``, shape (n, 7)."""
    states, _ = states_inputs_along_path(model, path.derivatives(tau), np.zeros_like(tau))
    return np.asarray(states, dtype=np.float64)


def _between_samples(
    model: SliderPusher,
    scenario: Scenario,
    path: FlatPath,
    tau: NDArray[np.float64],
    states: NDArray[np.float64],
    least: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]],
) -> None:
    """Lower ``least`` (each body's least clearance to each obstacle, and where, updated in
    place) by the clearances on :data:`BETWEEN_SAMPLES` samples of every cell where it may
    dip below the limit between the path samples.

    A body's distance to a convex piece changes by no more than its points move, so in a
    cell whose points move by at most ``m`` (a chord at each end of the cell: half of it
    from the nearer end), a clearance can only dip below the limit where its smaller end
    value is less than the limit plus ``m``.
    """
    if tau.size < 2:
        return
    outline = model.outline_at(states[:, 0], states[:, 1], states[:, 2])
    moves = {
        "slider": np.max(np.linalg.norm(np.diff(outline, axis=0), axis=-1), axis=-1),
        "pusher": np.linalg.norm(np.diff(states[:, 4:6], axis=0), axis=-1),
    }
    limit = scenario.clearance
    polygons = polygon_array(scenario.obstacles)
    for body, (geoms, radius) in _bodies(model, states[:, :3], states[:, 4:6]).items():
        values, at = least[body]
        reach = limit + float(np.max(moves[body]))
        near = np.flatnonzero(values < reach)
        if near.size == 0:
            continue
        tree = shapely.STRtree(geoms)
        for i in near:
            # a cell is at risk only where an end lies within reach of the obstacle
            ends = tree.query(polygons[i], predicate="dwithin", distance=reach + radius)
            d = np.full(tau.size, np.inf)
            d[ends] = signed_distance(geoms[ends], polygons[i]) - radius
            cells = np.flatnonzero(np.minimum(d[:-1], d[1:]) < limit + moves[body])
            if cells.size == 0:
                continue
            fine = _inside_cells(tau, cells)
            fine_states = _states_at(model, path, fine)
            fine_geoms, _ = _bodies(model, fine_states[:, :3], fine_states[:, 4:6])[body]
            f = signed_distance(fine_geoms, polygons[i]) - radius
            k = int(np.argmin(f))
            if f[k] < values[i]:
                values[i], at[i] = f[k], fine[k]


def geometry_checks(
    model: SliderPusher, scenario: Scenario, path: FlatPath, tau: NDArray[np.float64]
) -> list[Check]:
    """Clearance of slider and pusher to every obstacle and the workspace, and ``|c| <= a/2``,
    at the path coordinates ``tau``."""
    states = _states_at(model, path, tau)
    c = states[:, 3]
    pusher = states[:, 4:6]
    scale = max(model.width, model.length)
    # c within the face [c_min, c_max]: its distance from the face's middle against the half
    # face (|c| <= a/2 on a rectangle)
    lo, hi = model.contact_range
    middle, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    # c follows the curvature, which peaks between the samples near a cusp: every cell with
    # an end beyond CONTACT_WATCH of the half face is sampled finer
    off = np.abs(c - middle)
    fine = _inside_cells(tau, np.flatnonzero(np.maximum(off[:-1], off[1:]) > CONTACT_WATCH * half))
    at = np.concatenate([tau, fine])
    if fine.size:
        off = np.concatenate([off, np.abs(_states_at(model, path, fine)[:, 3] - middle)])
    checks = [_check("contact |c|", off, at, half, "max", half)]
    r = model.pusher_radius
    clr = scenario.clearance
    slider, slider_at, pushed, pushed_at = least_clearances(model, scenario.obstacles, states[:, :3], pusher)
    least = {"slider": (slider, tau[slider_at]), "pusher": (pushed, tau[pushed_at])}
    _between_samples(model, scenario, path, tau, states, least)
    for i in range(len(scenario.obstacles)):
        for body, (values, at) in least.items():
            ok = bool(values[i] >= clr - RTOL * scale)
            checks.append(
                Check(f"obstacle {i}: {body} clearance", float(values[i]), clr, "min", ok, float(at[i]))
            )
    if scenario.workspace is not None:
        w = scenario.workspace
        corners = model.outline_at(states[:, 0], states[:, 1], states[:, 2])
        margin = np.minimum.reduce(
            [
                corners[..., 0].min(1) - w.xmin,
                w.xmax - corners[..., 0].max(1),
                corners[..., 1].min(1) - w.ymin,
                w.ymax - corners[..., 1].max(1),
                pusher[:, 0] - r - w.xmin,
                w.xmax - pusher[:, 0] - r,
                pusher[:, 1] - r - w.ymin,
                w.ymax - pusher[:, 1] - r,
            ]
        )
        checks.append(_check("workspace clearance", margin, tau, clr, "min", scale))
    return checks


def timing_checks(
    model: SliderPusher, scenario: Scenario, path: FlatPath, law: TimeLaw, n: int
) -> list[Check]:
    """Pusher limits along the timed trajectory, sampled uniformly in time.

    Velocities come from the flat maps at each sample; accelerations are central finite
    differences of those velocities over the fine time grid.
    """
    t = np.linspace(0.0, law.T, n)
    tau = law.tau(t)
    states, inputs = states_inputs_along_path(model, path.derivatives(tau), law.tau_dot(t))
    lim = scenario.pusher.limits
    v_p, w_p, v_n = (inputs[:, INPUT_NAMES.index(k)] for k in ("v_p", "omega_p", "v_n"))
    checks = [
        _check("pusher speed |v_p|", np.abs(v_p), t, lim.max_speed, "max", lim.max_speed),
        _check("pushing v_n >= 0", v_n, t, 0.0, "min", lim.max_speed),
        _check("at rest at the start", np.abs(v_p[:1]), t[:1], 0.0, "max", lim.max_speed),
        _check("at rest at the end", np.abs(v_p[-1:]), t[-1:], 0.0, "max", lim.max_speed),
    ]
    if not lim.is_holonomic:
        checks.insert(
            1,
            _check("pusher turn rate |omega_p|", np.abs(w_p), t, lim.max_turn_rate, "max", lim.max_turn_rate),
        )
    mid = 0.5 * (t[1:] + t[:-1])
    if lim.is_holonomic and lim.max_accel is not None:
        acc = mean_accelerations(t, v_p, states[:, STATE_NAMES.index("theta_p")])
        checks.append(_check("pusher acceleration |a_p|", acc, mid, lim.max_accel, "max", lim.max_accel))
    elif lim.max_accel is not None:
        acc = np.abs(np.diff(v_p) / np.diff(t))
        checks.append(_check("pusher acceleration |dv_p/dt|", acc, mid, lim.max_accel, "max", lim.max_accel))
    if lim.max_angular_accel is not None:
        acc = np.abs(np.diff(w_p) / np.diff(t))
        checks.append(
            _check(
                "pusher angular acceleration |domega_p/dt|",
                acc,
                mid,
                lim.max_angular_accel,
                "max",
                lim.max_angular_accel,
            )
        )
    return checks


def verify(
    scenario: Scenario, path: FlatPath, law: TimeLaw, geometry_samples: int | npt.ArrayLike, n_time: int
) -> VerificationReport:
    """Check a plan: the geometry at path samples, the limits on ``n_time`` time samples.

    Parameters
    ----------
    scenario : Scenario
    path : FlatPath
    law : TimeLaw
    geometry_samples : int or array_like
        Number of equidistant path samples, or the path coordinates themselves (the planner
        passes its solver grid with every cell cut in ten).
    n_time : int
        Number of equidistant time samples on [0, T].
    """
    lo, hi = path.domain
    if isinstance(geometry_samples, (int, np.integer)):
        tau = np.linspace(lo, hi, int(geometry_samples))
    else:
        tau = np.asarray(geometry_samples, dtype=np.float64)
    model = scenario.model()
    checks = geometry_checks(model, scenario, path, tau) + timing_checks(model, scenario, path, law, n_time)
    # the end points
    ends = path(np.array([lo, hi]))
    goal_err = float(np.hypot(*(ends[1] - scenario.goal.position)))
    start_err = float(np.hypot(*(ends[0] - scenario.start.position)))
    scale = max(model.width, model.length)
    checks.append(Check("start position error", start_err, 0.0, "max", start_err <= 1e-6 * scale, lo))
    checks.append(Check("goal position error", goal_err, 0.0, "max", goal_err <= 1e-6 * scale, hi))
    for name, pose, at in (("start", scenario.start, lo), ("goal", scenario.goal, hi)):
        if pose.heading is not None:
            err = float(abs(wrap_angle(path.heading(at) - pose.heading)))
            checks.append(Check(f"{name} heading error", err, 0.0, "max", err <= 1e-6, at))
    return VerificationReport(all(c.ok for c in checks), tuple(checks), int(tau.size), n_time)
