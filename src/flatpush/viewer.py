"""The interactive viewer: one self-contained HTML file for a plan or an execution.

:func:`write_viewer` reads a directory written by ``flatpush plan -o DIR`` (``plan.json``
and ``trajectory.csv``), or by ``flatpush execute -o DIR`` (the same two files of the
executed plan, with ``execution.csv`` and ``execution.json``), and writes an HTML page
that shows the scene to scale, the slider and pusher animated with play/pause and a time
slider, the state and input profiles with their limits and a cursor that follows the
time, and the plan's numbers. The data and the script are inlined: the page needs no
network and opens from a ``file://`` URL.
"""

from __future__ import annotations

import json
import math
import os
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ._json import jsonable
from .errors import InvalidInputError

if TYPE_CHECKING:
    from .planning.result import Plan
    from .scenario import Scenario

__all__ = ["VIEWER_FILES", "viewer_data", "viewer_html", "write_viewer"]

#: The page written for each kind of directory.
VIEWER_FILES = {"plan": "plan.html", "execution": "execution.html"}

#: Columns of ``execution.csv`` that the viewer shows, by the names it gives them.
_EXECUTED = {
    "x_s": "x_s",
    "y_s": "y_s",
    "theta_s": "theta_s",
    "c": "c",
    "x_p": "x_p",
    "y_p": "y_p",
    "theta_p": "theta_p",
    "v_p": "v_p",
    "omega_p": "omega_p",
}

#: Input columns, which scale with the playback speed of a slowed-down plan.
_RATES = ("v_t", "v_n", "v_p", "omega_p")


def _series(
    t: NDArray[np.float64], columns: dict[str, NDArray[np.float64]]
) -> dict[str, NDArray[np.float64]]:
    """Columns by name with their times ``t`` (made JSON by :func:`~flatpush._json.jsonable`)."""
    return {"t": t, **columns}


def _read_execution(directory: Path) -> tuple[dict[str, Any], dict[str, NDArray[np.float64]]]:
    csv, js = directory / "execution.csv", directory / "execution.json"
    try:
        summary = json.loads(js.read_text(encoding="utf-8"))
        header = csv.read_text(encoding="utf-8").split("\n", 1)[0].strip().split(",")
        table = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise InvalidInputError(
            f"{directory}: expected a readable execution.csv and execution.json, got {exc}"
        ) from exc
    missing = [name for name in ("t", *_EXECUTED.values()) if name not in header]
    if missing or not isinstance(summary, dict):
        raise InvalidInputError(f"{csv}: expected the columns of flatpush execute, missing {missing}")
    names = ("t", *_EXECUTED.values(), *(("face",) if "face" in header else ()))
    columns = {name: table[:, header.index(name)] for name in names}
    return summary, columns


