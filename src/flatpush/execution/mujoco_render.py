"""Rendering MuJoCo runs as GIFs: MuJoCo's offscreen renderer where a GL context can be
made, else the recorded poses drawn with matplotlib (and the result says which)."""

from __future__ import annotations

import itertools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .._validate import check_array, check_positive
from ..errors import InvalidInputError

if TYPE_CHECKING:
    pass
from .mujoco_sim import MujocoSimulator
from .mujoco_world import _quat_z

__all__ = ["RenderResult", "render_gif"]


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
        corners = mdl.outline_at(row[1], row[2], row[3])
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
