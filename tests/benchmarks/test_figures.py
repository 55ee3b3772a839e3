"""benchmarks.figures plot the numbers worked out by hand for the hand-made records."""

from __future__ import annotations

import numpy as np

from benchmarks import figures as F
from benchmarks import tables as T
from benchmarks.runs import load_runs
from tests.benchmarks.handmade import STAGED, records


def test_figures_plot_the_medians():
    runs = load_runs(records())
    ax = F.curves_figure(runs, STAGED).axes[0]
    lines = {ln.get_label(): ln for ln in ax.lines if not ln.get_label().startswith("_")}
    # roll best-so-far: random seeds [5, 3, 2] and [4, 4, 4] -> median [4.5, 3.5, 3]
    assert np.allclose(lines["random"].get_xdata(), [1, 2, 3])
    assert np.allclose(lines["random"].get_ydata(), [4.5, 3.5, 3.0])
    assert np.allclose(lines["cmaes"].get_ydata(), [2.8, 2.55, 2.55])
    ecdf = F.ecdf_figure(runs, STAGED).axes[0]
    steps = {ln.get_label(): ln.get_ydata() for ln in ecdf.lines}
    assert np.allclose(steps["random"], [0, 0, 0.5]) and np.allclose(steps["cmaes"], [0.5, 0.5, 0.5])
    assert F.curves_figure(runs, "no-such-plan") is None


def test_profiles_figure_reaches_the_tabled_shares():
    runs = load_runs(records())
    problems, solvers, _ = T.profile_problems(runs)
    _, _, times = T.profile_tables(runs)
    fig = F.profiles_figure(times, [p.dim for p in problems], solvers)
    data_ax = fig.axes[0]
    final = {ln.get_label(): ln.get_ydata()[-1] for ln in data_ax.lines}
    assert final == {"cmaes": 0.75, "random": 0.75}  # each solves 3 of the 4 problems at tau = 0.1