def _fmt(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "inf" if math.isinf(value) else f"{value:.5g}"
    return str(value)


def _plan_numbers(saved: Plan) -> list[tuple[str, str]]:
    numbers = [
        ("status", saved.status),
        ("T [s]", _fmt(saved.T)),
        ("path length [m]", _fmt(saved.path_length)),
        ("verified", _fmt(None if saved.verification is None else saved.verification.ok)),
    ]
    for step, stats in saved.stats.items():
        if isinstance(stats, dict) and isinstance(stats.get("wall_time"), (int, float)):
            numbers.append((f"{step} wall [s]", _fmt(float(stats["wall_time"]))))
    return numbers


def _execution_numbers(summary: dict[str, Any], scale: float) -> list[tuple[str, str]]:
    numbers = [("controller", _fmt(summary.get("controller"))), ("time scale", _fmt(scale))]
    keys = ("final_position_error", "final_heading_error", "max_deviation", "duration")
    counts = ("contact_losses", "limit_violations", "obstacle_contacts")
    numbers += [(key.replace("_", " "), _fmt(summary[key])) for key in (*keys, *counts) if key in summary]
    return numbers


def _scene(scenario: Scenario) -> dict[str, Any]:
    return {
        "obstacles": list(scenario.obstacles),
        "workspace": None if scenario.workspace is None else list(scenario.workspace.bounds),
        "start": [scenario.start.x, scenario.start.y],
        "goal": [scenario.goal.x, scenario.goal.y],
        "width": scenario.slider.width,
        "length": scenario.slider.length,
        "outline": scenario.slider.shape.vertices.tolist(),
        "radius": scenario.pusher.radius,
    }


def _contact_range(plan: Plan) -> list[float]:
    """The bounds drawn on c [m]: the pushed face's ``(c_min, c_max)``, or for a plan that
    switches faces the least range holding every pushed face's."""
    if not plan.segments:
        return list(plan.scenario.body_model().contact_range)
    shape = plan.scenario.slider.shape
    r = plan.scenario.pusher.radius
    faces = [shape.face(seg.face, r) for seg in plan.segments if seg.kind == "push"]
    return [min(f.c_min for f in faces), max(f.c_max for f in faces)]


def _limits(plan: Plan) -> dict[str, Any]:
    limits = plan.scenario.pusher.limits
    return {
        "c": _contact_range(plan),
        "v_p": limits.max_speed,
        "omega_p": None if limits.is_holonomic else limits.max_turn_rate,
        "max_accel": limits.max_accel,
        "max_angular_accel": limits.max_angular_accel,
    }


def viewer_data(directory: str | os.PathLike[str]) -> dict[str, Any]:
    """The data the viewer shows, read from a plan or execution directory.

    Parameters
    ----------
    directory : str or path
        Written by ``flatpush plan -o DIR`` or ``flatpush execute -o DIR``.

    Returns
    -------
    dict
        ``kind`` ('plan' or 'execution'), ``scene`` (obstacles, workspace, start, goal,
        slider and pusher sizes [m]), ``limits`` (``c``: its bounds ``[c_min, c_max]``; the
        others: bounds on the magnitude, or None), ``numbers`` (label and value pairs),
        ``planned`` and, for an execution, ``executed`` (columns sampled in time [s]).

    Raises
    ------
    InvalidInputError
        When the directory holds no successful plan, or its files are not flatpush's.
    """
    from .planning.result import Plan
    from .trajectory import CSV_COLUMNS

    where = Path(directory)
    if not (where / "plan.json").is_file():
        raise InvalidInputError(
            f"DIR: expected a directory written by 'flatpush plan' or 'flatpush execute' "
            f"(with plan.json), got {str(where)!r}"
        )
    saved = Plan.load(where)
    if saved.trajectory is None:
        raise InvalidInputError(
            f"{where / 'plan.json'}: expected a successful plan, got status '{saved.status}'"
        )
    traj = saved.trajectory
    planned = dict(zip(CSV_COLUMNS[1:], traj.as_array()[:, 1:].T, strict=True))
    t_planned, numbers, executed = traj.t, _plan_numbers(saved), None
    kind = "execution" if (where / "execution.csv").exists() else "plan"
    if kind == "execution":
        summary, columns = _read_execution(where)
        scale = float((summary.get("settings") or {}).get("time_scale", 1.0))
        # the controller tracks the plan slowed down by the time scale
        t_planned = traj.t / scale
        planned = {k: v * scale if k in _RATES else v for k, v in planned.items()}
        shown = {k: columns[v] for k, v in _EXECUTED.items()}
        if "face" in columns:  # a run that switches faces
            shown["face"] = columns["face"]
        executed = _series(columns["t"], shown)
        numbers += _execution_numbers(summary, scale)
    if saved.scenario.pusher.limits.has_accel_limits:
        planned["a_p"] = np.gradient(planned["v_p"], t_planned)
        planned["alpha_p"] = np.gradient(planned["omega_p"], t_planned)
    return jsonable(
        {
            "kind": kind,
            "title": f"flatpush {kind}: {where.resolve().name}",
            "scene": _scene(saved.scenario),
            "limits": _limits(saved),
            "numbers": numbers,
            "planned": _series(t_planned, planned),
            "executed": executed,
        }
    )


def viewer_html(data: dict[str, Any]) -> str:
    """The viewer page for ``data`` (from :func:`viewer_data`), as one HTML document."""
    template = resources.files("flatpush").joinpath("data/viewer.html").read_text(encoding="utf-8")
    # ``</`` inside the inlined JSON would end its script element early
    payload = json.dumps(data, allow_nan=False, separators=(",", ":")).replace("</", "<\\/")
    return template.replace("__FLATPUSH_DATA__", payload).replace("__FLATPUSH_TITLE__", data["title"])


def write_viewer(directory: str | os.PathLike[str], output: str | os.PathLike[str] | None = None) -> Path:
    """Write the viewer of a plan or execution directory.

    Parameters
    ----------
    directory : str or path
        Written by ``flatpush plan -o DIR`` or ``flatpush execute -o DIR``.
    output : str or path, optional
        The HTML file; by default ``plan.html`` or ``execution.html`` in ``directory``.

    Returns
    -------
    Path
        The file written.
    """
    data = viewer_data(directory)
    target = Path(directory) / VIEWER_FILES[data["kind"]] if output is None else Path(output)
    text = viewer_html(data)
    tmp = target.with_name(target.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(target)
    return target
