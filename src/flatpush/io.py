"""Reading and writing files: trajectories as CSV, plans as JSON."""

from __future__ import annotations

import json
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InvalidInputError

if TYPE_CHECKING:
    from .planning.planner import Plan
    from .trajectory import Trajectory

__all__ = ["plan_to_dict", "read_plan_json", "read_trajectory_csv", "write_plan_json", "write_trajectory_csv"]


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


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        f = float(value)
        return f if np.isfinite(f) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """The JSON document of a plan: status, T, path length, spline, statistics, report, scenario."""
    from ._version import __version__

    out: dict[str, Any] = {
        "flatpush_version": __version__,
        "status": plan.status,
        "success": plan.success,
        "message": plan.message,
        "T": plan.T,
        "path_length": plan.path_length,
    }
    if plan.path is not None:
        out["spline"] = {
            "degree": plan.path.degree,
            "knots": plan.path.knots,
            "control_points": plan.path.control_points,
            "domain": list(plan.path.domain),
        }
    out["steps"] = plan.stats
    if plan.time_law is not None:
        out["timing"] = {"grid": plan.time_law.grid, "z": plan.time_law.z}
    out["verification"] = None if plan.verification is None else plan.verification.to_dict()
    out["scenario"] = dict(plan.scenario.raw)
    return _jsonable(out)


def write_plan_json(plan: Plan, path: str | FilePath) -> None:
    """Write :func:`plan_to_dict` as indented JSON."""
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(plan_to_dict(plan), fh, indent=2)
        fh.write("\n")


def read_plan_json(path: str | FilePath) -> dict[str, Any]:
    """Read a ``plan.json`` document."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, json.JSONDecodeError) as exc:
        raise InvalidInputError(f"{path}: expected a readable plan.json, got {exc}") from exc
    if not isinstance(data, dict) or "spline" not in data or "scenario" not in data:
        raise InvalidInputError(f"{path}: expected a plan.json with 'spline' and 'scenario'")
    return data
