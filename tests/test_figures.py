"""Tests of the figures command, the figure builders and the plotting helpers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flatpush import SliderPusher, example_path, path_time, trajectory_from_path
from flatpush.cli import main
from flatpush.errors import InvalidInputError
from flatpush.figures import make_figures
from flatpush.geometry import slider_outline
from flatpush.plotting import (
    LimitSpec,
    draw_polygons,
    draw_pusher,
    draw_slider,
    draw_snapshots,
    new_figure,
    plot_profiles,
    profile_axes,
    snapshot_indices,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

EXPECTED_NAMES = (
    "beta.png",
    "open_loop.png",
    "example1_paths.png",
    "example1_states.png",
    "velocity_profiles.png",
    "velocity_profiles_states.png",
    "maxent.png",
)


@pytest.fixture
def model() -> SliderPusher:
    return SliderPusher(1.0, 1.0, 0.2)


def _is_png(path: Path) -> bool:
    with open(path, "rb") as fh:
        return fh.read(8) == PNG_SIGNATURE


def test_figures_command_writes_every_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "nested" / "figs"
    assert main(["figures", "-o", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    assert [Path(p).name for p in printed] == list(EXPECTED_NAMES)
    for name in EXPECTED_NAMES:
        path = out / name
        assert path.stat().st_size > 10_000, name
        assert _is_png(path), name
    from PIL import Image

    for name in EXPECTED_NAMES:
        with Image.open(out / name) as img:
            assert img.size[0] >= 600 and img.size[1] >= 400, name


def test_make_figures_subset(tmp_path: Path) -> None:
    written = make_figures(tmp_path, names=["maxent", "beta.png"], dpi=60)
    assert [p.name for p in written] == ["beta.png", "maxent.png"]
    assert all(_is_png(p) for p in written)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["beta.png", "maxent.png"]


def test_make_figures_rejects_unknown_name(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError, match="names: expected some of"):
        make_figures(tmp_path / "out", names=["nope"])
    assert not (tmp_path / "out").exists()


def test_figures_command_on_a_file_is_an_input_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "not-a-dir"
    target.write_text("x")
    assert main(["figures", "-o", str(target), "--only", "beta"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: -o/--output: expected a directory") and str(target) in err
    assert "Traceback" not in err


def test_cli_usage_errors_and_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert "error:" in capsys.readouterr().err
    assert main(["figures", "--dpi", "many"]) == 2
    assert main(["--version"]) == 0
    assert "flatpush" in capsys.readouterr().out


def test_console_script_exit_code(tmp_path: Path) -> None:
    target = tmp_path / "file"
    target.write_text("x")
    proc = subprocess.run(
        [sys.executable, "-m", "flatpush.cli", "figures", "-o", str(target)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ")
    assert "Traceback" not in proc.stderr


def test_library_imports_do_not_load_matplotlib() -> None:
    code = "import sys, flatpush, flatpush.figures, flatpush.cli; print('matplotlib' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "False"


def test_draw_slider_is_to_scale(model: SliderPusher) -> None:
    ax = new_figure()[1][0, 0]
    poses = np.array([[0.0, 0.0, 0.3], [2.0, -1.0, -1.2]])
    draw_slider(model, poses, ax)
    drawn = np.array([p.vertices[:4] for p in ax.collections[0].get_paths()])
    assert_allclose(drawn, slider_outline(poses[:, 0], poses[:, 1], poses[:, 2], 1.0, 1.0))
    assert ax.get_aspect() == 1.0


def test_draw_pusher_radius_and_position(model: SliderPusher) -> None:
    ax = new_figure()[1][0, 0]
    state = np.array([[1.0, 2.0, 0.4, -0.1]])
    draw_pusher(model, state, ax, headings=[0.4])
    disks = ax.collections[0]
    assert_allclose(disks.get_offsets(), model.pusher_position(state))
    assert_allclose(disks.get_widths(), 2 * model.pusher_radius)  # diameters in data units


def test_draw_snapshots_uses_equidistant_times(model: SliderPusher) -> None:
    p = example_path(1)
    traj = trajectory_from_path(model, p, path_time(p), n=201)
    ax = draw_snapshots(traj, model, new_figure()[1][0, 0], n_snapshots=5)
    assert len(ax.collections[0].get_paths()) == 5
    assert snapshot_indices(traj.t, 5).tolist() == [0, 50, 100, 150, 200]


def test_snapshot_indices_rejects_empty() -> None:
    with pytest.raises(InvalidInputError, match="non-empty 1-D array"):
        snapshot_indices([], 3)


def test_plot_profiles_limits_drawn_once(model: SliderPusher) -> None:
    p = example_path(2)
    traj = trajectory_from_path(model, p, path_time(p), n=101)
    fig, _ = new_figure(0)
    axes = profile_axes(fig)
    limits: dict[str, LimitSpec] = {"v_p": 1.5, "omega_p": 5.0, "v_n": (0.0, None)}
    plot_profiles(traj, model, limits, axes, label="a")
    plot_profiles(traj, model, limits, axes, label="b")
    levels = {
        name: sorted(
            float(np.asarray(line.get_ydata())[0]) for line in ax.lines if line.get_gid() == "flatpush-limit"
        )
        for name, ax in axes.items()
    }
    assert all(len([ln for ln in ax.lines if ln.get_gid() is None]) == 2 for ax in axes.values())
    assert levels["c"] == [-0.5, 0.5]
    assert levels["v_p"] == [-1.5, 1.5]
    assert levels["v_n"] == [0.0]
    assert levels["theta_s"] == []
    assert axes["omega_p"].get_ylabel() == r"$\omega_p$ [rad/s]"
    legend = axes["theta_s"].get_legend()
    assert legend is not None
    assert [t.get_text() for t in legend.get_texts()] == ["a", "b", "limit"]


def test_plot_profiles_validation(model: SliderPusher) -> None:
    p = example_path(1)
    traj = trajectory_from_path(model, p, path_time(p), n=11)
    fig, _ = new_figure(0)
    axes = profile_axes(fig)
    with pytest.raises(InvalidInputError, match="limits: expected names from"):
        plot_profiles(traj, model, {"speed": 1.0}, axes)
    with pytest.raises(InvalidInputError, match=r"limits\['v_p'\]: expected a bound >= 0"):
        plot_profiles(traj, model, {"v_p": -1.0}, axes)
    with pytest.raises(InvalidInputError, match=r"limits\['v_p'\]: expected lo <= hi"):
        plot_profiles(traj, model, {"v_p": (2.0, 1.0)}, axes)
    with pytest.raises(InvalidInputError, match="axes: expected 7 Axes"):
        plot_profiles(traj, model, None, [axes["c"]])
    with pytest.raises(InvalidInputError, match="quantities: expected names from"):
        profile_axes(fig, ["nope"], [])


def test_draw_polygons_accepts_arrays_and_rejects_bad_shapes() -> None:
    ax = draw_polygons([np.array([[0, 0], [1, 0], [0, 1]])], new_figure()[1][0, 0])
    assert len(ax.collections) == 1
    with pytest.raises(InvalidInputError, match=r"polygons\[0\]: expected vertices"):
        draw_polygons([[(0, 0), (1, 1)]], ax)
