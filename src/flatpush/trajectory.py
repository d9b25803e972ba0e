"""Sampled trajectories of slider and pusher: the common output of every step."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ._validate import check_array, check_int
from .errors import InvalidInputError
from .flatness import INPUT_NAMES, STATE_NAMES, states_inputs_along_path
from .model import SliderPusher
from .paths import FlatPath
from .timing import TimeLaw

__all__ = ["CSV_COLUMNS", "Trajectory", "trajectory_from_path"]

CSV_COLUMNS = ("t", *STATE_NAMES, *INPUT_NAMES, "face")
"""The columns of ``trajectory.csv``: time, states, inputs and the face in contact."""

#: The face column's value during a transit, when the pusher touches no face.
TRANSIT_FACE = -1


@dataclass(frozen=True, eq=False)
class Trajectory:
    """States and inputs of slider and pusher sampled at times ``t``.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Times [s], increasing.
    states : ndarray, shape (n, 7)
        ``x_s, y_s, theta_s, c, x_p, y_p, theta_p`` [m, m, rad, m, m, m, rad]; angles are
        unwrapped along the trajectory.
    inputs : ndarray, shape (n, 4)
        ``v_t, v_n, v_p, omega_p`` [m/s, m/s, m/s, rad/s].
    tau : ndarray, shape (n,), optional
        Path coordinate of each sample, when made from a path.
    face : ndarray of int, shape (n,), optional
        The pushed face's index at each sample, :data:`TRANSIT_FACE` (-1) during a
        transit (where ``c`` is NaN and ``v_t = v_n = 0``); None for face 0 throughout.
    """

    t: NDArray[np.float64]
    states: NDArray[np.float64]
    inputs: NDArray[np.float64]
    tau: NDArray[np.float64] | None = None
    face: NDArray[np.int64] | None = None

    def __post_init__(self) -> None:
        t = check_array("t", self.t)
        n = t.shape[0] if t.ndim == 1 else -1
        if n < 1 or np.any(np.diff(t) < 0):
            raise InvalidInputError("t: expected a non-empty 1-D array of non-decreasing times")
        if np.shape(self.states) != (n, 7) or np.shape(self.inputs) != (n, 4):
            raise InvalidInputError(
                f"states, inputs: expected shapes ({n}, 7) and ({n}, 4), got "
                f"{np.shape(self.states)} and {np.shape(self.inputs)}"
            )
        if self.face is not None and np.shape(self.face) != (n,):
            raise InvalidInputError(f"face: expected shape ({n},), got {np.shape(self.face)}")

    @property
    def faces(self) -> NDArray[np.int64]:
        """The pushed face at each sample, shape (n,): -1 during a transit."""
        if self.face is None:
            return np.zeros(self.t.shape, dtype=np.int64)
        return np.asarray(self.face, dtype=np.int64)

    @property
    def T(self) -> float:
        """Duration [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def x_s(self) -> NDArray[np.float64]:
        """Slider position x [m], shape (n,)."""
        return self.states[:, 0]

    @property
    def y_s(self) -> NDArray[np.float64]:
        """Slider position y [m], shape (n,)."""
        return self.states[:, 1]

    @property
    def theta_s(self) -> NDArray[np.float64]:
        """Slider heading (unwrapped) [rad], shape (n,)."""
        return self.states[:, 2]

    @property
    def c(self) -> NDArray[np.float64]:
        """Contact offset along the pushed face [m], shape (n,)."""
        return self.states[:, 3]

    @property
    def x_p(self) -> NDArray[np.float64]:
        """Pusher position x [m], shape (n,)."""
        return self.states[:, 4]

    @property
    def y_p(self) -> NDArray[np.float64]:
        """Pusher position y [m], shape (n,)."""
        return self.states[:, 5]

    @property
    def theta_p(self) -> NDArray[np.float64]:
        """Pusher heading (unwrapped) [rad], shape (n,)."""
        return self.states[:, 6]

    @property
    def v_t(self) -> NDArray[np.float64]:
        """Pusher velocity along the face, in the slider's frame [m/s], shape (n,)."""
        return self.inputs[:, 0]

    @property
    def v_n(self) -> NDArray[np.float64]:
        """Pusher velocity normal to the face, in the slider's frame [m/s], shape (n,)."""
        return self.inputs[:, 1]

    @property
    def v_p(self) -> NDArray[np.float64]:
        """Pusher speed [m/s], shape (n,)."""
        return self.inputs[:, 2]

    @property
    def omega_p(self) -> NDArray[np.float64]:
        """Pusher turn rate [rad/s], shape (n,)."""
        return self.inputs[:, 3]

    @property
    def slider_states(self) -> NDArray[np.float64]:
        """``(x_s, y_s, theta_s, c)``, shape (n, 4): the state of eq. (dk)."""
        return self.states[:, :4]

    @property
    def contact_inputs(self) -> NDArray[np.float64]:
        """``(v_t, v_n)``, shape (n, 2): the inputs of eq. (dk)."""
        return self.inputs[:, :2]

    @property
    def pusher_inputs(self) -> NDArray[np.float64]:
        """``(v_p, omega_p)``, shape (n, 2): the pusher's unicycle inputs."""
        return self.inputs[:, 2:]

    def as_array(self) -> NDArray[np.float64]:
        """All columns of :data:`CSV_COLUMNS`, shape (n, 13)."""
        return np.column_stack([self.t, self.states, self.inputs, self.faces])

    def to_csv(self, path: str | FilePath) -> None:
        """Write the trajectory as CSV with the header :data:`CSV_COLUMNS`, one row per sample."""
        np.savetxt(
            path, self.as_array(), delimiter=",", header=",".join(CSV_COLUMNS), comments="", fmt="%.10g"
        )

    @classmethod
    def from_csv(cls, path: str | FilePath) -> Trajectory:
        """Read a CSV written by :meth:`to_csv`.

        Raises
        ------
        InvalidInputError
            When the file is missing or its header is not :data:`CSV_COLUMNS`.
        """
        try:
            with open(path, encoding="utf-8") as fh:
                header = fh.readline().strip()
                data = np.loadtxt(fh, delimiter=",", ndmin=2)
        except (OSError, ValueError) as exc:
            raise InvalidInputError(f"{path}: expected a readable trajectory CSV, got {exc}") from exc
        if header == ",".join(CSV_COLUMNS[:-1]):  # written before the face column
            return cls(data[:, 0], data[:, 1:8], data[:, 8:12])
        if header != ",".join(CSV_COLUMNS):
            raise InvalidInputError(f"{path}: expected the header {','.join(CSV_COLUMNS)!r}, got {header!r}")
        return cls(data[:, 0], data[:, 1:8], data[:, 8:12], face=data[:, 12].astype(np.int64))


def trajectory_from_path(
    model: SliderPusher,
    path: FlatPath,
    timing: TimeLaw,
    n: int = 501,
    t: npt.ArrayLike | None = None,
) -> Trajectory:
    """Sample every state and input along a flat path under a time law.

    Parameters
    ----------
    model : SliderPusher
    path : FlatPath
    timing : TimeLaw
        ``tau(t)`` on ``[0, T]``.
    n : int
        Number of equidistant samples on ``[0, T]`` (ignored when ``t`` is given).
    t : array_like, shape (m,), optional
        Sample times [s] in ``[0, T]``.

    Returns
    -------
    Trajectory

    Examples
    --------
    >>> from flatpush import SliderPusher
    >>> from flatpush.paths import example_path
    >>> from flatpush.timing import path_time
    >>> m = SliderPusher(1.0, 1.0, 0.2)
    >>> p = example_path(1)
    >>> traj = trajectory_from_path(m, p, path_time(p), n=101)
    >>> traj.states.shape, round(float(traj.c.max()), 4)
    ((101, 7), 0.3333)
    """
    if t is None:
        times = np.linspace(0.0, timing.T, check_int("n", n, 2))
    else:
        times = check_array("t", t)
        if times.ndim != 1 or np.any(np.diff(times) < 0):
            raise InvalidInputError("t: expected a 1-D array of non-decreasing times")
        if times.size and (times[0] < -1e-12 or times[-1] > timing.T * (1 + 1e-12) + 1e-12):
            raise InvalidInputError(f"t: expected times in [0, {timing.T:.6g}]")
    tau = timing.tau(times)
    states, inputs = states_inputs_along_path(model, path.derivatives(tau), timing.tau_dot(times))
    states[:, 2] = np.unwrap(states[:, 2])
    states[:, 6] = np.unwrap(states[:, 6])
    return Trajectory(times, states, inputs, tau)
