"""Executing pushes in MuJoCo: a rigid-body check of the quasi-static model.

:class:`MujocoSimulator` runs the world of :mod:`flatpush.execution.mujoco_world` under
commanded unicycle inputs ``(v_p, omega_p)``: the pusher's pose is integrated exactly over
each :meth:`MujocoSimulator.step` (:func:`unicycle_step`) and imposed at every physics
substep. Every substep in which the slider or the pusher touches an obstacle is counted
(:meth:`MujocoSimulator.obstacle_contacts`).

:func:`flatpush.pressure.coulomb_beta` is the exact quasi-static counterpart of the support
grid: eq. (dk) with a beta that depends on the contact offset.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .._validate import check_array, check_nonnegative
from ..errors import InvalidInputError
from ..model import SliderPusher
from ..pressure import BetaKind, beta_from_points

if TYPE_CHECKING:
    from ..scenario import Scenario
from .mujoco_world import MujocoSettings, _mujoco, _quat_z, _yaw, build_xml, slider_geom_name, support_points

__all__ = ["MujocoSimulator", "unicycle_step"]


def unicycle_step(pose: npt.ArrayLike, v_p: float, omega_p: float, dt: float) -> NDArray[np.float64]:
    """Exact unicycle motion over ``dt`` at constant ``(v_p, omega_p)`` (body y-axis heading).

    ``(x, y)`` moves by ``v dt sinc(omega dt / 2) (-sin(theta + omega dt/2), cos(theta + omega dt/2))``
    and ``theta`` by ``omega dt``.

    Parameters
    ----------
    pose : array_like, shape (3,)
        ``(x_p, y_p, theta_p)`` [m, m, rad].
    v_p, omega_p : float
        Forward speed [m/s] and turn rate [rad/s].
    dt : float
        Duration [s].

    Returns
    -------
    ndarray, shape (3,)

    Examples
    --------
    >>> np.round(unicycle_step([0, 0, 0], 1.0, np.pi, 1.0), 6).tolist()
    [-0.63662, 0.0, 3.141593]
    """
    x, y, th = (float(v) for v in np.asarray(pose, dtype=np.float64).reshape(3))
    half = 0.5 * omega_p * dt
    dist = v_p * dt * float(np.sinc(half / np.pi))
    mid = th + half
    return np.array([x - dist * math.sin(mid), y + dist * math.cos(mid), th + omega_p * dt])


class MujocoSimulator:
    """The slider-pusher in MuJoCo, driven by the pusher's unicycle inputs.

    Follows the ``PushSimulator`` protocol of :mod:`flatpush.execution.base`:
    :meth:`reset`, :meth:`step`, :meth:`slider_pose`, :meth:`pusher_pose`, :meth:`contact`.

    Parameters
    ----------
    source : Scenario or SliderPusher
        A scenario (its model and obstacles are used) or a model.
    obstacles : sequence of array_like, shape (n_i, 2), optional
        Polygons [m]; by default the scenario's (none for a bare model).
    settings : MujocoSettings, optional
    **overrides
        Fields of :class:`MujocoSettings` (e.g. ``grid=5, timestep=5e-4``).

    Attributes
    ----------
    model : SliderPusher
        The simulated slider and pusher (its ``beta`` is not used: the physics decides).
    settings : MujocoSettings
    obstacles : tuple of ndarray, shape (n_i, 2)
    xml : str
        The MJCF model.
    mj_model, mj_data : mujoco.MjModel, mujoco.MjData

    Examples
    --------
    >>> from flatpush import SliderPusher
    >>> sim = MujocoSimulator(SliderPusher(1.0, 1.0, 0.2), grid=3)
    >>> sim.reset([0, 0, 0, 0], [0, -0.7, 0])
    >>> for _ in range(100):  # 1 s at 0.05 m/s, straight through the centre
    ...     sim.step(0.05, 0.0, 0.01)
    >>> (sim.slider_pose().round(3) + 0.0).tolist(), abs(round(sim.contact(), 6)), sim.obstacle_contacts()
    ([0.0, 0.05, 0.0], 0.0, 0)
    """

    def __init__(
        self,
        source: Scenario | SliderPusher,
        obstacles: Sequence[npt.ArrayLike] | None = None,
        settings: MujocoSettings | None = None,
        **overrides: Any,
    ) -> None:
        if isinstance(source, SliderPusher):
            model = source
            polys: Sequence[npt.ArrayLike] = () if obstacles is None else obstacles
            workspace = None
            ends: list[NDArray[np.float64]] = []
        elif hasattr(source, "model") and hasattr(source, "obstacles"):
            model = source.body_model()
            polys = source.obstacles if obstacles is None else obstacles
            workspace = source.workspace
            ends = [source.start.position[None, :], source.goal.position[None, :]]
        else:
            raise InvalidInputError(f"source: expected a Scenario or a SliderPusher, got {source!r}")
        if model.pusher_radius <= 0.0:
            raise InvalidInputError(
                f"pusher_radius: expected a radius > 0 for the MuJoCo cylinder, got {model.pusher_radius!r}"
            )
        base = settings if settings is not None else MujocoSettings()
        if overrides:
            unknown = set(overrides) - set(MujocoSettings.__dataclass_fields__)
            if unknown:
                raise InvalidInputError(
                    f"{sorted(unknown)[0]}: unknown setting (expected fields of MujocoSettings)"
                )
            from dataclasses import replace

            base = replace(base, **overrides)
        self.model = model
        self.settings = base
        self.obstacles = tuple(check_array(f"obstacles[{i}]", p, last_dim=2) for i, p in enumerate(polys))
        self.extent = self._extent(workspace, ends)
        self.xml = build_xml(model, self.obstacles, base, self.extent)
        mj = _mujoco()
        self._mj = mj
        self.mj_model = mj.MjModel.from_xml_string(self.xml)
        self.mj_data = mj.MjData(self.mj_model)
        self._slider_body = self.mj_model.body("slider").id
        self._slider_geoms = np.array(
            [self.mj_model.geom(slider_geom_name(i)).id for i in range(len(model.parts))]
        )
        self._pusher_geom = self.mj_model.geom("pusher").id
        self._obstacle_geoms = np.array(
            [
                g
                for g in range(self.mj_model.ngeom)
                if (self.mj_model.geom(g).name or "").startswith("obstacle")
            ],
            dtype=np.int64,
        )
        # the obstacle geoms are built one after another: a range test finds them
        self._obstacle_range = (
            (int(self._obstacle_geoms.min()), int(self._obstacle_geoms.max()))
            if self._obstacle_geoms.size
            else None
        )
        self._pusher_body = self.mj_model.body("pusher").id
        if base.pusher == "joint":
            self._pq = int(self.mj_model.joint("pusher_x").qposadr[0])
            self._pv = int(self.mj_model.joint("pusher_x").dofadr[0])
        self._sq = int(self.mj_model.joint("slider").qposadr[0])
        self._sv = int(self.mj_model.joint("slider").dofadr[0])
        self._qpos_rest = self._settle()
        self._z_rest = float(self._qpos_rest[self._sq + 2])
        self._pose = np.zeros(3)
        self._contacts = 0
        self._contact_log: list[tuple[float, str]] = []
        self._history: list[NDArray[np.float64]] = []
        self.reset([0.0, 0.0, 0.0, 0.0], [0.0, -model.alpha, 0.0])

    # ----------------------------------------------------------------------------------
    # construction helpers
    # ----------------------------------------------------------------------------------

    def _extent(self, workspace: Any, extra: list[NDArray[np.float64]]) -> tuple[float, float, float, float]:
        pts = [np.zeros((1, 2)), *self.obstacles, *extra]
        if workspace is not None:
            pts.append(np.array([[workspace.xmin, workspace.ymin], [workspace.xmax, workspace.ymax]]))
        allv = np.vstack(pts)
        lo, hi = allv.min(0), allv.max(0)
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))

    def _settle(self) -> NDArray[np.float64]:
        """The rest configuration of slider and legs under gravity (pusher far away)."""
        mj, d = self._mj, self.mj_data
        mj.mj_resetData(self.mj_model, d)
        far = np.array([0.0, -self.model.alpha - 10.0 * max(self.model.width, self.model.length), 0.0])
        self._place_pusher(far, 0.0, 0.0)
        for _ in range(math.ceil(0.5 / self.mj_model.opt.timestep)):
            mj.mj_step(self.mj_model, d)
        rest = np.array(d.qpos, dtype=np.float64)
        q = self._sq
        rest[q : q + 2] = 0.0
        rest[q + 3 : q + 7] = (1.0, 0.0, 0.0, 0.0)  # flat: drop the settling's round-off tilt
        return rest

    def _place_pusher(self, pose: NDArray[np.float64], v_p: float, omega_p: float) -> None:
        d = self.mj_data
        if self.settings.pusher == "mocap":
            mid = int(self.mj_model.body_mocapid[self._pusher_body])
            d.mocap_pos[mid, :2] = pose[:2]
            d.mocap_quat[mid] = _quat_z(float(pose[2]))
            return
        q, v = self._pq, self._pv
        d.qpos[q : q + 3] = pose
        th = float(pose[2])
        d.qvel[v : v + 3] = (-v_p * math.sin(th), v_p * math.cos(th), omega_p)

    # ----------------------------------------------------------------------------------
    # the PushSimulator protocol
    # ----------------------------------------------------------------------------------

    def reset(self, slider_state: npt.ArrayLike, pusher_pose: npt.ArrayLike) -> None:
        """Place the slider at rest and the pusher at a pose; clear the contact count.

        Parameters
        ----------
        slider_state : array_like, shape (4,)
            ``(x_s, y_s, theta_s, c)``; c is implied by the pusher pose and not used.
        pusher_pose : array_like, shape (3,)
            ``(x_p, y_p, theta_p)`` [m, m, rad].
        """
        x = check_array("slider_state", slider_state)
        if x.shape != (4,):
            raise InvalidInputError(
                f"slider_state: expected shape (4,) = (x_s, y_s, theta_s, c), got {x.shape}"
            )
        p = check_array("pusher_pose", pusher_pose)
        if p.shape != (3,):
            raise InvalidInputError(f"pusher_pose: expected shape (3,) = (x_p, y_p, theta_p), got {p.shape}")
        mj, d = self._mj, self.mj_data
        mj.mj_resetData(self.mj_model, d)
        d.qpos[:] = self._qpos_rest
        q = self._sq
        d.qpos[q : q + 3] = (x[0], x[1], self._z_rest)
        d.qpos[q + 3 : q + 7] = _quat_z(float(x[2]))
        d.qvel[:] = 0.0
        self._pose = p.copy()
        self._place_pusher(self._pose, 0.0, 0.0)
        mj.mj_forward(self.mj_model, d)
        self._contacts = 0
        self._contact_log = []
        self._theta_s = float(x[2])
        self._history = [self._snapshot()]

    def step(self, v_p: float, omega_p: float, dt: float) -> None:
        """Drive the pusher at constant ``(v_p, omega_p)`` for ``dt`` seconds.

        The pusher pose is integrated exactly (:func:`unicycle_step`) and imposed at each of
        ``ceil(dt / timestep)`` equal physics substeps.
        """
        vp = float(v_p)
        wp = float(omega_p)
        if not (math.isfinite(vp) and math.isfinite(wp)):
            raise InvalidInputError(f"v_p, omega_p: expected finite numbers, got {v_p!r}, {omega_p!r}")
        dt = check_nonnegative("dt", dt)
        if dt == 0.0:
            return
        n = max(1, math.ceil(dt / self.settings.timestep * (1.0 - 1e-9)))
        h = dt / n
        mj, m, d = self._mj, self.mj_model, self.mj_data
        m.opt.timestep = h
        start = self._pose.copy()
        for k in range(1, n + 1):
            target = unicycle_step(start, vp, wp, k * h)
            if self.settings.pusher == "mocap":
                self._place_pusher(target, vp, wp)
            else:
                # the pose at the start of the substep, moving at the commanded velocity
                self._place_pusher(unicycle_step(start, vp, wp, (k - 1) * h), vp, wp)
            mj.mj_step(m, d)
            self._count_obstacle_contacts()
        self._pose = unicycle_step(start, vp, wp, dt)
        if self.settings.pusher == "joint":
            self._place_pusher(self._pose, vp, wp)
            mj.mj_forward(m, d)
        self._history.append(self._snapshot())

    def slider_pose(self) -> NDArray[np.float64]:
        """``(x_s, y_s, theta_s)`` [m, m, rad]; theta_s is unwrapped since :meth:`reset`."""
        q = self._sq
        d = self.mj_data
        yaw = _yaw(np.asarray(d.qpos[q + 3 : q + 7]))
        self._theta_s += (yaw - self._theta_s + math.pi) % (2.0 * math.pi) - math.pi
        return np.array([float(d.qpos[q]), float(d.qpos[q + 1]), self._theta_s])

    def pusher_pose(self) -> NDArray[np.float64]:
        """``(x_p, y_p, theta_p)`` [m, m, rad] of the kinematic pusher."""
        return self._pose.copy()

    def contact(self) -> float | None:
        """Contact offset c [m] in the slider frame while the pusher touches the slider, else None.

        c is the pusher centre's body-x coordinate (the paper's c when the pusher is on the
        pushed face ``y = -b/2``); None when MuJoCo reports no pusher-slider contact, that
        is, when the two are more than ``TOUCH_MARGIN`` apart.
        """
        d = self.mj_data
        if d.ncon == 0:
            return None
        geom = d.contact.geom
        slider = np.isin(geom, self._slider_geoms)
        pair = (slider[:, 0] & (geom[:, 1] == self._pusher_geom)) | (
            (geom[:, 0] == self._pusher_geom) & slider[:, 1]
        )
        if not np.any(pair):  # MuJoCo lists the pair only within TOUCH_MARGIN
            return None
        return float(self.pusher_in_slider_frame()[0])

    # ----------------------------------------------------------------------------------
    # extras
    # ----------------------------------------------------------------------------------

    def pusher_in_slider_frame(self) -> NDArray[np.float64]:
        """The pusher centre in the slider's body frame, shape (2,) [m]."""
        x, y, th = self.slider_pose()
        dx, dy = self._pose[0] - x, self._pose[1] - y
        c, s = math.cos(th), math.sin(th)
        return np.array([c * dx + s * dy, -s * dx + c * dy])

    def state(self) -> NDArray[np.float64]:
        """``(x_s, y_s, theta_s, c)`` with c from the pusher's body-x position (touching or not)."""
        return np.append(self.slider_pose(), self.pusher_in_slider_frame()[0])

    def slider_velocity(self) -> NDArray[np.float64]:
        """``(xdot_s, ydot_s, thetadot_s)`` of the slider in the world frame."""
        v = self._sv
        d = self.mj_data
        return np.array([float(d.qvel[v]), float(d.qvel[v + 1]), float(d.qvel[v + 5])])

    def tilt(self) -> float:
        """Angle between the slider's body z-axis and the vertical [rad] (0 when flat)."""
        zz = float(self.mj_data.xmat[self._slider_body][8])
        return math.acos(max(-1.0, min(1.0, zz)))

    @property
    def time(self) -> float:
        """Simulated time since :meth:`reset` [s]."""
        return float(self.mj_data.time)

    def obstacle_contacts(self) -> int:
        """Physics substeps since :meth:`reset` in which the slider or the pusher touched an obstacle."""
        return self._contacts

    def obstacle_contact_log(self) -> list[tuple[float, str]]:
        """``(time, geom name)`` of each substep's first obstacle contact (capped at 1000 entries)."""
        return list(self._contact_log)

    def grid_points(self) -> NDArray[np.float64]:
        """The support points in the slider's body frame, shape (n, 2) [m]."""
        return support_points(self.model, self.settings.grid)

    def grid_beta(self, kind: BetaKind = "limit_surface") -> float:
        """Geometric factor of the support grid (equal loads): eq. (dk)'s beta for this slider."""
        pts = self.grid_points()
        return beta_from_points(
            pts, np.ones(len(pts)), kind, scale=float(np.hypot(self.model.width, self.model.length))
        )

    def history(self) -> NDArray[np.float64]:
        """Recorded ``(t, x_s, y_s, theta_s, x_p, y_p, theta_p)`` after reset and each step, shape (n, 7)."""
        return np.array(self._history)

    def _snapshot(self) -> NDArray[np.float64]:
        return np.concatenate([[self.time], self.slider_pose(), self._pose])

    def _count_obstacle_contacts(self) -> None:
        if self._obstacle_range is None:
            return
        d = self.mj_data
        if d.ncon == 0:
            return
        lo, hi = self._obstacle_range
        geom = d.contact.geom
        on_obstacle = (geom >= lo) & (geom <= hi)
        hit = on_obstacle.any(axis=1) & (d.contact.dist <= 0.0)
        if not hit.any():
            return
        self._contacts += 1
        if len(self._contact_log) < 1000:
            i = int(np.argmax(hit))
            other = int(geom[i, 1] if on_obstacle[i, 0] else geom[i, 0])
            self._contact_log.append((self.time, str(self.mj_model.geom(other).name)))
