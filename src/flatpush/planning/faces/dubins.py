"""Shortest paths of bounded curvature between two oriented points (Dubins 1957).

The face search of :mod:`flatpush.planning.faces.search` ranks its candidates by the time of
their pushes, estimated from the shortest forward path of a car with the slider's least
turning radius: the best of the six words LSL, RSR, LSR, RSL, RLR and LRL, with the
closed forms of Shkel and Lumelsky (2001). Vectorised over arrays of poses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

__all__ = ["DubinsLength", "dubins_length"]


def _mod2pi(a: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.mod(a, 2.0 * np.pi)


@dataclass(frozen=True)
class DubinsLength:
    """The shortest Dubins path's length and how much of it turns.

    Attributes
    ----------
    length : ndarray
        [m].
    turning : ndarray
        The total angle turned along the arcs [rad].
    """

    length: NDArray[np.float64]
    turning: NDArray[np.float64]


def dubins_length(start: npt.ArrayLike, goal: npt.ArrayLike, radius: float) -> DubinsLength:
    """The shortest path of curvature at most ``1/radius`` from ``start`` to ``goal``.

    Parameters
    ----------
    start, goal : array_like, shape (..., 3)
        ``(x, y, phi)``: positions [m] and directions of motion [rad], measured from the
        x-axis.
    radius : float
        The least turning radius [m], > 0.

    Returns
    -------
    DubinsLength

    Examples
    --------
    >>> d = dubins_length([0, 0, 0], [3, 0, 0], 1.0)
    >>> float(d.length), float(d.turning)
    (3.0, 0.0)
    >>> round(float(dubins_length([0, 0, 0], [0, 2, np.pi], 1.0).length), 6)  # a half turn
    3.141593
    """
    a = np.asarray(start, dtype=np.float64)
    b = np.asarray(goal, dtype=np.float64)
    a, b = np.broadcast_arrays(a, b)
    dx, dy = (b[..., 0] - a[..., 0]) / radius, (b[..., 1] - a[..., 1]) / radius
    d = np.hypot(dx, dy)
    th = np.arctan2(dy, dx)
    al, be = _mod2pi(a[..., 2] - th), _mod2pi(b[..., 2] - th)
    sa, ca, sb, cb = np.sin(al), np.cos(al), np.sin(be), np.cos(be)
    cab = np.cos(al - be)
    inf = np.full(d.shape, np.inf)
    lengths, turns = [], []
    with np.errstate(invalid="ignore"):
        # LSL
        tmp = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
        ang = np.arctan2(cb - ca, d + sa - sb)
        t, p, q = _mod2pi(-al + ang), np.sqrt(tmp), _mod2pi(be - ang)
        lengths.append(np.where(tmp >= 0, t + p + q, inf))
        turns.append(t + q)
        # RSR
        tmp = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
        ang = np.arctan2(ca - cb, d - sa + sb)
        t, p, q = _mod2pi(al - ang), np.sqrt(tmp), _mod2pi(-be + ang)
        lengths.append(np.where(tmp >= 0, t + p + q, inf))
        turns.append(t + q)
        # LSR
        tmp = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
        p = np.sqrt(tmp)
        ang = np.arctan2(-ca - cb, d + sa + sb) - np.arctan2(-2.0, p)
        t, q = _mod2pi(-al + ang), _mod2pi(-be + ang)
        lengths.append(np.where(tmp >= 0, t + p + q, inf))
        turns.append(t + q)
        # RSL
        tmp = d * d - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)
        p = np.sqrt(tmp)
        ang = np.arctan2(ca + cb, d - sa - sb) - np.arctan2(2.0, p)
        t, q = _mod2pi(al - ang), _mod2pi(be - ang)
        lengths.append(np.where(tmp >= 0, t + p + q, inf))
        turns.append(t + q)
        # RLR
        tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
        p = _mod2pi(2.0 * np.pi - np.arccos(tmp))
        t = _mod2pi(al - np.arctan2(ca - cb, d - sa + sb) + 0.5 * p)
        q = _mod2pi(al - be - t + p)
        lengths.append(np.where(np.abs(tmp) <= 1, t + p + q, inf))
        turns.append(t + p + q)
        # LRL
        tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
        p = _mod2pi(2.0 * np.pi - np.arccos(tmp))
        t = _mod2pi(-al - np.arctan2(ca - cb, d + sa - sb) + 0.5 * p)
        q = _mod2pi(be - al - t + p)
        lengths.append(np.where(np.abs(tmp) <= 1, t + p + q, inf))
        turns.append(t + p + q)
    stack = np.stack(lengths)
    best = np.argmin(stack, axis=0)
    pick = np.take_along_axis(stack, best[None], axis=0)[0]
    turn = np.take_along_axis(np.stack(turns), best[None], axis=0)[0]
    return DubinsLength(pick * radius, turn)
