"""Executing pushes in MuJoCo: a rigid-body check of the quasi-static model.

The world
---------
* **Slider**: a thin box (height 2% of its smaller side) on a free joint, touching the floor
  only through ``n x n`` small spheres at the centres of equal cells of its bottom face
  (default 7 x 7): a discrete, nearly uniform pressure. Its least-work and limit-surface
  factors (:meth:`MujocoSimulator.grid_beta`, i.e. ``beta_from_points`` with equal loads)
  are within 1% and 1% of the uniform-pressure beta_1 and beta_2 (``beta_1^2`` of a
  midpoint grid is ``(1 - 1/n^2)`` of the continuum's); 5 x 5 is 2% off, 9 x 9 costs twice
  as much per step. Coulomb friction ``floor_friction`` with elliptic cones (condim 3;
  pyramidal cones are anisotropic and bias the turning).
* **Equal loads by construction**: each sphere sits on a light leg, a vertical slide joint
  with a preloaded spring (travel a quarter of the box height at the design load), so
  that each support carries ``mass * g / n^2`` on average. Rigidly attached spheres are
  statically indeterminate, and MuJoCo's soft contacts lift a sliding body (the
  elliptic-cone cost trades normal against tangential residual), so the box chatters on
  a few spheres at a time and the load sharing is far from uniform
  (``support='rigid'`` keeps that variant for comparison).
* **Pusher**: a kinematic vertical cylinder of radius r, frictionless against the box
  (an explicit contact pair with condim 1, listed from ``TOUCH_MARGIN`` apart,
  pushing only in penetration). It follows commanded unicycle inputs
  ``(v_p, omega_p)``: its pose is integrated exactly over each :meth:`MujocoSimulator.step`
  (:func:`unicycle_step`) and imposed at every physics substep. By default
  (``pusher='joint'``) it is a heavy body on two slide joints and a hinge whose position
  and velocity are overwritten before each substep, so the contact solver sees its true
  velocity; ``pusher='mocap'`` uses a mocap body, which the solver treats as static.
* **Obstacles**: static prisms, one mesh per convex piece of each polygon. Every physics
  substep in which the slider or the pusher touches one is counted
  (:meth:`MujocoSimulator.obstacle_contacts`).

Numerics: Newton solver with a sparse Jacobian (much faster than dense here), time step
1 ms, stiff contacts (solref time constant 4 steps, solimp 0.99-0.999), impratio 10. The
study in ``bench/mujoco_study.py`` shows the results converged in the time step, the
contact stiffness, the grid and the solver options.

:func:`coulomb_beta` is the exact quasi-static counterpart of the support grid: eq. (dk)
with a beta that depends on the contact offset.

``mujoco`` is imported lazily: ``import flatpush`` never needs it. MuJoCo fixes its GL
backend when it is first imported: flatpush chooses ``MUJOCO_GL=egl`` when no display is
set and nothing else chose first. Where no GL context can be made, :func:`render_gif`
draws the recorded poses with matplotlib instead and says so.

Headings follow the paper: the slider's and the pusher's body y-axes point along
``(-sin theta, cos theta)``; the slider is pushed on its face at body ``y = -b/2``.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .._validate import check_array, check_int, check_nonnegative, check_positive
from ..errors import InvalidInputError
from ..model import SliderPusher
from ..pressure import BetaKind, beta_from_points

if TYPE_CHECKING:
    from ..planning.scenario import Scenario

__all__ = [
    "MujocoSettings",
    "MujocoSimulator",
    "RenderResult",
    "coulomb_beta",
    "grid_points",
    "render_gif",
    "unicycle_step",
]

PusherMode = Literal["joint", "mocap"]
Cone = Literal["elliptic", "pyramidal"]
Support = Literal["sprung", "rigid"]

#: Pusher speed [m/s] below which MuJoCo's slider follows the exact quasi-static motion of
#: its supports within 2% of the path length, for the default world and a 1 m slider
#: (``bench/mujoco_study.py``: 0.26-0.27 m/s on MuJoCo 4.0.1, 0.28-0.32 m/s on 4.2.0; the
#: lowest is kept); faster pushes are dynamic.
QUASI_STATIC_SPEED = 0.26
#: Distance [m] below which MuJoCo lists a pusher-slider contact; the pair's gap equals it, so
#: the contact pushes only in penetration (dist < margin - gap = 0). With a zero margin,
#: MuJoCo 4.2 lists no contact at an exactly touching pose.
TOUCH_MARGIN = 1e-6
_OBSTACLE_HEIGHT_FACTOR = 4.0  # obstacle prisms are this many slider heights tall


def _mujoco() -> Any:
    """Import mujoco, choosing the EGL offscreen backend where no display is set."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the MuJoCo simulator needs the 'mujoco' package: pip install 'flatpush[mujoco]'"
        ) from exc
    return mujoco


