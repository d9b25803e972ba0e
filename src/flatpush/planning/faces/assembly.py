"""The table of a plan that switches faces: all its segments sampled on one grid of times.

Each segment of such a plan, a push on one face or a transit of the pusher, is a motion
on its own clock, from 0 to its duration. :func:`assemble` samples them in turn on the
plan's clock as :class:`~flatpush.trajectory.Sampling` says:

* by default, rows uniform in time, as finely spaced as the push that needs the finest
  rows for its replay (:mod:`flatpush.replay`), at least
  :data:`~flatpush.replay.MIN_ROWS` over the plan, with a row at every segment's start
  and end (on both sides of a switch) and at each push's ramp ends
  (:func:`~flatpush.trajectory.ramp_ends`);
* at a given rate or number of rows, exactly those rows, each in the segment that holds
  its time (the later one at a switch).

Each push's rows are replayed under its face's model, and the error is reported per push.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...model import SliderPusher
from ...replay import MAX_ROWS, MIN_ROWS, replay_error
from ...timing import TimeLaw
from ...trajectory import TRANSIT_FACE, Sampling, Trajectory, ramp_ends
from ..result import Segment
from ..verify.checks import PushReplay

__all__ = ["Piece", "Table", "assemble"]


@dataclass(frozen=True, eq=False)
class Piece:
    """One planned segment, on its own clock.

    Attributes
    ----------
    kind : {'push', 'transit'}
    face : int
        The face pushed, or the face the transit reaches.
    T : float
        Duration [s].
    sample : callable
        ``sample(t)`` for times ``t`` in ``[0, T]`` [s], shape (m,): the rows there, the
        slider's heading in the face's frame for a push (its model's), in the body's for
        a transit.
    psi : float
        The pushed face's turn from the body frame [rad]; 0 for a transit.
    model : SliderPusher or None
        A push's model in its face frame, for its replay.
    timing : TimeLaw or None
        A push's time law, for its ramps.
    spacing : float
        The largest row spacing the push's replay allows [s]; ``inf`` for a transit.
    """

    kind: str
    face: int
    T: float
    sample: Callable[[NDArray[np.float64]], Trajectory]
    psi: float = 0.0
    model: SliderPusher | None = None
    timing: TimeLaw | None = None
    spacing: float = math.inf


@dataclass(frozen=True, eq=False)
class Table:
    """A plan's segments in turn on one grid of times.

    Attributes
    ----------
    trajectory : Trajectory
        Every row, headings in the body frame, the face column set.
    segments : tuple of Segment
    replay : tuple of PushReplay
        For each push, how its rows replay it.
    """

    trajectory: Trajectory
    segments: tuple[Segment, ...]
    replay: tuple[PushReplay, ...]


def _segments(pieces: list[Piece]) -> tuple[Segment, ...]:
    out, t0 = [], 0.0
    for piece in pieces:
        face = piece.face if piece.kind == "push" else TRANSIT_FACE
        out.append(Segment(piece.kind, face, t0, t0 + piece.T, to_face=piece.face))
        t0 += piece.T
    return tuple(out)


def _row_times(
    pieces: list[Piece], segments: tuple[Segment, ...], sampling: Sampling, spacing: float
) -> list[NDArray[np.float64]]:
    """Each segment's row times on its own clock."""
    T = segments[-1].t_end
    if not sampling.automatic:
        grid = sampling.times(T)
        # each row in the segment that holds its time, the later one at a switch
        which = np.clip(np.searchsorted([s.t_start for s in segments], grid, side="right") - 1, 0, None)
        return [grid[which == i] - seg.t_start for i, seg in enumerate(segments)]
    grid = np.linspace(0.0, T, min(MAX_ROWS, max(MIN_ROWS, math.ceil(T / spacing - 1e-9) + 1)))
    h = grid[1] - grid[0]
    out = []
    for piece, seg in zip(pieces, segments, strict=True):
        inside = grid[(grid > seg.t_start) & (grid < seg.t_end)] - seg.t_start
        ends = [0.0, piece.T]
        ramps = ramp_ends(piece.timing, h) if piece.timing is not None else np.empty(0)
        out.append(np.union1d(np.concatenate([ends, inside]), ramps))
    return out


def assemble(pieces: list[Piece], sampling: Sampling | None = None) -> Table:
    """The table of ``pieces`` in turn, sampled as ``sampling`` says (see the module notes).

    By default the spacing shrinks, as :func:`flatpush.replay.rows_for` estimates, until
    every push replays within the tolerances or the plan holds
    :data:`~flatpush.replay.MAX_ROWS` rows.
    """
    how = sampling or Sampling()
    segments = _segments(pieces)
    T = segments[-1].t_end
    spacing = min(p.spacing for p in pieces)
    while True:
        times = _row_times(pieces, segments, how, spacing)
        parts, replays = [], []
        for piece, seg, t in zip(pieces, segments, times, strict=True):
            if t.size == 0:  # a segment shorter than the rows' spacing
                continue
            rows = piece.sample(t)
            states = rows.states.copy()
            if piece.kind == "push" and piece.model is not None:
                error = replay_error(piece.model, rows.t, rows.states, rows.inputs, t_offset=seg.t_start)
                replays.append(PushReplay(piece.face, seg.t_start, seg.t_end, error))
                states[:, 2] -= piece.psi
            face = np.full(t.shape, seg.face, dtype=np.int64)
            parts.append(Trajectory(t + seg.t_start, states, rows.inputs, face=face))
        worst = max((r.error.ratio for r in replays), default=0.0)
        n = sum(p.t.size for p in parts)
        if not how.automatic or worst <= 1.0 or n >= MAX_ROWS:
            break
        spacing = min(spacing, T / MIN_ROWS) / min(max(1.1 * math.sqrt(worst), 1.5), 16.0)
    st = np.vstack([p.states for p in parts])
    st[:, 2] = np.unwrap(st[:, 2])
    st[:, 6] = np.unwrap(st[:, 6])
    trajectory = Trajectory(
        np.concatenate([p.t for p in parts]),
        st,
        np.vstack([p.inputs for p in parts]),
        face=np.concatenate([p.faces for p in parts]),
    )
    return Table(trajectory, segments, tuple(replays))
