"""The report's figures: best-so-far curves, ECDFs, win rates, data and performance profiles.

Each function returns a matplotlib :class:`~matplotlib.figure.Figure` (Agg canvas, no pyplot
state) or None when there is nothing to draw.

Up to ten optimisers take the colour cycle and a legend in the first panel. More (``--optimizers
all`` is about 40) take a colour x line-style each (ten colours, four styles: 40 distinct lines) and
one legend outside the panels, in columns, the figure widened to hold it. Figure titles are wrapped
to the figure's width.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter, ScalarFormatter

from benchmarks.report.profiles import data_profile, performance_profile
from benchmarks.report.runs import Run, StageRun, optimizers_of, stage_order, stage_problems

__all__ = ["curves_figure", "ecdf_figure", "winrate_figure", "profiles_figure", "literal"]


#: Optimisers a figure shows with the colour cycle and an in-panel legend.
INLINE_LEGEND_MAX = 10
_COLOURS = tuple(f"C{i}" for i in range(10))
_LINESTYLES = ("-", "--", ":", "-.")
#: Entries per column of a legend outside the panels.
_LEGEND_ROWS = 20
#: Width of one column of an outside legend, inches (names such as 'nevergrad:PortfolioDiscreteOnePlusOne').
_LEGEND_COLUMN_IN = 2.4
#: Characters of a wrapped figure title per inch of figure width (the suptitle's large font).
_TITLE_CHARS_PER_IN = 10


def _styles(names: Sequence[str]) -> dict[str, dict[str, str]]:
    """Line keywords per name: none (the colour cycle) for few names, else a colour x line style each."""
    if len(names) <= INLINE_LEGEND_MAX:
        return {n: {} for n in names}
    return {n: {"color": _COLOURS[i % len(_COLOURS)], "ls": _LINESTYLES[(i // len(_COLOURS)) % len(_LINESTYLES)]}
            for i, n in enumerate(names)}


def literal(name: str) -> str:
    """A name as literal figure text: a ``$`` would start matplotlib's mathtext (names are data)."""
    return str(name).replace("$", r"\$")


def _legend(fig: Figure, axes: list, n: int) -> None:
    """The first panel's legend for few entries; else one legend right of the panels, in columns."""
    if not axes:
        return
    if n <= INLINE_LEGEND_MAX:
        axes[0].legend(fontsize=7)
        return
    handles: dict[str, object] = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    ncols = math.ceil(len(handles) / _LEGEND_ROWS)
    w, h = fig.get_size_inches()
    # tall enough for the legend's rows below the (wrapped) title, which stays above the panels
    fig.set_size_inches(w + ncols * _LEGEND_COLUMN_IN, max(h, 0.17 * min(len(handles), _LEGEND_ROWS) + 1.4))
    fig.legend(list(handles.values()), list(handles), loc="outside right lower", ncols=ncols, fontsize=7)


def _title(fig: Figure, text: str) -> None:
    """``fig.suptitle`` wrapped to the figure's width (a one-panel figure is 4.2 in wide); before :func:`_legend`."""
    width = max(30, int(fig.get_size_inches()[0] * _TITLE_CHARS_PER_IN))
    fig.suptitle(textwrap.fill(text, width))


def _plain_log_ticks(ax) -> None:
    """Log axes labelled 1, 10, 100 rather than 10^0, 10^1, 10^2 (and no minor labels)."""
    for axis in (ax.xaxis, ax.yaxis):
        if axis.get_scale() == "log":
            axis.set_major_formatter(ScalarFormatter())
            axis.set_minor_formatter(NullFormatter())


