"""The MuJoCo world of a scenario: the slider on its supports, the pusher, the obstacles.

* **Slider**: a thin box (height 2% of its smaller side) on a free joint, touching the floor
  only through ``n x n`` small spheres at the centres of equal cells of its bottom face
  (default 7 x 7): a discrete, nearly uniform pressure. Its least-work and limit-surface
  factors (``beta_from_points`` with equal loads) are within 1% of the uniform-pressure
  beta_1 and beta_2 (``beta_1^2`` of a midpoint grid is ``(1 - 1/n^2)`` of the
  continuum's); a coarser grid is further off, a finer one costs more per step. Coulomb
  friction ``floor_friction`` with elliptic cones (condim 3; pyramidal cones are
  anisotropic and bias the turning).
* **Equal loads by construction**: each sphere sits on a light leg, a vertical slide joint
  with a preloaded spring (travel a quarter of the box height at the design load), so
  that each support carries ``mass * g / n^2`` on average. Rigidly attached spheres are
  statically indeterminate, and MuJoCo's soft contacts lift a sliding body (the
  elliptic-cone cost trades normal against tangential residual), so the box chatters on
  a few spheres at a time and the load sharing is far from uniform
  (``support='rigid'`` keeps that variant for comparison).
* **Pusher**: a kinematic vertical cylinder of radius r, frictionless against the box
  (an explicit contact pair with condim 1, listed from ``TOUCH_MARGIN`` apart,
  pushing only in penetration). By default (``pusher='joint'``) it is a heavy body on two
  slide joints and a hinge whose position and velocity are overwritten before each
  substep, so the contact solver sees its true velocity; ``pusher='mocap'`` uses a mocap
  body, which the solver treats as static.
* **Obstacles**: static prisms, one mesh per convex piece of each polygon.

Numerics: Newton solver with a sparse Jacobian (much faster than dense here), time step
1 ms, stiff contacts (solref time constant 4 steps, solimp 0.99-0.999), impratio 10. The
study in ``bench/mujoco_study.py`` shows the results converged in the time step, the
contact stiffness, the grid and the solver options.

``mujoco`` is imported lazily: ``import flatpush`` never needs it. MuJoCo fixes its GL
backend when it is first imported: flatpush chooses ``MUJOCO_GL=egl`` when no display is
set and nothing else chose first.

Headings follow the paper: the slider's and the pusher's body y-axes point along
``(-sin theta, cos theta)``; the slider is pushed on its face at body ``y = -b/2``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from .._validate import check_int, check_nonnegative, check_positive
from ..errors import InvalidInputError
from ..model import SliderPusher
from ..outline import convex_pieces

if TYPE_CHECKING:
    pass
from ..pressure import grid_points

__all__ = ["MujocoSettings", "support_points"]

PusherMode = Literal["joint", "mocap"]


Cone = Literal["elliptic", "pyramidal"]


Support = Literal["sprung", "rigid"]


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
    contact_friction : float
        Friction coefficient mu of the pusher-slider contact, >= 0: 0 keeps the contact
        frictionless (``condim="1"``); above, the pair has tangential friction (``condim="3"``,
        with the world's ``cone``).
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
    contact_friction: float = 0.0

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
        object.__setattr__(
            self, "contact_friction", check_nonnegative("contact_friction", self.contact_friction)
        )


def _fmt(values: Sequence[float] | NDArray[np.float64]) -> str:
    return " ".join(f"{float(v):.10g}" for v in values)


def _quat_z(theta: float) -> NDArray[np.float64]:
    return np.array([math.cos(0.5 * theta), 0.0, 0.0, math.sin(0.5 * theta)])


def _yaw(quat: NDArray[np.float64]) -> float:
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _is_box(model: SliderPusher) -> bool:
    """Whether the model's outline is its centred width x length rectangle."""
    a, b = 0.5 * model.width, 0.5 * model.length
    return model.vertices.shape == (4, 2) and bool(
        np.allclose(model.vertices, [[-a, -b], [a, -b], [a, b], [-a, b]], rtol=0.0, atol=1e-12 * max(a, b))
    )


def support_points(model: SliderPusher, grid: int | tuple[int, int]) -> NDArray[np.float64]:
    """The slider's supports in its body frame, shape (n, 2) [m].

    A rectangle's are the centres of ``grid x grid`` (or ``nx x ny``) equal cells. A
    polygon's are the centres of the cells of a grid over its bounding box that lie inside
    it, about as many, shifted so that their mean is the centre of mass: with legs of
    equal stiffness, each then carries an equal load.
    """
    if _is_box(model):
        return grid_points(model.width, model.length, grid)
    import shapely

    q = model.vertices
    poly = shapely.Polygon(q)
    side = math.sqrt(grid[0] * grid[1]) if isinstance(grid, tuple) else grid
    n = math.ceil(side * math.sqrt(model.width * model.length / poly.area))
    lo = q.min(axis=0)
    pts = lo + grid_points(model.width, model.length, n) + 0.5 * np.array([model.width, model.length])
    pts = pts[shapely.contains_xy(poly, pts[:, 0], pts[:, 1])]
    return pts - pts.mean(axis=0)


