"""Sampled trajectories of slider and pusher: the common output of every step."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ._validate import check_array, check_int, check_positive
from .errors import InvalidInputError
from .flatness import INPUT_NAMES, STATE_NAMES, states_inputs_along_path
from .model import SliderPusher
from .paths import FlatPath
from .replay import MAX_ROWS, MIN_ROWS, ReplayError, replay_error, rows_for
from .timing import PiecewiseZTimeLaw, TimeLaw

__all__ = [
    "CSV_COLUMNS",
    "ORIGIN_COLUMNS",
    "Sampling",
    "Trajectory",
    "ramp_ends",
    "sampled_push",
    "trajectory_from_path",
]

CSV_COLUMNS = ("t", *STATE_NAMES, *INPUT_NAMES, "face")
"""The columns of ``trajectory.csv``: time, states, inputs and the face in contact."""

ORIGIN_COLUMNS = ("x_o", "y_o")
"""The columns ``trajectory.csv`` adds where the slider's body origin is not the centre of
its limit surface (whose position ``x_s, y_s`` are): the body origin's position [m]."""

#: The face column's value during a transit, when the pusher touches no face.
TRANSIT_FACE = -1

#: The most rows a table may be asked for (:class:`Sampling`): about a gigabyte.
MAX_TABLE_ROWS = 10_000_000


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

    def to_csv(
        self, path: str | FilePath, origin: npt.ArrayLike | None = None, headless: bool = False
    ) -> None:
        """Write the trajectory as CSV with the header :data:`CSV_COLUMNS`, one row per sample.

        Parameters
        ----------
        path : str or path
        origin : array_like, shape (n, 2), optional
            The body origin's position at each sample [m]
            (:meth:`flatpush.scenario.SliderSpec.origin_at`), written as the columns
            :data:`ORIGIN_COLUMNS` after the others.
        headless : bool
            The pusher has no heading (a holonomic disk): ``theta_p`` and ``omega_p`` are
            written as NaN.
        """
        table, header = self.as_array(), tuple[str, ...](CSV_COLUMNS)
        if headless:
            table[:, [CSV_COLUMNS.index("theta_p"), CSV_COLUMNS.index("omega_p")]] = np.nan
        if origin is not None:
            table = np.column_stack([table, np.asarray(origin, dtype=np.float64).reshape(-1, 2)])
            header = (*header, *ORIGIN_COLUMNS)
        np.savetxt(path, table, delimiter=",", header=",".join(header), comments="", fmt="%.10g")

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
        if header not in (",".join(CSV_COLUMNS), ",".join((*CSV_COLUMNS, *ORIGIN_COLUMNS))):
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


@dataclass(frozen=True)
class Sampling:
    """How a plan's table is sampled in time.

    Attributes
    ----------
    rate : float or None
        Rows at ``t = k / rate`` [Hz], and one at the end.
    rows : int or None
        This many rows, uniform on ``[0, T]``.

    With neither (the default), rows uniform in time and as many as a replay of eq. (dk)
    from each row to the next needs to stay within its tolerances
    (:mod:`flatpush.replay`), at least :data:`~flatpush.replay.MIN_ROWS`. Without
    acceleration limits a plan leaves rest and comes back to it within one cell of its
    time law, far shorter than a row (the optimum starts and stops at full speed): there
    the default adds a row at the end of the start's ramp and one at the start of the
    stop's, so that no row interval holds a jump of the inputs.
    """

    rate: float | None = None
    rows: int | None = None

    def __post_init__(self) -> None:
        if self.rate is not None and self.rows is not None:
            raise InvalidInputError(
                f"sampling: expected a rate or a number of rows, not both (got {self.rate!r} and {self.rows!r})"
            )
        if self.rate is not None:
            object.__setattr__(self, "rate", check_positive("sampling rate", self.rate))
        if self.rows is not None:
            check_int("sampling rows", self.rows, 2)
            if self.rows > MAX_TABLE_ROWS:
                raise InvalidInputError(f"sampling rows: expected at most {MAX_TABLE_ROWS}, got {self.rows}")

    @property
    def automatic(self) -> bool:
        """Whether the rows are chosen for the replay's tolerances."""
        return self.rate is None and self.rows is None

    def times(self, T: float, rows: int = MIN_ROWS, timing: TimeLaw | None = None) -> NDArray[np.float64]:
        """The row times on ``[0, T]`` [s]; where :attr:`automatic`, ``rows`` uniform ones
        and the ramps' ends of ``timing``."""
        if self.rate is not None:
            if T * self.rate >= MAX_TABLE_ROWS:
                raise InvalidInputError(
                    f"sampling rate: {self.rate:g} Hz over {T:g} s makes more than {MAX_TABLE_ROWS} rows"
                )
            t = np.arange(0.0, T, 1.0 / self.rate)
            return t if t.size and T - t[-1] <= 1e-9 * max(T, 1.0) else np.append(t, T)
        if self.rows is not None:
            return np.linspace(0.0, T, self.rows)
        t = np.linspace(0.0, T, rows)
        return t if timing is None else np.union1d(t, ramp_ends(timing, t[1] - t[0]))

    def describe(self) -> str:
        """A few words for messages: ``'10 Hz'``, ``'201 rows'`` or ``'the default rows'``."""
        if self.rate is not None:
            return f"{self.rate:g} Hz"
        return f"{self.rows} rows" if self.rows is not None else "the default rows"


def ramp_ends(timing: TimeLaw, spacing: float) -> NDArray[np.float64]:
    """The end of the start's ramp and the start of the stop's [s], where either takes less
    than half of ``spacing`` (the rows' spacing [s]): the times at which a plan without
    acceleration limits has left rest and is about to come back to it (the first and last
    cells of a :class:`~flatpush.timing.PiecewiseZTimeLaw`); empty for other time laws."""
    if not isinstance(timing, PiecewiseZTimeLaw) or timing.times.size <= 2:
        return np.empty(0)
    ends = np.array([timing.times[1], timing.times[-2]])
    return ends[np.array([ends[0], timing.T - ends[1]]) < 0.5 * spacing]


def sampled_push(
    model: SliderPusher, path: FlatPath, timing: TimeLaw, sampling: Sampling | None = None
) -> tuple[Trajectory, ReplayError]:
    """A push's table sampled as ``sampling`` says, and how closely its rows replay it.

    Parameters
    ----------
    model : SliderPusher
    path : FlatPath
    timing : TimeLaw
    sampling : Sampling, optional
        By default, as many uniform rows as the replay's tolerances need.

    Returns
    -------
    Trajectory
    ReplayError
        Of the rows returned: outside its tolerances only where ``sampling`` fixes the rows
        too coarsely, or where even :data:`~flatpush.replay.MAX_ROWS` do not suffice.

    Examples
    --------
    >>> from flatpush.paths import example_path
    >>> from flatpush.timing import path_time
    >>> p = example_path(1)
    >>> traj, replay = sampled_push(SliderPusher(1.0, 1.0, 0.2), p, path_time(p))
    >>> traj.t.size >= 1001, replay.ok
    (True, True)
    """
    how = sampling or Sampling()
    rows = MIN_ROWS
    while True:
        traj = trajectory_from_path(model, path, timing, t=how.times(timing.T, rows, timing))
        error = replay_error(model, traj.t, traj.states, traj.inputs)
        more = rows_for(error, rows)
        if not how.automatic or more == rows or rows >= MAX_ROWS:
            return traj, error
        rows = more