def _band(curves: list[np.ndarray], length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Median and IQR of best-so-far curves, each held at its last value up to ``length``."""
    m = np.array([np.concatenate([c, np.full(length - len(c), c[-1])]) if len(c) else np.full(length, np.nan)
                  for c in curves])
    return np.nanmedian(m, 0), np.nanpercentile(m, 25, 0), np.nanpercentile(m, 75, 0)


def _grid(n: int, w: float, h: float) -> tuple[Figure, int, int]:
    cols = min(3, n)
    rows = int(math.ceil(n / cols))
    fig = Figure(figsize=(w * cols, h * rows), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, rows, cols


def curves_figure(runs: list[Run], plan: str, *, x: str = "evaluations") -> Figure | None:
    """Best-so-far per stage of ``plan``: median and IQR over seeds, one line per optimiser."""
    stages = stage_order(runs, plan)
    if not stages:
        return None
    problems = stage_problems(runs)
    fig, rows, cols = _grid(len(stages), 4.2, 3.2)
    opts = optimizers_of(runs)
    styles = _styles(opts)
    axes = []
    for i, stage in enumerate(stages):
        ax = fig.add_subplot(rows, cols, i + 1)
        axes.append(ax)
        by_opt = problems[(plan, stage)]
        first: StageRun = next(iter(by_opt.values()))[0]
        for o in opts:
            sts = by_opt.get(o)
            if not sts:
                continue
            length = max(st.budget for st in sts)
            med, lo, hi = _band([st.curve for st in sts], length)
            if x == "evaluations":
                xs = np.arange(1, length + 1)
            else:
                xs = np.median(np.array([np.concatenate([st.time, np.full(length - st.n, st.time[-1])]) for st in sts]), 0)
            (line,) = ax.plot(xs, med, label=literal(o), **styles[o])
            ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
        if first.threshold is not None:
            ax.axhline(first.threshold, color="k", ls="--", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlabel("evaluations" if x == "evaluations" else "wall time [s]")
        if not first.log_scale:
            ax.set_yscale("log")
        ax.set_ylabel("best ln eTxIAE" if first.log_scale else "best IAE")
        ax.set_title(literal(stage))
        ax.grid(alpha=0.3)
        _plain_log_ticks(ax)
    _title(fig, f"{literal(plan)}: best so far (median, IQR over seeds) against {x}")
    _legend(fig, axes, len(opts))
    return fig


def ecdf_figure(runs: list[Run], plan: str) -> Figure | None:
    """ECDF of evaluations to reach each stage's threshold (unreached runs never count)."""
    stages = stage_order(runs, plan)
    if not stages:
        return None
    problems = stage_problems(runs)
    fig, rows, cols = _grid(len(stages), 4.2, 3.0)
    opts = optimizers_of(runs)
    styles = _styles(opts)
    axes = []
    for i, stage in enumerate(stages):
        ax = fig.add_subplot(rows, cols, i + 1)
        axes.append(ax)
        for o in opts:
            sts = problems[(plan, stage)].get(o)
            if not sts:
                continue
            k = np.arange(1, max(st.budget for st in sts) + 1)
            hits = np.array([st.evals_to_target or np.inf for st in sts])
            ax.step(k, (hits[None, :] <= k[:, None]).mean(1), where="post", label=literal(o), **styles[o])
        ax.set_xscale("log")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("evaluations")
        ax.set_ylabel("share of runs at threshold")
        ax.set_title(literal(stage))
        ax.grid(alpha=0.3)
        _plain_log_ticks(ax)
    _title(fig, f"{literal(plan)}: evaluations to reach the paper's thresholds (ECDF over seeds)")
    _legend(fig, axes, len(opts))
    return fig


def winrate_figure(opts: list[str], rate: np.ndarray) -> Figure:
    """Heat map of the win-rate matrix (row over column).

    Up to :data:`INLINE_LEGEND_MAX` optimisers get large cells with their rates written in; more get
    small cells, colour only (the numbers are in ``winrate.csv``), so that 40 names stay legible.
    """
    n = len(opts)
    few = n <= INLINE_LEGEND_MAX
    cell = 1.1 if few else 0.32
    fig = Figure(figsize=(cell * n + 3.5, cell * n + 2.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    im = ax.imshow(rate, vmin=0, vmax=1, cmap="RdBu")
    size = 9 if few else 7
    labels = [literal(o) for o in opts]
    ax.set_xticks(range(n), labels, rotation=30 if few else 90, ha="right" if few else "center", fontsize=size)
    ax.set_yticks(range(n), labels, fontsize=size)
    if few:
        for i in range(n):
            for j in range(n):
                if i != j and np.isfinite(rate[i, j]):
                    ax.text(j, i, f"{rate[i, j]:.2f}", ha="center", va="center", fontsize=8)
    ax.set_title("win rate of row over column")
    fig.colorbar(im, ax=ax, shrink=0.8)
    return fig


def profiles_figure(times: dict[float, np.ndarray], dims: Sequence[int], solvers: list[str]) -> Figure | None:
    """Data profiles (top) and performance profiles (bottom), one column per tolerance tau."""
    taus = [tau for tau, t in times.items() if t.shape[0]]
    if not taus:
        return None
    fig = Figure(figsize=(4.4 * len(taus), 6.4), layout="constrained")
    FigureCanvasAgg(fig)
    n_p = next(iter(times.values())).shape[0]
    styles = _styles(solvers)
    axes = []
    for c, tau in enumerate(taus):
        t = times[tau]
        finite = t[np.isfinite(t)]
        units = t / (np.asarray(dims, float)[:, None] + 1.0)
        amax = float(units[np.isfinite(units)].max()) * 1.05 if finite.size else 2.0
        alphas = np.geomspace(0.1, max(amax, 2.0), 200)
        ax = fig.add_subplot(2, len(taus), c + 1)
        axes.append(ax)
        d = data_profile(t, dims, alphas)
        for j, s in enumerate(solvers):
            ax.step(alphas, d[:, j], where="post", label=literal(s), **styles[s])
        ax.set_xscale("log")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("evaluations / (d + 1)")
        ax.set_ylabel("share of problems solved")
        ax.set_title(f"data profile, tau = {tau:g}")
        ax.grid(alpha=0.3)
        _plain_log_ticks(ax)
        ax = fig.add_subplot(2, len(taus), len(taus) + c + 1)
        best = t.min(axis=1)
        rmax = float(np.nanmax(np.where(np.isfinite(t), t / best[:, None], np.nan))) if finite.size else 2.0
        ratios = np.geomspace(1.0, max(2.0, rmax * 1.05), 200)
        rho = performance_profile(t, ratios)
        for j, s in enumerate(solvers):
            ax.step(ratios, rho[:, j], where="post", label=literal(s), **styles[s])
        ax.set_xscale("log", base=2)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("evaluations / fastest solver's")
        ax.set_ylabel("share of problems")
        ax.set_title(f"performance profile, tau = {tau:g}")
        ax.grid(alpha=0.3)
        _plain_log_ticks(ax)
    _title(fig, f"Moré-Wild profiles over {n_p} stage problems (plan x stage x seed)")
    _legend(fig, axes[:1] if len(solvers) <= INLINE_LEGEND_MAX else axes, len(solvers))
    return fig
