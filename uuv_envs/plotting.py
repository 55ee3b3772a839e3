"""Figures of an episode's trail, drawn as the paper's figures are (docs/model.md section 8).

Position and attitude against their references with the waypoint switches marked, and for
the square task the XY path over the diamond. Uses matplotlib's object API (no pyplot state),
so it works headless and inside ``env.render()``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from uuv_envs.fileio import atomic_path
from uuv_envs.simulation import Trail
from uuv_envs.tasks import SquareTask, StepTask, Task

__all__ = ["plot_trail", "trail_image", "save_trail"]

_LABELS = ("x [m]", "y [m]", "z [m]", "roll [deg]", "pitch [deg]", "yaw [deg]")


def plot_trail(trail: Trail | None, task: Task, *, title: str | None = None, figsize=(13.0, 7.0)) -> Figure:
    """Draw one episode.

    Parameters
    ----------
    trail : Trail or None
        The recorded time series (``record_trail=True``); None draws the references only.
    task : StepTask or SquareTask
        The task the trail comes from (waypoints, step time).
    title : str, optional
        Figure title.
    figsize : tuple of float
        Figure size, inches.

    Returns
    -------
    matplotlib.figure.Figure
        Left column: x, y, z; middle column: roll, pitch, yaw, each measured (solid) against the
        reference (dashed) with waypoint switches as dotted verticals; right: the XY path over
        the diamond (square task) or the eight thruster forces (step task).
    """
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(3, 3)
    switches = np.zeros(0)
    if trail is not None:
        switches = trail.switch_times_s[np.isfinite(trail.switch_times_s)]
    for i in range(6):
        ax = fig.add_subplot(grid[i % 3, i // 3])
        if trail is not None and len(trail.t_s):
            ax.plot(trail.t_s, trail.reference[:, i], "k--", lw=1.0, label="reference")
            ax.plot(trail.t_s, trail.measurement[:, i], color="tab:blue", lw=1.2, label="vehicle")
        for ts in switches:
            ax.axvline(ts, color="tab:gray", ls=":", lw=0.8)
        ax.set_ylabel(_LABELS[i])
        ax.grid(alpha=0.3)
        if i % 3 == 2:
            ax.set_xlabel("t [s]")
        if i == 0 and trail is not None:
            ax.legend(loc="best", fontsize=8)
    ax = fig.add_subplot(grid[:, 2])
    if isinstance(task, SquareTask):
        wp = np.vstack([np.zeros((1, 6)), task.waypoint_array])
        ax.plot(wp[:, 0], wp[:, 1], "k--", lw=1.0, label="reference")
        ax.plot(wp[1:, 0], wp[1:, 1], "ko", ms=4)
        if trail is not None and len(trail.t_s):
            ax.plot(trail.measurement[:, 0], trail.measurement[:, 1], color="tab:blue", lw=1.2, label="vehicle")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("XY path")
        ax.legend(loc="best", fontsize=8)
    else:
        if trail is not None and len(trail.t_s):
            ax.plot(trail.t_s, trail.thrust_n, lw=0.8)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("thrust [N]")
        ax.set_title("thrusters")
    ax.grid(alpha=0.3)
    if title is None and isinstance(task, StepTask):
        title = f"step of {task.dof}"
    if title:
        fig.suptitle(title)
    return fig


def trail_image(trail: Trail | None, task: Task, *, title: str | None = None, dpi: int = 80) -> np.ndarray:
    """The figure of :func:`plot_trail` as an RGB array of shape (H, W, 3), dtype uint8."""
    fig = plot_trail(trail, task, title=title)
    canvas = fig.canvas
    fig.set_dpi(dpi)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def save_trail(path: str | Path, trail: Trail | None, task: Task, *, title: str | None = None, dpi: int = 110) -> Path:
    """Save the figure of :func:`plot_trail` as a PNG file and return its path.

    The file is written atomically (:func:`uuv_envs.fileio.atomic_path`): a symbolic link at ``path``
    is replaced, not written through, and a failed write (a full disk) leaves the old file.
    """
    path = Path(path)
    fig = plot_trail(trail, task, title=title)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return path