def _polygon_inertia(vertices: NDArray[np.float64], mass: float, h: float) -> tuple[float, float, float]:
    """Principal-axis moments ``(I_xx, I_yy, I_zz)`` of a uniform prism about its centre,
    from the second moments of area of its fan of triangles about the origin."""
    v, w = vertices, np.roll(vertices, -1, axis=0)
    cross = v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]
    area = 0.5 * float(np.sum(cross))
    sxx = float(np.sum(cross * (v[:, 0] ** 2 + v[:, 0] * w[:, 0] + w[:, 0] ** 2))) / 12.0
    syy = float(np.sum(cross * (v[:, 1] ** 2 + v[:, 1] * w[:, 1] + w[:, 1] ** 2))) / 12.0
    mx, my = mass * sxx / area, mass * syy / area
    return my + mass * h * h / 12.0, mx + mass * h * h / 12.0, mx + my


def build_xml(
    model: SliderPusher,
    obstacles: Sequence[NDArray[np.float64]],
    settings: MujocoSettings,
    extent: tuple[float, float, float, float],
) -> str:
    """The MJCF text of the slider-pusher world (see :class:`MujocoSimulator`).

    A non-convex slider is one geom per convex part (:attr:`SliderPusher.parts`): MuJoCo
    collides a mesh as its convex hull.
    """
    s = settings
    a, b = model.width, model.length
    h = s.height if s.height is not None else 0.02 * min(a, b)
    rf = s.foot_radius if s.foot_radius is not None else 0.25 * h
    tc = s.contact_timeconst if s.contact_timeconst is not None else 4.0 * s.timestep
    solref = f"{tc:.6g} 1"
    solimp = "0.99 0.999 0.001 0.5 2"
    zc = rf + 0.5 * h  # height of the box centre above the floor at first touch
    m, mu = s.mass, s.floor_friction
    inertia, slider_shapes, slider_meshes = _slider_xml(model, m, h)
    xmin, xmax, ymin, ymax = extent
    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    half = 0.5 * max(xmax - xmin, ymax - ymin) + 10.0 * max(a, b)  # rendering only: planes are infinite
    feet = _feet_xml(s, support_points(model, s.grid), h, rf)
    meshes, obstacle_geoms = _obstacles_xml(obstacles, _OBSTACLE_HEIGHT_FACTOR * (h + rf), mu)
    asset_meshes = "\n".join([*meshes, *slider_meshes])
    names = [slider_geom_name(i) for i in range(len(slider_shapes))]
    slider_geoms = "\n".join(
        f'      <geom name="{name}" {shape} contype="4"\n'
        f'            conaffinity="0" condim="3" friction="{mu:.6g} 0 0" rgba="0.95 0.65 0.2 1"/>'
        for name, shape in zip(names, slider_shapes, strict=True)
    )
    touch = 'condim="1"'
    if s.contact_friction > 0.0:  # sliding friction only: no torsional or rolling resistance
        touch = f'condim="3" friction="{s.contact_friction:.6g} {s.contact_friction:.6g} 0 0 0"'
    pairs = "\n".join(
        f'    <pair geom1="{name}" geom2="pusher" {touch} solref="{solref}" solimp="{solimp}"\n'
        f'          margin="{TOUCH_MARGIN:.6g}" gap="{TOUCH_MARGIN:.6g}"/>'
        for name in names
    )
    pusher_body = _pusher_xml(s, model.pusher_radius, b, h, zc)
    return f"""<mujoco model="flatpush">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{s.timestep:.6g}" gravity="0 0 -9.81" cone="{s.cone}" impratio="{s.impratio:.6g}"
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
{slider_geoms}
      <site name="face" pos="0 {-model.face_distance:.6g} 0" size="{0.2 * h:.6g}" rgba="0.8 0.1 0.1 1"/>
{feet}
    </body>
{pusher_body}
  </worldbody>
  <contact>
    <exclude body1="slider" body2="pusher"/>
{pairs}
  </contact>
</mujoco>
"""


def slider_geom_name(i: int) -> str:
    """The name of the slider's geom of convex part ``i``: ``slider``, then ``slider1``, ..."""
    return "slider" if i == 0 else f"slider{i}"


def _slider_xml(
    model: SliderPusher, mass: float, h: float
) -> tuple[tuple[float, float, float], list[str], list[str]]:
    """The slider's diagonal inertia [kg m^2], each geom's shape attributes, and the mesh
    assets (none for a box): a box, or a prism of height ``h`` [m] of the polygon or of
    each of its convex parts."""
    a, b = model.width, model.length
    if _is_box(model):
        inertia = (
            mass * (b * b + h * h) / 12.0,
            mass * (a * a + h * h) / 12.0,
            mass * (a * a + b * b) / 12.0,
        )
        return inertia, [f'type="box" size="{0.5 * a:.6g} {0.5 * b:.6g} {0.5 * h:.6g}"'], []
    parts = [model.vertices] if len(model.parts) == 1 else [np.array(p) for p in model.parts]
    shapes, meshes = [], []
    for i, q in enumerate(parts):  # each mesh in the body frame
        prism = np.vstack(
            [np.column_stack([q, np.full(len(q), -0.5 * h)]), np.column_stack([q, np.full(len(q), 0.5 * h)])]
        )
        name = slider_geom_name(i)
        meshes.append(f'    <mesh name="{name}" vertex="{_fmt(prism.ravel())}"/>')
        shapes.append(f'type="mesh" mesh="{name}"')
    return _polygon_inertia(model.vertices, mass, h), shapes, meshes


