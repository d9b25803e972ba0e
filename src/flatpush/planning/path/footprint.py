"""The footprint of slider and pusher along a flat path, for any backend.

At a path point with derivatives ``zeta, zeta', zeta''`` the slider's heading follows from
the tangent (``cos theta = y'/|zeta'|``, ``sin theta = -x'/|zeta'|``), the contact offset
from the curvature (``c = beta^2 kappa``), and with them the slider's corners and the
pusher's centre ``p_s + R(theta) (c, -alpha)``. :func:`footprint_expressions` writes this
once for numpy arrays and CasADi symbols: the sequential convex programs evaluate it, with
its derivatives, as a compiled CasADi Function (:mod:`flatpush.planning.path.rows`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...model import SliderPusher

__all__ = ["Footprint", "body_corners", "body_parts", "footprint_expressions"]


def body_parts(model: SliderPusher) -> list[NDArray[np.float64]]:
    """The convex bodies that stand for the slider in the collision rows, in its frame [m],
    each of shape (m_i, 2): the bounding box of a convex outline
    (:attr:`flatpush.model.SliderPusher.box_corners`), and each convex part of a non-convex
    one (:attr:`~flatpush.model.SliderPusher.parts`), whose bounding box would cover the
    gaps between its arms."""
    if len(model.parts) == 1:
        return [model.box_corners]
    return [np.array(p, dtype=np.float64) for p in model.parts]


def body_corners(model: SliderPusher) -> NDArray[np.float64]:
    """The corners of every part of :func:`body_parts`, in order, shape (K, 2) [m]."""
    return np.vstack(body_parts(model))


@dataclass(frozen=True, eq=False)
class Footprint:
    """Slider corners, pusher centre, contact offset and squared speed at path points.

    Attributes
    ----------
    corners_x, corners_y : list of K
        The corners' coordinates [m], in the order of :func:`body_corners`.
    pusher_x, pusher_y
        The pusher's centre [m].
    c
        The contact offset ``beta^2 kappa`` [m].
    speed2
        ``|zeta'|^2`` [m^2 per unit tau^2].
    """

    corners_x: list[Any]
    corners_y: list[Any]
    pusher_x: Any
    pusher_y: Any
    c: Any
    speed2: Any


def footprint_expressions(derivs: Any, beta: Any, alpha: Any, corners: Any, ops: Any = np) -> Footprint:
    """The footprint from ``[(x, y), (x', y'), (x'', y'')]``, each component of any backend.

    Parameters
    ----------
    derivs : sequence of 3 pairs
        zeta and its first two derivatives (components: arrays, CasADi symbols or duals).
    beta, alpha : float or symbol
        The model's :attr:`~flatpush.model.SliderPusher.beta` and
        :attr:`~flatpush.model.SliderPusher.alpha` [m].
    corners : sequence of K pairs
        The corners in the body frame [m] (:func:`body_corners`), numbers or symbols.
    ops : module
        Provides ``sqrt`` (numpy, casadi or :data:`flatpush._forward.ops`).

    Returns
    -------
    Footprint
    """
    (x, y), (x1, y1), (x2, y2) = derivs[:3]
    speed2 = x1 * x1 + y1 * y1
    s = ops.sqrt(speed2)
    cos_t, sin_t = y1 / s, -x1 / s
    c = beta * beta * (x1 * y2 - x2 * y1) / (speed2 * s)
    corners_x = [x + cos_t * qx - sin_t * qy for qx, qy in corners]
    corners_y = [y + sin_t * qx + cos_t * qy for qx, qy in corners]
    pusher_x = x + cos_t * c + sin_t * alpha
    pusher_y = y + sin_t * c - cos_t * alpha
    return Footprint(corners_x, corners_y, pusher_x, pusher_y, c, speed2)