def grid_points(width: float, length: float, n: int | tuple[int, int]) -> NDArray[np.float64]:
    """Centres of an ``nx x ny`` grid of equal cells on the slider's bottom face.

    Parameters
    ----------
    width, length : float
        Slider width a and length b [m].
    n : int or (int, int)
        Points per side (``n x n``) or ``(nx, ny)`` along the width and the length.

    Returns
    -------
    ndarray, shape (nx * ny, 2)
        Body-frame points [m]; their mean is the centroid.

    Examples
    --------
    >>> grid_points(1.0, 1.0, 2).tolist()
    [[-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]]
    """
    a = check_positive("width", width)
    b = check_positive("length", length)
    nx, ny = (n, n) if not isinstance(n, tuple) else n
    nx = check_int("grid", nx, 1)
    ny = check_int("grid", ny, 1)
    xs = ((np.arange(nx) + 0.5) / nx - 0.5) * a
    ys = ((np.arange(ny) + 0.5) / ny - 0.5) * b
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


def _coulomb_ratio(q: NDArray[np.float64], w: NDArray[np.float64], omega: float) -> float:
    """Moment over force of the Coulomb support forces for the body twist ``(0, 1, omega)``."""
    ux = -omega * q[:, 1]
    uy = 1.0 + omega * q[:, 0]
    norm = np.hypot(ux, uy)
    moving = norm > 0.0  # a point exactly at the centre of rotation carries no definite force
    ux = np.where(moving, ux / np.where(moving, norm, 1.0), 0.0)
    uy = np.where(moving, uy / np.where(moving, norm, 1.0), 0.0)
    return float((w * (q[:, 0] * uy - q[:, 1] * ux)).sum() / (w * uy).sum())