def _feet_xml(s: MujocoSettings, points: NDArray[np.float64], h: float, rf: float) -> str:
    """The slider's support spheres of radius ``rf`` [m] under its base at ``points``:
    fixed to it, or each on a sprung leg (``s.support``)."""
    # bits: 2 = floor <-> feet; 4 = box/pusher <-> obstacles; box <-> pusher is an explicit pair
    foot = (
        f'type="sphere" size="{rf:.6g}" contype="2" conaffinity="0" condim="3" '
        f'friction="{s.floor_friction:.6g} 0 0" rgba="0.2 0.2 0.2 1"'
    )
    if s.support == "rigid":
        return "\n".join(
            f'      <geom name="foot{i}" pos="{_fmt([q[0], q[1], -0.5 * h])}" {foot}/>'
            for i, q in enumerate(points)
        )
    travel = s.leg_travel if s.leg_travel is not None else 0.25 * h
    k_leg = s.mass * 9.81 / (len(points) * travel)
    c_leg = 2.0 * math.sqrt(k_leg * s.foot_mass)  # critically damped leg
    i_leg = 0.4 * s.foot_mass * rf * rf
    return "\n".join(
        f'      <body name="leg{i}" pos="{_fmt([q[0], q[1], -0.5 * h])}">\n'
        f'        <joint name="leg{i}" type="slide" axis="0 0 1" stiffness="{k_leg:.8g}" '
        f'springref="{-travel:.8g}" damping="{c_leg:.8g}"/>\n'
        f'        <inertial pos="0 0 0" mass="{s.foot_mass:.6g}" diaginertia="{_fmt([i_leg] * 3)}"/>\n'
        f'        <geom name="foot{i}" {foot}/>\n'
        "      </body>"
        for i, q in enumerate(points)
    )


def _obstacles_xml(
    obstacles: Sequence[NDArray[np.float64]], height: float, mu: float
) -> tuple[list[str], str]:
    """The obstacles' mesh assets and their geoms: a prism of ``height`` [m] for each
    convex piece of each obstacle."""
    meshes: list[str] = []
    geoms: list[str] = []
    for i, poly in enumerate(obstacles):
        for j, piece in enumerate(convex_pieces(np.asarray(poly, dtype=np.float64))):
            verts = np.vstack(
                [
                    np.column_stack([piece, np.zeros(len(piece))]),
                    np.column_stack([piece, np.full(len(piece), height)]),
                ]
            )
            meshes.append(f'    <mesh name="obstacle{i}_{j}" vertex="{_fmt(verts.ravel())}"/>')
            geoms.append(
                f'    <geom name="obstacle{i}_{j}" type="mesh" mesh="obstacle{i}_{j}" contype="0" '
                f'conaffinity="4" condim="3" friction="{mu:.6g} 0 0" rgba="0.55 0.35 0.3 1"/>'
            )
    return meshes, "\n".join(geoms)


def _pusher_xml(s: MujocoSettings, r: float, b: float, h: float, zc: float) -> str:
    """The pusher's body: a disk of radius ``r`` [m] at height ``zc`` [m], moved by mocap
    or driven through two slide joints and a hinge (``s.pusher``); it starts behind the
    slider of length ``b`` [m]."""
    geom = (
        f'      <geom name="pusher" type="cylinder" size="{r:.6g} {0.5 * h:.6g}" contype="4" '
        f'conaffinity="0" condim="1" rgba="0.2 0.4 0.9 1"/>\n'
    )
    if s.pusher == "mocap":
        return f'    <body name="pusher" mocap="true" pos="0 {-(0.5 * b + r) - 1.0:.6g} {zc:.6g}">\n{geom}    </body>'
    ip = 0.5 * s.pusher_mass * r * r + 1e-6
    return (
        f'    <body name="pusher" pos="0 0 {zc:.6g}">\n'
        '      <joint name="pusher_x" type="slide" axis="1 0 0" damping="0"/>\n'
        '      <joint name="pusher_y" type="slide" axis="0 1 0" damping="0"/>\n'
        '      <joint name="pusher_theta" type="hinge" axis="0 0 1" damping="0"/>\n'
        f'      <inertial pos="0 0 0" mass="{s.pusher_mass:.6g}" diaginertia="{ip:.6g} {ip:.6g} {ip:.6g}"/>\n'
        f"{geom}"
        "    </body>"
    )
