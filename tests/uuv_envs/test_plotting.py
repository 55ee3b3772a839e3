"""Figures of an episode's trail."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from uuv_envs import MANUAL_GAINS, SquareTask, StepTask, simulate
from uuv_envs.plotting import plot_trail, save_trail, trail_image


@pytest.fixture(scope="module")
def square_episode():
    task = SquareTask(max_duration_s=60.0)
    return task, simulate(MANUAL_GAINS, task, record_trail=True)


def test_plot_trail_square(square_episode):
    task, ep = square_episode
    fig = plot_trail(ep.trail, task, title="square")
    assert isinstance(fig, Figure)
    axes = fig.get_axes()
    assert len(axes) == 7
    assert [a.get_ylabel() for a in axes[:6]] == ["x [m]", "y [m]", "z [m]", "roll [deg]", "pitch [deg]", "yaw [deg]"]
    xy = axes[6]
    assert xy.get_title() == "XY path"
    # the XY panel holds the diamond and the vehicle's path
    lines = {ln.get_label(): ln for ln in xy.get_lines()}
    assert np.array_equal(lines["vehicle"].get_xdata(), ep.trail.measurement[:, 0])
    ref = lines["reference"]
    assert np.allclose(ref.get_xdata(), np.r_[0.0, task.waypoint_array[:, 0]])
    # one dotted vertical per waypoint reached, on each time axis
    n_switch = ep.waypoints_reached
    assert n_switch >= 1
    assert len(axes[0].get_lines()) == 2 + n_switch
    assert fig.get_suptitle() == "square"


def test_plot_trail_step_and_without_trail():
    task = StepTask(dof="pitch", duration_s=3.0)
    ep = simulate(MANUAL_GAINS, task, record_trail=True)
    fig = plot_trail(ep.trail, task)
    axes = fig.get_axes()
    assert len(axes) == 7 and axes[6].get_title() == "thrusters"
    assert len(axes[6].get_lines()) == 8
    assert fig.get_suptitle() == "step of pitch"
    empty = plot_trail(None, task)
    assert len(empty.get_axes()) == 7 and all(len(a.get_lines()) == 0 for a in empty.get_axes())
    sq = plot_trail(None, SquareTask())
    assert len(sq.get_axes()[6].get_lines()) == 2  # the diamond and its waypoints


@pytest.mark.slow
def test_trail_image(square_episode):
    task, ep = square_episode
    img = trail_image(ep.trail, task)
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape == (7 * 80, 13 * 80, 3)
    assert img.min() < 100 and img.max() == 255  # drawn on white
    small = trail_image(ep.trail, task, dpi=40)
    assert small.shape == (7 * 40, 13 * 40, 3)
    assert trail_image(None, task).shape == img.shape


def test_save_trail(tmp_path, square_episode):
    task, ep = square_episode
    path = save_trail(tmp_path / "sub" / "square.png", ep.trail, task, title="t", dpi=50)
    assert path.exists() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plotting_is_reachable_from_the_package_without_its_own_import():
    """``uuv_envs.plotting.save_trail`` needed ``import uuv_envs.plotting`` first."""
    import subprocess
    import sys

    code = "import uuv_envs, sys; f = uuv_envs.plotting.save_trail; print(callable(f), 'matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "True"]
    lazy = subprocess.run(
        [sys.executable, "-c", "import uuv_envs, sys; print('matplotlib' in sys.modules)"], capture_output=True, text=True
    )
    assert lazy.stdout.strip() == "False"  # matplotlib is loaded only when plotting is used


def test_save_trail_replaces_a_symlink_instead_of_writing_through_it(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("not yours")
    target = tmp_path / "run" / "trail.png"
    target.parent.mkdir()
    target.symlink_to(outside)
    save_trail(target, None, StepTask(dof="yaw"))
    assert outside.read_text() == "not yours"
    assert not target.is_symlink() and target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_save_trail_on_a_full_disk_keeps_the_old_file_and_leaves_no_temporary_file(tmp_path, monkeypatch):
    import errno

    target = tmp_path / "trail.png"
    target.write_bytes(b"old")

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", full)
    with pytest.raises(OSError, match="No space"):
        save_trail(target, None, StepTask(dof="yaw"))
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trail.png"]
