"""Reading and writing files: trajectories as CSV."""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import TYPE_CHECKING

import numpy as np

from .errors import InvalidInputError

if TYPE_CHECKING:
    from .trajectory import Trajectory

__all__ = ["read_trajectory_csv", "write_trajectory_csv"]


def write_trajectory_csv(trajectory: Trajectory, path: str | FilePath) -> None:
    """Write ``trajectory`` as CSV with the header ``t,x_s,y_s,...,omega_p``."""
    from .trajectory import CSV_COLUMNS

    np.savetxt(
        path,
        trajectory.as_array(),
        delimiter=",",
        header=",".join(CSV_COLUMNS),
        comments="",
        fmt="%.10g",
    )


def read_trajectory_csv(path: str | FilePath) -> Trajectory:
    """Read a CSV written by :func:`write_trajectory_csv`."""
    from .trajectory import CSV_COLUMNS, Trajectory

    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip()
    if header != ",".join(CSV_COLUMNS):
        raise InvalidInputError(f"{path}: expected the header {','.join(CSV_COLUMNS)!r}, got {header!r}")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return Trajectory(data[:, 0], data[:, 1:8], data[:, 8:12])
