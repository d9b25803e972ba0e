"""Slider geometry: closed-form geometric factors, quadrature on the rectangle, outlines.

Conventions: the slider is a rectangle of ``width`` a (along its body x-axis, the face the
pusher slides along) and ``length`` b (along its body y-axis, the direction it is pushed).
The body frame has its origin at the centroid; a world point is ``R(theta) q + (x_s, y_s)``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ._validate import check_int, check_positive

__all__ = [
    "beta_limit_surface",
    "beta_uniform",
    "body_points_at",
    "distances_to_polyline",
    "rectangle_quadrature",
    "rotation_matrix",
    "slider_outline",
]


def beta_uniform(width: float, length: float) -> float:
    """Geometric factor beta_1 of the least-work model under uniform pressure.

    ``beta_1 = sqrt((a^2 + b^2) / 12)``, the radius of gyration of the rectangle.

    Parameters
    ----------
    width, length : float
        Side lengths a and b of the slider [m].

    Returns
    -------
    float
        beta_1 [m].

    Examples
    --------
    >>> round(beta_uniform(1.0, 1.0), 6)
    0.408248
    """
    a = check_positive("width", width)
    b = check_positive("length", length)
    return float(np.sqrt((a * a + b * b) / 12.0))


def beta_limit_surface(width: float, length: float) -> float:
    """Geometric factor beta_2 of the limit-surface model under uniform pressure.

    The mean distance of the rectangle's points to its centroid, in closed form
    ``D/6 + a^2/(12 b) asinh(b/a) + b^2/(12 a) asinh(a/b)`` with ``D = sqrt(a^2 + b^2)``.

    Parameters
    ----------
    width, length : float
        Side lengths a and b of the slider [m].

    Returns
    -------
    float
        beta_2 [m].

    Examples
    --------
    >>> round(beta_limit_surface(1.0, 2.0), 7)
    0.5932334
    """
    a = check_positive("width", width)
    b = check_positive("length", length)
    d = np.hypot(a, b)
    return float(d / 6.0 + a * a / (12.0 * b) * np.arcsinh(b / a) + b * b / (12.0 * a) * np.arcsinh(a / b))


@lru_cache(maxsize=8)
def _gauss_legendre(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


def rectangle_quadrature(
    width: float, length: float, n: int = 96
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Quadrature nodes and weights on the rectangle centred at the origin.

    Tensor Gauss-Legendre with ``n`` nodes per axis on each of the four quadrants, so that
    integrands with a kink at the centroid (such as ``||q||``) still converge fast.

    Parameters
    ----------
    width, length : float
        Side lengths a and b [m].
    n : int
        Nodes per axis and quadrant.

    Returns
    -------
    points : ndarray, shape (4 n^2, 2)
        Body-frame coordinates q [m].
    weights : ndarray, shape (4 n^2,)
        Area weights [m^2]; they sum to a b.
    """
    a = check_positive("width", width)
    b = check_positive("length", length)
    n = check_int("n", n, 2)
    x, w = _gauss_legendre(n)
    # nodes on [0, 1]
    u = 0.5 * (x + 1.0)
    wu = 0.5 * w
    qx = np.concatenate([-0.5 * a * u[::-1], 0.5 * a * u])
    wx = np.concatenate([0.5 * a * wu[::-1], 0.5 * a * wu])
    qy = np.concatenate([-0.5 * b * u[::-1], 0.5 * b * u])
    wy = np.concatenate([0.5 * b * wu[::-1], 0.5 * b * wu])
    gx, gy = np.meshgrid(qx, qy, indexing="ij")
    weights = np.outer(wx, wy).ravel()
    return np.column_stack([gx.ravel(), gy.ravel()]), weights


def rotation_matrix(theta: npt.ArrayLike) -> NDArray[np.float64]:
    """Planar rotation matrices, shape ``theta.shape + (2, 2)``."""
    th = np.asarray(theta, dtype=np.float64)
    c, s = np.cos(th), np.sin(th)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def body_points_at(
    x_s: npt.ArrayLike, y_s: npt.ArrayLike, theta_s: npt.ArrayLike, body: npt.ArrayLike
) -> NDArray[np.float64]:
    """World coordinates ``R(theta_s) q + (x_s, y_s)`` of body-frame points at slider poses.

    Parameters
    ----------
    x_s, y_s, theta_s : array_like, shape (...)
        Slider poses [m, m, rad].
    body : array_like, shape (k, 2)
        Points in the body frame [m].

    Returns
    -------
    ndarray, shape (..., k, 2)
    """
    rot = rotation_matrix(theta_s)
    centre = np.stack(np.broadcast_arrays(np.asarray(x_s, float), np.asarray(y_s, float)), -1)
    return np.einsum("...ij,kj->...ki", rot, np.asarray(body, dtype=np.float64)) + centre[..., None, :]


def slider_outline(
    x_s: npt.ArrayLike, y_s: npt.ArrayLike, theta_s: npt.ArrayLike, width: float, length: float
) -> NDArray[np.float64]:
    """World coordinates of the slider's four corners.

    Parameters
    ----------
    x_s, y_s, theta_s : array_like, shape (...)
        Slider poses [m, m, rad].
    width, length : float
        Side lengths a and b [m].

    Returns
    -------
    ndarray, shape (..., 4, 2)
        Corners in counter-clockwise order, starting at the bottom-left (body frame).
    """
    a, b = 0.5 * width, 0.5 * length
    return body_points_at(x_s, y_s, theta_s, [[-a, -b], [a, -b], [a, b], [-a, b]])


def distances_to_polyline(polyline: npt.ArrayLike, points: npt.ArrayLike) -> NDArray[np.float64]:
    """Distance of each point to a polyline [m].

    Parameters
    ----------
    polyline : array_like, shape (m, 2)
        Its vertices in order, m >= 1.
    points : array_like, shape (n, 2)

    Returns
    -------
    ndarray, shape (n,)

    Examples
    --------
    >>> distances_to_polyline([[0.0, 0.0], [1.0, 0.0]], [[0.5, 2.0], [3.0, 0.0]]).tolist()
    [2.0, 2.0]
    """
    xy = np.asarray(polyline, dtype=np.float64).reshape(-1, 2)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if xy.shape[0] == 1:
        xy = np.vstack([xy, xy])
    a, d = xy[:-1], np.diff(xy, axis=0)
    len2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    out = np.empty(p.shape[0])
    for start in range(0, p.shape[0], 256):  # chunks bound the (chunk, segments) arrays
        q = p[start : start + 256]
        rel = q[:, None, :] - a[None, :, :]
        w = np.clip(np.einsum("ijk,jk->ij", rel, d) / len2, 0.0, 1.0)
        gap = rel - w[..., None] * d[None, :, :]
        out[start : start + 256] = np.sqrt(np.min(np.einsum("ijk,ijk->ij", gap, gap), axis=1))
    return out