def coulomb_beta(points: npt.ArrayLike, weights: npt.ArrayLike, c: npt.ArrayLike) -> NDArray[np.float64]:
    """The exact quasi-static geometric factor of Coulomb point supports, a function of c.

    A frictionless push along the body y-axis through body ``x = c`` on a support that is
    symmetric about both body axes, with point loads ``w_i`` and Coulomb friction, moves the
    slider along its body y-axis (by symmetry) with ``thetadot / ydot_body = c / beta(c)^2``:
    that is eq. (dk) with a beta that depends on c. It solves the equilibrium of the pushing
    force with the support forces ``-mu w_i u_i`` (``u_i`` the unit velocity of point i) by
    root finding; ``beta(0) = sqrt(sum w q_y^2 / sum w)`` (only the spread along the pushing
    direction resists the first rotation). The ellipsoidal limit surface of the paper
    replaces this by a constant, :func:`flatpush.pressure.beta_from_points` with
    ``kind='limit_surface'``.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Support points in the body frame [m], symmetric about both axes.
    weights : array_like, shape (n,)
        Their normal loads (any unit).
    c : array_like
        Contact offsets [m].

    Returns
    -------
    ndarray, shape of ``c``
        beta(c) [m].

    Examples
    --------
    >>> q = grid_points(1.0, 1.0, 9)
    >>> np.round(coulomb_beta(q, np.ones(len(q)), [0.0, 0.25, 0.5]), 3).tolist()
    [0.287, 0.351, 0.408]
    """
    from scipy.optimize import brentq

    q = check_array("points", points, last_dim=2)
    w = check_array("weights", weights)
    if w.shape != q.shape[:1] or np.any(w < 0) or not np.any(w > 0):
        raise InvalidInputError(f"weights: expected {q.shape[0]} non-negative loads, not all zero")
    cs = np.abs(check_array("c", c))
    beta0 = math.sqrt(float((w * q[:, 1] ** 2).sum() / w.sum()))
    out = np.empty(cs.shape)
    for idx, ci in np.ndenumerate(cs):
        if ci <= 1e-12 * (1.0 + beta0):
            out[idx] = beta0
            continue
        lo, hi = math.log(ci / (100.0 * beta0 * beta0 + 1e-300)), math.log(1e12)
        x = brentq(lambda s, ci=ci: _coulomb_ratio(q, w, math.exp(s)) - ci, lo, hi, xtol=1e-13, rtol=1e-13)
        out[idx] = math.sqrt(ci / math.exp(x))
    return out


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


