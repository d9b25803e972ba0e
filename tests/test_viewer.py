"""The interactive viewer: its data against the files it reads, the command line, and the
page itself in a real headless Chromium.

The browser tests drive Debian's ``chromium`` through Playwright (``executable_path``): in
CI (``CI`` set) both must be there, and .ci/run installs them; elsewhere the browser tests
are skipped when either is missing.
"""

from __future__ import annotations

import io
import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest

from flatpush.cli import main
from flatpush.errors import InvalidInputError
from flatpush.scenario import load_scenario
from flatpush.trajectory import Trajectory
from flatpush.viewer import viewer_data

if TYPE_CHECKING:
    from playwright.sync_api import Browser, Page

SCENARIO = str(Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "two-blocks.yaml")


@pytest.fixture(scope="module")
def plan_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plan")
    assert main(["plan", SCENARIO, "-o", str(out), "--no-plots", "--html"]) == 0
    return out


@pytest.fixture(scope="module")
def execution_dir(plan_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("execution")
    assert main(["execute", "--plan", str(plan_dir), "-o", str(out), "--html", "--time-scale", "0.8"]) == 0
    return out


def test_plan_html_holds_the_saved_plan(plan_dir: Path) -> None:
    assert (plan_dir / "plan.html").stat().st_size > 0
    data = viewer_data(plan_dir)
    traj = Trajectory.from_csv(plan_dir / "trajectory.csv")
    scenario = load_scenario(SCENARIO)
    assert data["kind"] == "plan" and data["executed"] is None
    assert len(data["scene"]["obstacles"]) == len(scenario.obstacles)
    assert data["scene"]["width"] == scenario.slider.width
    assert data["limits"]["v_p"] == scenario.pusher.limits.max_speed
    assert data["limits"]["c"] == [-scenario.slider.width / 2, scenario.slider.width / 2]
    np.testing.assert_array_equal(data["planned"]["t"], traj.t)
    np.testing.assert_array_equal(data["planned"]["theta_s"], traj.states[:, 2])
    assert dict(data["numbers"])["status"] == "success"


def test_a_polygon_plan_draws_its_faces_own_contact_range(tmp_path: Path) -> None:
    """A right triangle's faces reach farther to one side of their foot than to the other:
    the viewer bounds c by the pushed faces' own (c_min, c_max), not by a symmetric range."""
    scenario_file = tmp_path / "right-triangle.yaml"
    scenario_file.write_text(
        "slider: {polygon: [[-0.4, -0.2], [0.8, -0.2], [-0.4, 0.4]], beta: uniform}\n"
        "pusher: {radius: 0.15, max_speed: 2.0, max_turn_rate: 3.0}\n"
        "start: {x: 0.0, y: 0.0, heading: 0.0}\n"
        "goal: {x: 0.0, y: 4.0}\n",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    assert main(["plan", str(scenario_file), "-o", str(out), "--no-plots"]) == 0
    saved = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    shape = load_scenario(scenario_file).slider.shape
    pushed = [shape.face(seg["face"]) for seg in saved["segments"] if seg["kind"] == "push"]
    lo, hi = viewer_data(out)["limits"]["c"]
    assert (lo, hi) == (min(f.c_min for f in pushed), max(f.c_max for f in pushed))
    assert abs(lo + hi) > 0.05  # asymmetric: a symmetric range would misplace one bound


def test_execution_html_shows_the_slowed_plan_against_the_run(execution_dir: Path) -> None:
    assert (execution_dir / "execution.html").stat().st_size > 0
    data = viewer_data(execution_dir)
    traj = Trajectory.from_csv(execution_dir / "trajectory.csv")
    scale = json.loads((execution_dir / "execution.json").read_text())["settings"]["time_scale"]
    assert data["kind"] == "execution"
    np.testing.assert_allclose(data["planned"]["t"], traj.t / scale)
    np.testing.assert_allclose(data["planned"]["v_p"], traj.inputs[:, 2] * scale)
    executed = np.loadtxt(execution_dir / "execution.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data["executed"]["x_s"], executed[:, 7])
    assert dict(data["numbers"])["controller"] == "mpc"


def test_view_rewrites_the_page_and_refuses_other_directories(plan_dir: Path, tmp_path: Path) -> None:
    target = tmp_path / "again.html"
    assert main(["view", str(plan_dir), "-o", str(target)]) == 0
    assert target.read_text(encoding="utf-8") == (plan_dir / "plan.html").read_text(encoding="utf-8")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["view", str(empty)]) == 2
    assert list(empty.iterdir()) == []
    with pytest.raises(InvalidInputError, match="DIR: expected a directory"):
        viewer_data(tmp_path / "missing")


# --------------------------------------------------------------------------------------
# the page in a real browser
# --------------------------------------------------------------------------------------


def _chromium() -> str:
    path = os.environ.get("FLATPUSH_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        path = None
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("the browser tests need Debian's chromium and the playwright package")
        pytest.skip("no chromium or no playwright")
    return path


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    executable = _chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        instance = pw.chromium.launch(executable_path=executable, args=["--no-sandbox"])
        yield instance
        instance.close()


def _open(browser: Browser, page_file: Path) -> tuple[Page, list[str]]:
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    page.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else None)
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.goto(page_file.resolve().as_uri())
    page.wait_for_function("window.flatpushViewer !== undefined")
    return page, errors


def _distinct_colours(png: bytes) -> int:
    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    return len(np.unique(image.reshape(-1, 3), axis=0))


@pytest.mark.parametrize("kind", ["plan", "execution"])
def test_the_page_loads_animates_and_draws_in_chromium(
    browser: Browser, kind: str, plan_dir: Path, execution_dir: Path
) -> None:
    where = plan_dir if kind == "plan" else execution_dir
    page, errors = _open(browser, where / f"{kind}.html")
    try:
        viewer = "window.flatpushViewer"
        before = page.evaluate(f"{viewer}.pose()")
        scene_before = page.evaluate("document.getElementById('scene').toDataURL()")
        page.fill("#time", "600")  # the time slider, as a user drags it (an input event)
        after = page.evaluate(f"{viewer}.pose()")
        scene_after = page.evaluate("document.getElementById('scene').toDataURL()")
        assert (after["x"], after["y"]) != (before["x"], before["y"])
        assert scene_after != scene_before
        # the drawn pose is the plan's state at the slider's time, sampled independently
        traj = Trajectory.from_csv(where / "trajectory.csv")
        scale = (
            json.loads((where / "execution.json").read_text())["settings"]["time_scale"]
            if kind == "execution"
            else 1.0
        )
        t_plan = after["t"] * scale
        assert after["t"] == pytest.approx(0.6 * page.evaluate(f"{viewer}.end"), rel=1e-3)
        for key, column in (("x", 0), ("y", 1), ("theta", 2)):
            assert after[key] == pytest.approx(np.interp(t_plan, traj.t, traj.states[:, column]), abs=1e-9)
        if kind == "execution":
            executed = page.evaluate(f"{viewer}.executedPose()")
            assert executed is not None and np.isfinite(executed["x"])
        # play runs the clock forward
        page.click("#play")
        page.wait_for_function(f"{viewer}.time() > {after['t']} || !{viewer}.isPlaying()")
        assert page.evaluate(f"{viewer}.time()") > after["t"]
        page.click("#play")
        shot = page.screenshot(full_page=True)
        assert _distinct_colours(shot) > 50
        assert errors == []
    finally:
        page.close()


def test_a_plan_json_alone_is_sampled_again_and_executed_with_its_viewer(
    plan_dir: Path, tmp_path: Path
) -> None:
    from flatpush.planning.result import Plan

    alone = tmp_path / "json-only"
    alone.mkdir()
    (alone / "plan.json").write_bytes((plan_dir / "plan.json").read_bytes())
    loaded = Plan.load(alone)
    saved = Trajectory.from_csv(plan_dir / "trajectory.csv")
    assert loaded.trajectory is not None
    np.testing.assert_allclose(loaded.trajectory.as_array(), saved.as_array(), rtol=1e-8, atol=1e-9)
    out = tmp_path / "run"
    assert main(["execute", "--plan", str(alone / "plan.json"), "-o", str(out), "--html"]) == 0
    assert viewer_data(out)["kind"] == "execution"
    assert (out / "execution.html").stat().st_size > 0
