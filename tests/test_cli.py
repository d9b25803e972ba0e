"""The command line (cli.py): ``flatpush plan`` and ``flatpush demo``, outputs and exit codes.

Most runs go through :func:`flatpush.cli.main` in-process; one real subprocess run of the
installed console script checks that its exit code reaches the shell. Exit codes: 0 on
success, 2 for an invalid scenario (nothing written, not even the output directory), 3 when
no feasible plan exists (nothing written either).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
import yaml
from scipy.interpolate import BSpline

from flatpush.cli import main

SCENARIOS = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
CSV_HEADER = "t,x_s,y_s,theta_s,c,x_p,y_p,theta_p,v_t,v_n,v_p,omega_p,face"
OUTPUTS = ("trajectory.csv", "plan.json", "plan.png", "profiles.png")
PNG = b"\x89PNG\r\n\x1a\n"


def _run(argv: list[str]) -> tuple[int, str, str]:
    """``main(argv)`` with its stdout and stderr captured (works in module-scoped fixtures)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _csv(path: Path) -> tuple[str, np.ndarray]:
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().rstrip("\n")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def _without_wall_times(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_wall_times(v) for k, v in value.items() if not str(k).startswith("wall_time")}
    if isinstance(value, list):
        return [_without_wall_times(v) for v in value]
    return value


def _assert_clean_error(code: int, err: str, expected_code: int, *needles: str) -> None:
    assert code == expected_code, err
    assert err.startswith("error: ") or "\nerror: " in err, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)