@dataclass(frozen=True)
class MujocoSettings:
    """Physical and numerical settings of the MuJoCo slider-pusher model.

    Attributes
    ----------
    grid : int or (int, int)
        Support points per side (``n x n``) or ``(nx, ny)``; 7 gives beta within 0.5% of
        the uniform-pressure values (``bench/mujoco_study.py``).
    timestep : float
        Physics step [s]; :meth:`MujocoSimulator.step` splits each call into substeps no
        longer than this.
    floor_friction : float
        Coulomb coefficient mu between the support points and the floor.
    mass : float
        Slider mass [kg]; with gravity it sets the normal load, mass / grid points each.
    height : float or None
        Box height [m]; None for 2% of the smaller side. Small, so that the pushing force
        (applied at mid-height) tilts the load distribution by only ``mu h / 2`` of a lever.
    foot_radius : float or None
        Radius of the support spheres [m]; None for a quarter of the height.
    contact_timeconst : float or None
        solref time constant of every contact [s]; None for 4 timesteps (stiff, and still
        >= 2 timesteps as MuJoCo advises).
    impratio : float
        Ratio of frictional to normal constraint impedance (harder friction when > 1).
    noslip_iterations : int
        Iterations of MuJoCo's noslip post-solver, which removes the creep of soft friction
        (0: the support slides wherever it is pushed, so creep does not arise; the study
        shows 20 iterations change nothing).
    cone : {'elliptic', 'pyramidal'}
        Friction cone; elliptic is the isotropic Coulomb law.
    solver_iterations : int
        Newton solver iterations per step.
    tolerance : float
        Solver tolerance.
    pusher : {'joint', 'mocap'}
        How the kinematic pusher is realised (see the module docstring).
    pusher_mass : float
        Mass of the pusher body in ``'joint'`` mode [kg], large so contact barely moves it
        within a substep (its pose is overwritten every substep anyway).
    support : {'sprung', 'rigid'}
        ``'sprung'``: each support sphere sits on a light leg (a vertical slide joint with a
        preloaded spring) so that every point carries the same load, mass * g / points,
        whatever the micro-motion of the contacts; ``'rigid'``: the spheres are fixed to
        the box, which leaves the load sharing to MuJoCo's soft contacts (statically
        indeterminate; in practice far from uniform while sliding).
    leg_travel : float or None
        Spring compression at the design load [m] (``'sprung'``); None for a quarter of the
        height. Smaller is stiffer: the load shifts by ``k * travel`` per metre of tilt.
    foot_mass : float
        Mass of each leg [kg] (``'sprung'``).
    """

    grid: int | tuple[int, int] = 7
    timestep: float = 1e-3
    floor_friction: float = 0.5
    mass: float = 1.0
    height: float | None = None
    foot_radius: float | None = None
    contact_timeconst: float | None = None
    impratio: float = 10.0
    noslip_iterations: int = 0
    cone: Cone = "elliptic"
    solver_iterations: int = 100
    tolerance: float = 1e-8
    pusher: PusherMode = "joint"
    pusher_mass: float = 1000.0
    support: Support = "sprung"
    leg_travel: float | None = None
    foot_mass: float = 1e-3

    def __post_init__(self) -> None:
        g = self.grid
        if isinstance(g, tuple):
            if len(g) != 2:
                raise InvalidInputError(f"grid: expected an integer or a pair (nx, ny), got {g!r}")
            object.__setattr__(self, "grid", (check_int("grid", g[0], 1), check_int("grid", g[1], 1)))
        else:
            object.__setattr__(self, "grid", check_int("grid", g, 1))
        for name in (
            "timestep",
            "floor_friction",
            "mass",
            "impratio",
            "tolerance",
            "pusher_mass",
            "foot_mass",
        ):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        for name in ("height", "foot_radius", "contact_timeconst", "leg_travel"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        object.__setattr__(
            self, "noslip_iterations", check_int("noslip_iterations", self.noslip_iterations, 0)
        )
        object.__setattr__(
            self, "solver_iterations", check_int("solver_iterations", self.solver_iterations, 1)
        )
        if self.cone not in ("elliptic", "pyramidal"):
            raise InvalidInputError(f"cone: expected 'elliptic' or 'pyramidal', got {self.cone!r}")
        if self.pusher not in ("joint", "mocap"):
            raise InvalidInputError(f"pusher: expected 'joint' or 'mocap', got {self.pusher!r}")
        if self.support not in ("sprung", "rigid"):
            raise InvalidInputError(f"support: expected 'sprung' or 'rigid', got {self.support!r}")


def _fmt(values: Sequence[float] | NDArray[np.float64]) -> str:
    return " ".join(f"{float(v):.10g}" for v in values)


def _quat_z(theta: float) -> NDArray[np.float64]:
    return np.array([math.cos(0.5 * theta), 0.0, 0.0, math.sin(0.5 * theta)])


def _yaw(quat: NDArray[np.float64]) -> float:
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _convex_pieces(poly: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    from ..planning.obstacles import convex_pieces

    return convex_pieces(poly)


def build_xml(
    model: SliderPusher,
    obstacles: Sequence[NDArray[np.float64]],
    settings: MujocoSettings,
    extent: tuple[float, float, float, float],
) -> str:
    """The MJCF text of the slider-pusher world (see :class:`MujocoSimulator`)."""
    s = settings
    a, b, r = model.width, model.length, model.pusher_radius
    h = s.height if s.height is not None else 0.02 * min(a, b)
    rf = s.foot_radius if s.foot_radius is not None else 0.25 * h
    tc = s.contact_timeconst if s.contact_timeconst is not None else 4.0 * s.timestep
    solref = f"{tc:.6g} 1"
    solimp = "0.99 0.999 0.001 0.5 2"
    zc = rf + 0.5 * h  # height of the box centre above the floor at first touch
    pts = grid_points(a, b, s.grid)
    m = s.mass
    inertia = (m * (b * b + h * h) / 12.0, m * (a * a + h * h) / 12.0, m * (a * a + b * b) / 12.0)
    mu = s.floor_friction
    xmin, xmax, ymin, ymax = extent
    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    half = 0.5 * max(xmax - xmin, ymax - ymin) + 10.0 * max(a, b)  # rendering only: planes are infinite
    # bits: 2 = floor <-> feet; 4 = box/pusher <-> obstacles; box <-> pusher is an explicit pair
    foot = (
        f'type="sphere" size="{rf:.6g}" contype="2" conaffinity="0" condim="3" friction="{mu:.6g} 0 0" '
        'rgba="0.2 0.2 0.2 1"'
    )
    if s.support == "rigid":
        feet = "\n".join(
            f'      <geom name="foot{i}" pos="{_fmt([q[0], q[1], -0.5 * h])}" {foot}/>'
            for i, q in enumerate(pts)
        )
    else:
        travel = s.leg_travel if s.leg_travel is not None else 0.25 * h
        k_leg = m * 9.81 / (len(pts) * travel)
        c_leg = 2.0 * math.sqrt(k_leg * s.foot_mass)  # critically damped leg
        i_leg = 0.4 * s.foot_mass * rf * rf
        feet = "\n".join(
            f'      <body name="leg{i}" pos="{_fmt([q[0], q[1], -0.5 * h])}">\n'
            f'        <joint name="leg{i}" type="slide" axis="0 0 1" stiffness="{k_leg:.8g}" '
            f'springref="{-travel:.8g}" damping="{c_leg:.8g}"/>\n'
            f'        <inertial pos="0 0 0" mass="{s.foot_mass:.6g}" diaginertia="{_fmt([i_leg] * 3)}"/>\n'
            f'        <geom name="foot{i}" {foot}/>\n'
            "      </body>"
            for i, q in enumerate(pts)
        )
    obstacle_height = _OBSTACLE_HEIGHT_FACTOR * (h + rf)
    meshes: list[str] = []
    geoms: list[str] = []
    for i, poly in enumerate(obstacles):
        for j, piece in enumerate(_convex_pieces(np.asarray(poly, dtype=np.float64))):
            verts = np.vstack(
                [
                    np.column_stack([piece, np.zeros(len(piece))]),
                    np.column_stack([piece, np.full(len(piece), obstacle_height)]),
                ]
            )
            meshes.append(f'    <mesh name="obstacle{i}_{j}" vertex="{_fmt(verts.ravel())}"/>')
            geoms.append(
                f'    <geom name="obstacle{i}_{j}" type="mesh" mesh="obstacle{i}_{j}" contype="0" '
                f'conaffinity="4" condim="3" friction="{mu:.6g} 0 0" rgba="0.55 0.35 0.3 1"/>'
            )
    asset_meshes = "\n".join(meshes)
    obstacle_geoms = "\n".join(geoms)
    if s.pusher == "mocap":
        pusher_body = (
            f'    <body name="pusher" mocap="true" pos="0 {-(0.5 * b + r) - 1.0:.6g} {zc:.6g}">\n'
            f'      <geom name="pusher" type="cylinder" size="{r:.6g} {0.5 * h:.6g}" contype="4" '
            f'conaffinity="0" condim="1" rgba="0.2 0.4 0.9 1"/>\n'
            "    </body>"
        )
    else:
        ip = 0.5 * s.pusher_mass * r * r + 1e-6
        pusher_body = (
            f'    <body name="pusher" pos="0 0 {zc:.6g}">\n'
            '      <joint name="pusher_x" type="slide" axis="1 0 0" damping="0"/>\n'
            '      <joint name="pusher_y" type="slide" axis="0 1 0" damping="0"/>\n'
            '      <joint name="pusher_theta" type="hinge" axis="0 0 1" damping="0"/>\n'
            f'      <inertial pos="0 0 0" mass="{s.pusher_mass:.6g}" diaginertia="{ip:.6g} {ip:.6g} {ip:.6g}"/>\n'
            f'      <geom name="pusher" type="cylinder" size="{r:.6g} {0.5 * h:.6g}" contype="4" '
            f'conaffinity="0" condim="1" rgba="0.2 0.4 0.9 1"/>\n'
            "    </body>"
        )
    cone = s.cone
    return f"""<mujoco model="flatpush">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{s.timestep:.6g}" gravity="0 0 -9.81" cone="{cone}" impratio="{s.impratio:.6g}"
          solver="Newton" iterations="{s.solver_iterations}" tolerance="{s.tolerance:.3g}"
          noslip_iterations="{s.noslip_iterations}" integrator="Euler" jacobian="sparse">
    <flag warmstart="enable"/>
  </option>
  <default>
    <geom solref="{solref}" solimp="{solimp}" margin="0"/>
  </default>
  <visual>
    <global offwidth="960" offheight="720"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.85 0.9 1" rgb2="0.55 0.65 0.8"
             width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.8 0.8 0.8" rgb2="0.65 0.65 0.65"
             width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="{half:.6g} {half:.6g}" reflectance="0"/>
{asset_meshes}
  </asset>
  <worldbody>
    <light pos="{cx:.6g} {cy:.6g} {4.0 * half:.6g}" dir="0 0 -1" directional="true" diffuse="0.45 0.45 0.45"
           specular="0 0 0"/>
    <geom name="floor" type="plane" size="{half:.6g} {half:.6g} 0.1" pos="{cx:.6g} {cy:.6g} 0"
          material="grid" contype="0" conaffinity="2" condim="3" friction="{mu:.6g} 0 0"/>
{obstacle_geoms}
    <body name="slider" pos="0 0 {zc:.6g}">
      <freejoint name="slider"/>
      <inertial pos="0 0 0" mass="{m:.6g}" diaginertia="{_fmt(inertia)}"/>
      <geom name="slider" type="box" size="{0.5 * a:.6g} {0.5 * b:.6g} {0.5 * h:.6g}" contype="4"
            conaffinity="0" condim="3" friction="{mu:.6g} 0 0" rgba="0.95 0.65 0.2 1"/>
      <site name="face" pos="0 {-0.5 * b:.6g} 0" size="{0.2 * h:.6g}" rgba="0.8 0.1 0.1 1"/>
{feet}
    </body>
{pusher_body}
  </worldbody>
  <contact>
    <exclude body1="slider" body2="pusher"/>
    <pair geom1="slider" geom2="pusher" condim="1" solref="{solref}" solimp="{solimp}"
          margin="{TOUCH_MARGIN:.6g}" gap="{TOUCH_MARGIN:.6g}"/>
  </contact>
</mujoco>
"""


@dataclass(frozen=True)
class RenderResult:
    """What :func:`render_gif` wrote.

    Attributes
    ----------
    path : Path
        The file written.
    backend : {'mujoco', 'matplotlib'}
        ``'mujoco'``: frames rendered offscreen by ``mujoco.Renderer``; ``'matplotlib'``:
        no GL context could be made, so the simulated poses were drawn instead.
    frames : int
    message : str
        The GL error that caused a fallback, or a note on the backend used.
    """

    path: Path
    backend: Literal["mujoco", "matplotlib"]
    frames: int
    message: str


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
            model = source.model()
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
        self._slider_geom = self.mj_model.geom("slider").id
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
        pair = ((geom[:, 0] == self._slider_geom) & (geom[:, 1] == self._pusher_geom)) | (
            (geom[:, 0] == self._pusher_geom) & (geom[:, 1] == self._slider_geom)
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
        return grid_points(self.model.width, self.model.length, self.settings.grid)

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


# --------------------------------------------------------------------------------------
# rendering
# --------------------------------------------------------------------------------------


def render_gif(
    sim: MujocoSimulator,
    path: str | Path,
    *,
    fps: float = 20.0,
    speedup: float = 1.0,
    size: tuple[int, int] = (640, 480),
    backend: Literal["auto", "mujoco", "matplotlib"] = "auto",
    history: npt.ArrayLike | None = None,
) -> RenderResult:
    """Write a GIF of the run recorded by ``sim`` since its last reset (or of given poses).

    Frames are taken from :meth:`MujocoSimulator.history` (or ``history``) at ``fps`` frames
    per second of video, ``speedup`` seconds of simulation per second of video. With
    ``backend='auto'`` the MuJoCo scene is rendered offscreen (``mujoco.Renderer``, EGL
    where there is no display); if no GL context can be made, the poses are drawn with
    matplotlib.

    Parameters
    ----------
    sim : MujocoSimulator
        The world to draw (slider, pusher, obstacles) and, by default, the run.
    path : str or Path
        A ``.gif`` file.
    fps, speedup : float
        Frames per second of video; seconds of simulation per second of video.
    size : (int, int)
        Width and height [px] (at most 960 x 720 for MuJoCo's offscreen buffer).
    backend : {'auto', 'mujoco', 'matplotlib'}
        ``'mujoco'`` raises instead of falling back.
    history : array_like, shape (n, 7), optional
        Rows ``(t, x_s, y_s, theta_s, x_p, y_p, theta_p)`` to draw instead of the recorded
        run, e.g. an execution record of another simulator
        (``np.column_stack([run.t, run.slider, run.pusher])``).

    Returns
    -------
    RenderResult
        The path, the backend used and the number of frames.
    """
    out = Path(path)
    if out.suffix.lower() != ".gif":
        raise InvalidInputError(f"path: expected a .gif file, got {str(out)!r}")
    hist = sim.history() if history is None else check_array("history", history, last_dim=7)
    if hist.ndim != 2 or hist.shape[0] < 1 or np.any(np.diff(hist[:, 0]) < 0):
        raise InvalidInputError(
            "history: expected rows (t, x_s, y_s, theta_s, x_p, y_p, theta_p) with non-decreasing t "
            "(or a simulator with a recorded run: call reset and step first)"
        )
    fps = check_positive("fps", fps)
    speedup = check_positive("speedup", speedup)
    t = hist[:, 0]
    n_frames = max(2, math.floor((t[-1] - t[0]) / speedup * fps) + 1)
    times = np.linspace(t[0], t[-1], n_frames)
    idx = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
    frames_hist = hist[idx]
    if backend not in ("auto", "mujoco", "matplotlib"):
        raise InvalidInputError(f"backend: expected 'auto', 'mujoco' or 'matplotlib', got {backend!r}")
    note = ""
    if backend in ("auto", "mujoco"):
        try:
            images = _render_mujoco(sim, frames_hist, size)
        except Exception as exc:  # any GL failure: fall back
            if backend == "mujoco":
                raise
            note = f"offscreen MuJoCo rendering unavailable ({type(exc).__name__}: {exc}); drew the poses"
        else:
            _write_video(images, out, fps)
            return RenderResult(
                out, "mujoco", len(images), f"mujoco.Renderer, MUJOCO_GL={os.environ.get('MUJOCO_GL', '')}"
            )
    images = _render_matplotlib(sim, frames_hist, size)
    _write_video(images, out, fps)
    return RenderResult(out, "matplotlib", len(images), note or "matplotlib drawing of the simulated poses")


def _camera_for(sim: MujocoSimulator, hist: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    pts = np.vstack([hist[:, 1:3], hist[:, 4:6]])
    lo, hi = pts.min(0), pts.max(0)
    reach = max(sim.model.width, sim.model.length)
    centre = 0.5 * (lo + hi)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1])) + 3.0 * reach
    return np.array([centre[0], centre[1], 0.0]), span


def _render_mujoco(
    sim: MujocoSimulator, hist: NDArray[np.float64], size: tuple[int, int]
) -> list[NDArray[np.uint8]]:
    mj = sim._mj
    w, h = size
    m = sim.mj_model
    w = min(w, int(m.vis.global_.offwidth))
    h = min(h, int(m.vis.global_.offheight))
    data = mj.MjData(m)
    renderer = mj.Renderer(m, height=h, width=w)
    try:
        cam = mj.MjvCamera()
        lookat, span = _camera_for(sim, hist)
        cam.lookat[:] = lookat
        cam.distance = 0.6 * span / math.tan(math.radians(0.5 * float(m.vis.global_.fovy)))
        cam.elevation = -80.0
        cam.azimuth = 90.0
        images: list[NDArray[np.uint8]] = []
        for k, row in enumerate(hist):
            data.qpos[:] = sim._qpos_rest
            q = sim._sq
            data.qpos[q : q + 3] = (row[1], row[2], sim._z_rest)
            data.qpos[q + 3 : q + 7] = _quat_z(float(row[3]))
            pose = row[4:7]
            if sim.settings.pusher == "mocap":
                mid = int(m.body_mocapid[sim._pusher_body])
                data.mocap_pos[mid, :2] = pose[:2]
                data.mocap_pos[mid, 2] = sim._z_rest
                data.mocap_quat[mid] = _quat_z(float(pose[2]))
            else:
                data.qpos[sim._pq : sim._pq + 3] = pose
            mj.mj_forward(m, data)
            renderer.update_scene(data, camera=cam)
            _add_trail(mj, renderer.scene, hist[: k + 1, 1:3], sim._z_rest)
            images.append(np.array(renderer.render(), dtype=np.uint8))
    finally:
        renderer.close()
    return images


def _add_trail(mj: Any, scene: Any, xy: NDArray[np.float64], z: float) -> None:
    """Draw the slider's path so far as line segments into a scene."""
    step = max(1, len(xy) // 200)
    pts = xy[::step]
    for p0, p1 in itertools.pairwise(pts):
        if scene.ngeom >= scene.maxgeom or np.allclose(p0, p1):
            continue
        g = scene.geoms[scene.ngeom]
        mj.mjv_initGeom(
            g,
            mj.mjtGeom.mjGEOM_LINE,
            np.zeros(3),
            np.zeros(3),
            np.eye(3).ravel(),
            np.array([0.9, 0.4, 0.1, 1.0], dtype=np.float32),
        )
        mj.mjv_connector(
            g, mj.mjtGeom.mjGEOM_LINE, 3.0, np.array([p0[0], p0[1], z]), np.array([p1[0], p1[1], z])
        )
        scene.ngeom += 1


def _render_matplotlib(
    sim: MujocoSimulator, hist: NDArray[np.float64], size: tuple[int, int]
) -> list[NDArray[np.uint8]]:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Polygon

    from ..geometry import slider_outline

    mdl = sim.model
    lookat, span = _camera_for(sim, hist)
    dpi = 100
    images: list[NDArray[np.uint8]] = []
    for k, row in enumerate(hist):
        fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        for poly in sim.obstacles:
            ax.add_patch(Polygon(poly, closed=True, color="0.55"))
        ax.plot(hist[: k + 1, 1], hist[: k + 1, 2], color="tab:orange", lw=1)
        corners = slider_outline(row[1], row[2], row[3], mdl.width, mdl.length)
        ax.add_patch(Polygon(corners, closed=True, fc="tab:orange", ec="k", alpha=0.8))
        ax.add_patch(Circle((row[4], row[5]), max(mdl.pusher_radius, 0.01), fc="tab:blue", ec="k"))
        ax.set_xlim(lookat[0] - 0.5 * span, lookat[0] + 0.5 * span)
        ax.set_ylim(lookat[1] - 0.5 * span * size[1] / size[0], lookat[1] + 0.5 * span * size[1] / size[0])
        ax.set_aspect("equal")
        ax.set_title(f"MuJoCo run (poses drawn with matplotlib), t = {row[0]:.2f} s", fontsize=9)
        canvas.draw()
        images.append(np.asarray(canvas.buffer_rgba())[..., :3].copy())
    return images


def _write_video(images: list[NDArray[np.uint8]], path: Path, fps: float) -> None:
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() != ".gif":
        raise InvalidInputError(f"path: expected a .gif file, got {str(path)!r}")
    pil = [Image.fromarray(im) for im in images]
    pil[0].save(path, save_all=True, append_images=pil[1:], duration=max(20, round(1000.0 / fps)), loop=0)
