"""Figures of a tuning run: best-so-far per stage and the closing square run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tuners.results import PlanResult
from uuv_envs.fileio import atomic_path

__all__ = ["plot_best_so_far", "save_run_figures"]


def plot_best_so_far(result: PlanResult) -> Figure:
    """One panel per stage: every evaluation's cost and the running best, threshold dashed."""
    n = len(result.stages)
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows), layout="constrained")
    FigureCanvasAgg(fig)
    for i, st in enumerate(result.stages):
        ax = fig.add_subplot(rows, cols, i + 1)
        log = st.env_id == "UUVSquare"
        v = np.array([e.log_cost if log else e.cost for e in st.evaluations])
        k = np.arange(1, len(v) + 1)
        crashed = np.array([e.crashed for e in st.evaluations], dtype=bool)
        ax.plot(k[~crashed], v[~crashed], ".", color="0.6", ms=3, label="evaluation")
        if crashed.any():
            ax.plot(k[crashed], v[crashed], "x", color="tab:red", ms=4, label="crashed")
        ax.step(k, np.minimum.accumulate(v), where="post", color="tab:blue", label="best so far")
        if st.cost_threshold is not None:
            thr = np.log(st.cost_threshold) if log else st.cost_threshold
            ax.axhline(thr, color="k", ls="--", lw=0.8, label="threshold")
        ax.set_yscale("linear" if log else "log")
        ax.set_xlabel("evaluation")
        ax.set_ylabel("ln eTxIAE" if log else "IAE")
        ax.set_title(f"{st.stage}: {st.n_evaluations} evals, best {st.best_cost:.4g}")
        ax.grid(alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7)
    fig.suptitle(f"{result.plan} with {result.optimizer}, seed {result.seed}")
    return fig


def save_run_figures(result: PlanResult, folder: str | Path) -> list[Path]:
    """Write ``best_so_far.png`` and, if there is a closing evaluation, ``closing_square.png``."""
    from uuv_envs import SquareTask, simulate
    from uuv_envs.plotting import save_trail

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / "best_so_far.png"]
    fig = plot_best_so_far(result)
    with atomic_path(paths[0]) as tmp:  # replaces a symlink at the target instead of writing through it
        fig.savefig(tmp, dpi=110, format="png")
    if result.closing:
        c = result.closing_of("tuned")
        task = SquareTask(max_duration_s=c.cap_s)
        ep = simulate(np.asarray(c.gains), task, record_trail=True)
        done = f"completes in {c.completion_time_s:.2f} s" if c.completed else f"does not complete in {c.cap_s:g} s"
        paths.append(
            save_trail(
                folder / "closing_square.png",
                ep.trail,
                task,
                title=f"{result.plan} / {result.optimizer} gains on the square: {done}, eTxIAE {c.cost:.3g}",
            )
        )
    return paths
