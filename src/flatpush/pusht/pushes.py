"""The slider's motion while one face is pushed at a fixed contact offset.

With the contact at offset ``c`` along face k, the model's flat map ``c = beta^2 kappa``
says the centre of the limit surface runs along a circle of curvature ``kappa = c / beta^2``
in the body direction ``-n_k``, its heading turning with it: ``theta(s) = theta_0 + kappa s``
after ``s`` of the centre's travel. The pusher's centre is the body point
``f_k + c e_k + r n_k``. Everything here is vectorised over contacts and travels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from ..polygon import Face

__all__ = ["Contacts", "arc_poses", "body_to_world", "pushed_by"]


@dataclass(frozen=True)
class Contacts:
    """Contacts on the slider's faces, each a face and an offset: arrays of shape (m, ...).

    Attributes
    ----------
    face : ndarray of int, shape (m,)
        The face's index in the outline.
    offset : ndarray, shape (m,)
        ``c`` [px] along the face from the foot of the perpendicular.
    point : ndarray, shape (m, 2)
        The contact point, relative to the centre in the body frame [px].
    normal : ndarray, shape (m, 2)
        The face's outward normal in the body frame.
    pusher : ndarray, shape (m, 2)
        The pusher's centre in contact, relative to the centre in the body frame [px].
    curvature : ndarray, shape (m,)
        ``kappa = c / beta^2`` [1/px] of the centre's path.
    """

    face: NDArray[np.int64]
    offset: NDArray[np.float64]
    point: NDArray[np.float64]
    normal: NDArray[np.float64]
    pusher: NDArray[np.float64]
    curvature: NDArray[np.float64]

    @classmethod
    def on_faces(
        cls, faces: list[Face], per_face: int, margin: float, radius: float, beta: float
    ) -> Contacts:
        """``per_face`` offsets spread over each face's contact range shrunk by ``margin``, and 0 where it lies inside."""
        rows: list[tuple[int, float, Face]] = []
        for f in faces:
            lo, hi = f.c_min + margin, f.c_max - margin
            if hi < lo:
                continue
            offsets = set(np.round(np.linspace(lo, hi, per_face), 9).tolist())
            if lo < 0.0 < hi:
                offsets.add(0.0)
            rows += [(f.index, c, f) for c in sorted(offsets)]
        c = np.array([r[1] for r in rows])
        point = np.array([r[2].contact_point(r[1]) for r in rows])
        normal = np.array([r[2].normal for r in rows])
        return cls(
            face=np.array([r[0] for r in rows], dtype=np.int64),
            offset=c,
            point=point,
            normal=normal,
            pusher=point + radius * normal,
            curvature=c / beta**2,
        )

    def __len__(self) -> int:
        return len(self.offset)

    def pusher_speed_ratio(self) -> NDArray[np.float64]:
        """The pusher's speed per unit of the centre's speed, shape (m,)."""
        d = -self.normal
        k = self.curvature[:, None]
        perp = np.stack([-self.pusher[:, 1], self.pusher[:, 0]], axis=-1)
        return np.asarray(np.hypot(*(d + k * perp).T))


def arc_poses(
    pose: NDArray[np.float64],
    normal: NDArray[np.float64],
    curvature: NDArray[np.float64],
    s: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Centre poses after pushing: shape ``s.shape + (3,)``.

    Parameters
    ----------
    pose : ndarray, shape (..., 3)
        The centre's pose ``(x, y, theta)`` before the push [px, px, rad], broadcast with ``s``.
    normal : ndarray, shape (..., 2)
        The pushed face's outward normal in the body frame.
    curvature : ndarray, shape (...)
        ``kappa`` [1/px].
    s : ndarray, shape (...)
        The centre's travel [px].
    """
    q = np.asarray(pose, dtype=np.float64)
    n = np.asarray(normal, dtype=np.float64)
    half = 0.5 * curvature * s
    heading = q[..., 2] + np.arctan2(-n[..., 1], -n[..., 0]) + half
    chord = s * np.sinc(half / np.pi)
    return np.stack(
        [q[..., 0] + chord * np.cos(heading), q[..., 1] + chord * np.sin(heading), q[..., 2] + 2.0 * half],
        axis=-1,
    )


def body_to_world(pose: NDArray[np.float64], body: NDArray[np.float64]) -> NDArray[np.float64]:
    """World points of body points relative to the centre: pose (..., 3), body (..., 2) -> (..., 2)."""
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    x = pose[..., 0] + c * body[..., 0] - s * body[..., 1]
    y = pose[..., 1] + s * body[..., 0] + c * body[..., 1]
    return np.stack([x, y], axis=-1)


def _nearest_on_outline(
    vertices: NDArray[np.float64], point: NDArray[np.float64]
) -> tuple[float, NDArray[np.float64]]:
    """The distance from ``point`` to a closed polygon's boundary, and the nearest point."""
    a = vertices
    b = np.roll(vertices, -1, axis=0)
    seg = b - a
    t = np.clip(np.einsum("ij,ij->i", point - a, seg) / np.einsum("ij,ij->i", seg, seg), 0.0, 1.0)
    near = a + t[:, None] * seg
    d = np.hypot(*(point - near).T)
    i = int(np.argmin(d))
    return float(d[i]), near[i]


def pushed_by(
    pose: NDArray[np.float64],
    vertices: NDArray[np.float64],
    disk: NDArray[np.float64],
    radius: float,
    beta: float,
) -> NDArray[np.float64]:
    """The slider's pose after a disk moves through ``disk``'s points, in the quasi-static model.

    Wherever the disk overlaps the outline, the slider moves as the model says a
    frictionless point contact moves it: the force lies along the contact normal, from the
    nearest point of the outline to the disk's centre, and the slider turns about the
    limit surface's centre until the overlap is gone. This is the model itself run on a
    given pusher motion, to compare with a simulator (the tests and the benchmark use it).

    Parameters
    ----------
    pose : ndarray, shape (3,)
        The centre's pose before [px, px, rad].
    vertices : ndarray, shape (n, 2)
        The outline relative to the centre, in the body frame [px].
    disk : ndarray, shape (k, 2)
        The disk's centre in the world at successive instants [px]; small steps.
    radius, beta : float
        The disk's radius and the limit surface's beta [px].
    """
    q = np.asarray(pose, dtype=np.float64).copy()
    outline = shapely.Polygon(vertices)
    shapely.prepare(outline)
    for point in np.asarray(disk, dtype=np.float64):
        c, s = np.cos(q[2]), np.sin(q[2])
        rel = point - q[:2]
        body = np.array([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]])
        distance, near = _nearest_on_outline(vertices, body)
        inside = bool(shapely.contains_xy(outline, body[0], body[1]))
        depth = radius + distance if inside else radius - distance
        if depth <= 0.0:
            continue
        normal = (near - body) if inside else (body - near)
        normal = normal / max(float(np.hypot(*normal)), 1e-12)
        moment = near[0] * -normal[1] - near[1] * -normal[0]
        travel = depth / (1.0 + (moment / beta) ** 2)
        q = arc_poses(q, normal, np.array(moment / beta**2), np.array(travel))
    return q