@pytest.fixture(scope="module")
def two_blocks(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """``flatpush plan two-blocks.yaml -o A --animate`` and the same without --animate into B."""
    root = tmp_path_factory.mktemp("cli")
    scenario = SCENARIOS / "two-blocks.yaml"
    code, out, err = _run(["plan", str(scenario), "-o", str(root / "a"), "--animate"])
    code_b, _, err_b = _run(["plan", str(scenario), "-o", str(root / "b")])
    return {
        "scenario": scenario,
        "dir": root / "a",
        "code": code,
        "out": out,
        "err": err,
        "dir_b": root / "b",
        "code_b": code_b,
        "err_b": err_b,
    }


# --- a successful plan -----------------------------------------------------------------------


def test_plan_exits_0_and_reports_every_step(two_blocks: dict[str, Any]) -> None:
    assert two_blocks["code"] == 0, two_blocks["err"]
    assert two_blocks["err"] == ""
    out = two_blocks["out"]
    for step in ("routes:", "step 1 (geometric)", "step 2 (timing)", "verification:"):
        assert step in out, (step, out)
    for name in (*OUTPUTS, "plan.gif"):
        assert f"wrote {two_blocks['dir'] / name}" in out
    assert "planned a push of" in out


def test_plan_writes_all_five_files(two_blocks: dict[str, Any]) -> None:
    d = two_blocks["dir"]
    assert sorted(p.name for p in d.iterdir()) == sorted((*OUTPUTS, "plan.gif"))
    for name in ("plan.png", "profiles.png"):
        data = (d / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 1000, name
    gif = (d / "plan.gif").read_bytes()
    assert gif[:6] in (b"GIF87a", b"GIF89a") and len(gif) > 1000
    # without --animate: no animation
    assert two_blocks["code_b"] == 0, two_blocks["err_b"]
    assert sorted(p.name for p in two_blocks["dir_b"].iterdir()) == sorted(OUTPUTS)


def test_trajectory_csv_has_the_header_and_spans_0_to_T(two_blocks: dict[str, Any]) -> None:
    header, rows = _csv(two_blocks["dir"] / "trajectory.csv")
    assert header == CSV_HEADER
    assert rows.shape[0] >= 500 and rows.shape[1] == 13
    assert np.all(np.isfinite(rows))
    t = rows[:, 0]
    assert t[0] == 0.0
    assert np.all(np.diff(t) > 0)
    doc = json.loads((two_blocks["dir"] / "plan.json").read_text(encoding="utf-8"))
    assert t[-1] == pytest.approx(doc["T"], rel=1e-9)
    # at rest at both ends, from start to goal
    v_p = rows[:, 10]
    assert v_p[0] == 0.0 and abs(v_p[-1]) < 1e-9
    sc = yaml.safe_load(two_blocks["scenario"].read_text(encoding="utf-8"))
    np.testing.assert_allclose(rows[0, 1:3], [sc["start"]["x"], sc["start"]["y"]], atol=1e-9)
    np.testing.assert_allclose(rows[-1, 1:3], [sc["goal"]["x"], sc["goal"]["y"]], atol=1e-9)


def test_plan_json_has_the_listed_contents(two_blocks: dict[str, Any]) -> None:
    doc = json.loads((two_blocks["dir"] / "plan.json").read_text(encoding="utf-8"))
    for key in ("status", "T", "path_length", "spline", "steps", "verification", "scenario"):
        assert key in doc, key
    assert doc["status"] == "success" and doc["success"] is True
    assert doc["T"] > 0 and doc["path_length"] > 0
    # the spline
    spline = doc["spline"]
    k, knots, ctrl = spline["degree"], np.array(spline["knots"]), np.array(spline["control_points"])
    assert k == 5 and ctrl.ndim == 2 and ctrl.shape[1] == 2
    assert knots.size == ctrl.shape[0] + k + 1 and np.all(np.diff(knots) >= 0)
    # solver statistics and wall time of each step
    steps = doc["steps"]
    for step in ("routes", "geometric", "timing", "verification", "total"):
        assert steps[f"wall_time_{step}"] >= 0.0, step
    assert steps["wall_time_total"] >= steps["wall_time_geometric"]
    assert steps["geometric"]["iterations"] >= 1 and isinstance(steps["geometric"]["status"], str)
    assert isinstance(steps["timing"]["status"], str) and isinstance(steps["timing"]["method"], str)
    # the verification report
    report = doc["verification"]
    assert report["ok"] is True and report["checks"]
    assert all(c["ok"] for c in report["checks"])
    assert {"name", "worst", "limit"} <= set(report["checks"][0])
    # the scenario as read
    assert doc["scenario"] == yaml.safe_load(two_blocks["scenario"].read_text(encoding="utf-8"))


def test_plan_json_spline_is_the_trajectorys_path(two_blocks: dict[str, Any]) -> None:
    """Rebuilt with scipy from plan.json alone, the spline runs through every CSV position."""
    doc = json.loads((two_blocks["dir"] / "plan.json").read_text(encoding="utf-8"))
    _, rows = _csv(two_blocks["dir"] / "trajectory.csv")
    spline = doc["spline"]
    bs = BSpline(np.array(spline["knots"]), np.array(spline["control_points"]), spline["degree"])
    lo, hi = spline.get("domain", [0.0, 1.0])
    dense = bs(np.linspace(lo, hi, 40001))
    np.testing.assert_allclose(dense[0], rows[0, 1:3], atol=1e-9)
    np.testing.assert_allclose(dense[-1], rows[-1, 1:3], atol=1e-9)
    length = float(np.sum(np.hypot(*np.diff(dense, axis=0).T)))
    assert length == pytest.approx(doc["path_length"], rel=1e-6)
    d = shapely.distance(shapely.LineString(dense), shapely.points(rows[:, 1:3]))
    assert np.max(d) < 1e-6 * length


def test_same_inputs_give_the_same_outputs(two_blocks: dict[str, Any]) -> None:
    a, b = two_blocks["dir"], two_blocks["dir_b"]
    assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()
    doc_a = json.loads((a / "plan.json").read_text(encoding="utf-8"))
    doc_b = json.loads((b / "plan.json").read_text(encoding="utf-8"))
    assert _without_wall_times(doc_a) == _without_wall_times(doc_b)


def test_json_scenario(tmp_path: Path) -> None:
    data = {
        "slider": {"width": 1.0, "length": 1.0, "beta": "limit_surface"},
        "pusher": {"radius": 0.2, "max_speed": 5.0, "max_turn_rate": 3.0},
        "start": {"x": 0.0, "y": 0.0, "heading": -1.5707963267948966},
        "goal": {"x": 7.0, "y": 0.5},
        "clearance": 0.05,
        "obstacles": [[[3.0, -1.0], [4.0, -1.0], [4.0, 1.5], [3.0, 1.5]]],
    }
    src = tmp_path / "scenario.json"
    src.write_text(json.dumps(data), encoding="utf-8")
    out = tmp_path / "out"
    code, stdout, err = _run(["plan", str(src), "-o", str(out)])
    assert code == 0, err
    assert "step 2 (timing)" in stdout
    assert sorted(p.name for p in out.iterdir()) == sorted(OUTPUTS)
    doc = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    assert doc["status"] == "success" and doc["scenario"] == data
    header, rows = _csv(out / "trajectory.csv")
    assert header == CSV_HEADER and rows.shape[0] >= 500
    assert rows[-1, 0] == pytest.approx(doc["T"], rel=1e-9)


def test_demo_writes_everything(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    code, stdout, err = _run(["demo", "-o", str(out)])
    assert code == 0, err
    assert "built-in scenario" in stdout and f"wrote {out / 'plan.gif'}" in stdout
    assert sorted(p.name for p in out.iterdir()) == sorted((*OUTPUTS, "plan.gif"))
    assert (out / "plan.gif").read_bytes()[:4] == b"GIF8"
    doc = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    assert doc["status"] == "success"
    assert (doc["scenario"]["start"], doc["scenario"]["goal"]) == ({"x": 0.0, "y": 0.0}, {"x": 8.0, "y": 8.0})
    header, rows = _csv(out / "trajectory.csv")
    assert header == CSV_HEADER and rows.shape[0] >= 500


# --- invalid scenarios: exit 2, a message naming the field, nothing written --------------------


def test_invalid_width_exits_2_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "out" / "nested"
    code, stdout, err = _run(["plan", str(SCENARIOS / "bad-width.yaml"), "-o", str(out)])
    _assert_clean_error(code, err, 2, "slider.width", "expected", "bad-width.yaml")
    assert not out.exists() and not out.parent.exists()
    assert stdout == ""


def test_missing_scenario_file_exits_2(tmp_path: Path) -> None:
    out = tmp_path / "out"
    code, _, err = _run(["plan", str(tmp_path / "no-such.yaml"), "-o", str(out)])
    _assert_clean_error(code, err, 2, "no-such.yaml", "no such scenario file")
    assert not out.exists()


@pytest.mark.parametrize(
    ("where", "needle"),
    [(None, "unknown key 'colour' at top level"), ("slider", "slider.colour: unknown key")],
)
def test_unknown_key_exits_2_naming_it(tmp_path: Path, where: str | None, needle: str) -> None:
    data = yaml.safe_load((SCENARIOS / "two-blocks.yaml").read_text(encoding="utf-8"))
    (data if where is None else data[where])["colour"] = "red"
    src = tmp_path / "scenario.yaml"
    src.write_text(yaml.safe_dump(data), encoding="utf-8")
    out = tmp_path / "out"
    code, _, err = _run(["plan", str(src), "-o", str(out)])
    _assert_clean_error(code, err, 2, needle, "expected one of")
    assert not out.exists()


def test_invalid_json_exits_2(tmp_path: Path) -> None:
    src = tmp_path / "scenario.json"
    src.write_text('{"slider": {"width": 1.0,', encoding="utf-8")
    out = tmp_path / "out"
    code, _, err = _run(["plan", str(src), "-o", str(out)])
    _assert_clean_error(code, err, 2, "scenario.json", "invalid JSON at line 1")
    assert not out.exists()


@pytest.mark.parametrize(
    ("flag", "value", "expected"),
    [
        ("--refine-levels", "-1", "an integer >= 0"),
        ("--refine-levels", "two", "an integer >= 0"),
        ("--joint-classes", "0", "an integer >= 1"),
        ("--refine-iterations", "0", "an integer >= 1"),
        ("--refine-budget", "0", "a finite number of seconds > 0"),
        ("--refine-budget", "-5", "a finite number of seconds > 0"),
        ("--time-limit", "0", "a finite number of seconds > 0"),
        ("--time-limit", "-1", "a finite number of seconds > 0"),
        ("--time-limit", "nan", "a finite number of seconds > 0"),
        ("--time-limit", "inf", "a finite number of seconds > 0"),
        ("--rate", "-3", "a finite number of Hz > 0"),
        ("--samples", "1", "an integer >= 2"),
        ("--contact-margin", "1", "a share in [0, 0.9]"),
    ],
)
def test_a_bad_flag_value_exits_2_naming_the_flag_and_writes_nothing(
    tmp_path: Path, flag: str, value: str, expected: str
) -> None:
    """argparse checks every flag's value before the scenario is read or anything printed."""
    out = tmp_path / "out"
    code, stdout, err = _run(["plan", str(SCENARIOS / "two-blocks.yaml"), "-o", str(out), flag, value])
    _assert_clean_error(code, err, 2, f"error: argument {flag}: expected {expected}, got {value!r}")
    assert stdout == "" and not out.exists()


def test_refine_within_a_budget_writes_a_plan_no_slower(two_blocks: dict[str, Any], tmp_path: Path) -> None:
    """``--refine --refine-budget 5``: the refinement stops at its budget, reports, and the
    written plan is never slower than the two-step one."""
    out = tmp_path / "refined"
    code, stdout, err = _run(
        ["plan", str(two_blocks["scenario"]), "-o", str(out), "--refine", "--refine-budget", "5"]
    )
    assert code == 0, err
    assert "refinement: " in stdout and "two-step" in stdout, stdout
    refined = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    two_step = json.loads((two_blocks["dir"] / "plan.json").read_text(encoding="utf-8"))
    assert refined["success"] and refined["T"] <= two_step["T"] * (1 + 1e-12)
    assert sorted(p.name for p in out.iterdir()) == sorted(OUTPUTS)


def test_usage_errors_exit_2(tmp_path: Path) -> None:
    code, _, err = _run(["plan", str(SCENARIOS / "two-blocks.yaml")])  # no -o
    assert code == 2 and "-o/--output" in err and "Traceback" not in err
    code, _, err = _run(["no-such-command"])
    assert code == 2 and "Traceback" not in err
    code, out, _ = _run(["plan", "--help"])
    assert code == 0 and "SCENARIO" in out


# --- no feasible plan: exit 3, the failed step and why, nothing written ------------------------


def test_goal_in_obstacle_exits_3_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "out"
    code, _, err = _run(["plan", str(SCENARIOS / "goal-in-obstacle.yaml"), "-o", str(out)])
    _assert_clean_error(code, err, 3, "goal is inside obstacle 0", "infeasible_goal")
    assert not out.exists()


def test_no_route_exits_3(tmp_path: Path) -> None:
    data = yaml.safe_load((SCENARIOS / "two-blocks.yaml").read_text(encoding="utf-8"))
    data["start"], data["goal"] = {"x": 0.0, "y": 0.0}, {"x": 0.0, "y": 10.0}
    data["workspace"] = {"xmin": -4.0, "xmax": 4.0, "ymin": -2.0, "ymax": 12.0}
    data["obstacles"] = [[[-4, 4], [-0.25, 4], [-0.25, 5], [-4, 5]], [[0.25, 4], [4, 4], [4, 5], [0.25, 5]]]
    src = tmp_path / "wall.yaml"
    src.write_text(yaml.safe_dump(data), encoding="utf-8")
    out = tmp_path / "out"
    code, _, err = _run(["plan", str(src), "-o", str(out)])
    _assert_clean_error(code, err, 3, "no_route", "no route is wide enough for the slider")
    assert not out.exists()


def _console_script() -> str:
    script = Path(sys.executable).with_name("flatpush")
    if script.exists():
        return str(script)
    found = shutil.which("flatpush")
    if found is None:
        pytest.skip("the flatpush console script is not installed")
    return found


def test_console_script_exit_code(tmp_path: Path) -> None:
    """One real process: the installed ``flatpush`` script passes exit code 3 to the shell."""
    out = tmp_path / "out"
    proc = subprocess.run(
        [_console_script(), "plan", str(SCENARIOS / "goal-in-obstacle.yaml"), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "MPLBACKEND": "Agg"},
        check=False,
    )
    assert proc.returncode == 3, proc.stderr
    assert "goal is inside obstacle 0" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_execute_animate_writes_a_gif(tmp_path: Path) -> None:
    """``flatpush execute ... --animate``: the run drawn (matplotlib for the model simulator)."""
    out = tmp_path / "exec"
    scenario = str(Path(__file__).resolve().parent.parent / "examples" / "scenarios" / "two-blocks.yaml")
    assert main(["execute", scenario, "-o", str(out), "--animate"]) == 0
    gif = out / "execution.gif"
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    assert gif.stat().st_size > 10_000


def test_no_plots_writes_the_csv_and_the_json_only(two_blocks: dict[str, Any], tmp_path: Path) -> None:
    out = tmp_path / "quiet"
    code, _, err = _run(["plan", str(two_blocks["scenario"]), "-o", str(out), "--no-plots", "--animate"])
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["plan.json", "trajectory.csv"]
    assert not list(out.glob("*.png")) and not list(out.glob("*.gif"))
    doc = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    assert doc["success"] and doc["T"] > 0


def test_a_time_limit_that_runs_out_exits_3_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "x"
    code, _, err = _run(["plan", str(SCENARIOS / "two-blocks.yaml"), "-o", str(out), "--time-limit", "1e-6"])
    assert code == 3 and "(time_limit)" in err and "time limit of 1e-06 s ran out" in err
    assert not out.exists()


# --- output paths: a file in the way or a folder that cannot be written, exit 2 --------------


@pytest.mark.parametrize("command", ["plan", "execute", "demo", "figures", "batch"])
def test_an_output_path_that_is_a_file_exits_2_naming_it(tmp_path: Path, command: str) -> None:
    taken = tmp_path / "taken.txt"
    taken.write_text("keep me", encoding="utf-8")
    scenario = [] if command in ("demo", "figures") else [str(SCENARIOS / "two-blocks.yaml")]
    for out, needle in ((taken, "an existing file"), (taken / "sub", "is an existing file")):
        code, stdout, err = _run([command, *scenario, "-o", str(out)])
        _assert_clean_error(code, err, 2, "-o/--output", str(taken), needle)
        assert stdout == ""
    assert taken.read_text(encoding="utf-8") == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.txt"]


@pytest.mark.skipif(not Path("/sys").is_dir(), reason="needs a folder that even root cannot write")
def test_an_output_folder_that_cannot_be_written_exits_2() -> None:
    for out in ("/sys", "/sys/flatpush-out"):
        code, stdout, err = _run(["plan", str(SCENARIOS / "two-blocks.yaml"), "-o", out])
        _assert_clean_error(code, err, 2, "-o/--output", "expected a writable directory", "/sys")
        assert stdout == "" and not Path("/sys/flatpush-out").exists()


def test_view_refuses_a_folder_as_its_file(tmp_path: Path) -> None:
    code, _, err = _run(["view", str(tmp_path), "-o", str(tmp_path)])
    _assert_clean_error(code, err, 2, "expected an HTML file", "an existing directory")
