"""How closely sampled rows reproduce their own motion under eq. (dk).

A trajectory written to ``trajectory.csv`` is a table of states and inputs. A controller,
or anyone checking the plan, reads the inputs between rows as linearly interpolated. The
rows *replay* their motion when integrating eq. (dk) from each row's state to the next
row's time, under the contact inputs ``(v_t, v_n)`` interpolated linearly between the two
rows, lands on the next row's state. :func:`replay_error` measures the largest miss over
all consecutive rows; :data:`POSITION_TOLERANCE` and :data:`HEADING_TOLERANCE` bound it.

The miss shrinks with the square of the row spacing where the contact inputs have a kink
(a bang-bang turn rate) and faster where they are smooth, so rows fine enough for the
tolerances always exist; :func:`rows_for` picks their number.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._rk4 import rk4
from .model import SliderPusher, dk_rates

__all__ = [
    "HEADING_TOLERANCE",
    "MAX_ROWS",
    "MIN_ROWS",
    "POSITION_TOLERANCE",
    "ReplayError",
    "replay_error",
    "rows_for",
]

#: Largest position miss of one row's replay, as a share of the slider's size (the larger
#: extent of its outline).
POSITION_TOLERANCE = 1e-4
#: Largest heading miss of one row's replay [rad].
HEADING_TOLERANCE = 1e-3
#: The fewest rows of a planned push's table.
MIN_ROWS = 1001
#: The most rows :func:`rows_for` chooses for one push.
MAX_ROWS = 400_001

#: Runge-Kutta steps of the replay between two rows: far finer than the miss it measures.
_SUBSTEPS = 4


@dataclass(frozen=True)
class ReplayError:
    """The largest miss of a table's rows replayed one to the next under eq. (dk).

    Attributes
    ----------
    position : float
        Largest position miss [m].
    heading : float
        Largest heading miss [rad].
    position_tolerance : float
        :data:`POSITION_TOLERANCE` times the slider's size [m].
    heading_tolerance : float
        :data:`HEADING_TOLERANCE` [rad].
    rows : int
        Rows replayed.
    t_worst : float
        Time of the row whose replay misses most, relative to the tolerances [s].
    """

    position: float
    heading: float
    position_tolerance: float
    heading_tolerance: float
    rows: int
    t_worst: float

    @property
    def ratio(self) -> float:
        """The larger of the two misses over its tolerance: at most 1 where both hold."""
        return max(self.position / self.position_tolerance, self.heading / self.heading_tolerance)

    @property
    def ok(self) -> bool:
        """Whether both misses are within their tolerances."""
        return self.ratio <= 1.0

    def to_dict(self) -> dict[str, Any]:
        """The entry of ``plan.json``."""
        return {
            "rows": self.rows,
            "position_error": self.position,
            "heading_error": self.heading,
            "position_tolerance": self.position_tolerance,
            "heading_tolerance": self.heading_tolerance,
            "t_worst": self.t_worst,
            "ok": self.ok,
        }

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> ReplayError:
        """The replay error of a :meth:`to_dict` entry."""
        return cls(
            float(doc["position_error"]),
            float(doc["heading_error"]),
            float(doc["position_tolerance"]),
            float(doc["heading_tolerance"]),
            int(doc["rows"]),
            float(doc["t_worst"]),
        )


def slider_size(model: SliderPusher) -> float:
    """The slider's size that scales the position tolerance: its outline's larger extent [m]."""
    return max(model.width, model.length)


def replay_error(
    model: SliderPusher,
    t: NDArray[np.float64],
    states: NDArray[np.float64],
    inputs: NDArray[np.float64],
    t_offset: float = 0.0,
) -> ReplayError:
    """Replay each row to the next under eq. (dk) and measure the largest miss.

    Parameters
    ----------
    model : SliderPusher
        The push's model (its face frame for a polygon's face).
    t : ndarray, shape (n,)
        Row times [s], increasing.
    states : ndarray, shape (n, >= 4)
        ``x_s, y_s, theta_s, c, ...`` per row [m, m, rad, m].
    inputs : ndarray, shape (n, >= 2)
        ``v_t, v_n, ...`` per row [m/s].
    t_offset : float
        Added to the reported time of the worst row [s] (a push's start in a longer plan).

    Returns
    -------
    ReplayError

    Examples
    --------
    A straight push at constant speed replays exactly:

    >>> m = SliderPusher(1.0, 1.0, 0.2)
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> x = np.column_stack([0 * t, 0.5 * t, 0 * t, 0 * t])
    >>> u = np.column_stack([0 * t, 0.5 + 0 * t])
    >>> err = replay_error(m, t, x, u)
    >>> err.ok, err.position < 1e-15
    (True, True)
    """
    t = np.asarray(t, dtype=np.float64)
    x0 = np.asarray(states, dtype=np.float64)[:-1, :4]
    target = np.asarray(states, dtype=np.float64)[1:, :4]
    u = np.asarray(inputs, dtype=np.float64)[:, :2]
    h = np.diff(t)
    u0, du = u[:-1], np.diff(u, axis=0)
    beta, alpha = model.beta, model.alpha

    def rates(x: NDArray[np.float64], s: NDArray[np.float64]) -> NDArray[np.float64]:
        """Eq. (dk) at fraction ``s`` of each row's interval."""
        v = u0 + du * s[:, None]
        return np.column_stack(dk_rates(x[:, 2], x[:, 3], v[:, 0], v[:, 1], beta, alpha))

    x = rk4(rates, x0, h, _SUBSTEPS)
    miss_xy = np.hypot(x[:, 0] - target[:, 0], x[:, 1] - target[:, 1])
    miss_theta = np.abs(x[:, 2] - target[:, 2])
    tol_xy = POSITION_TOLERANCE * slider_size(model)
    if miss_xy.size == 0:
        return ReplayError(0.0, 0.0, tol_xy, HEADING_TOLERANCE, int(t.size), t_offset)
    worst = int(np.argmax(np.maximum(miss_xy / tol_xy, miss_theta / HEADING_TOLERANCE)))
    return ReplayError(
        float(miss_xy.max()),
        float(miss_theta.max()),
        tol_xy,
        HEADING_TOLERANCE,
        int(t.size),
        float(t[worst]) + t_offset,
    )


def rows_for(error: ReplayError, rows: int) -> int:
    """The rows over the same duration that bring ``error``, measured on ``rows`` rows,
    within its tolerances, assuming it shrinks with the square of the row spacing (its
    slowest rate), with a tenth to spare; at most :data:`MAX_ROWS`."""
    if error.ok:
        return rows
    grow = min(max(1.1 * math.sqrt(error.ratio), 1.5), 16.0)
    return min(MAX_ROWS, math.ceil((rows - 1) * grow) + 1)
