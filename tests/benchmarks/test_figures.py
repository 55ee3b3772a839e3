"""benchmarks.report.figures plot the numbers worked out by hand for the hand-made records."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.report import figures as F
from benchmarks.report import tables as T
from benchmarks.report.runs import load_runs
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


def _many_runs(n_opt: int):
    from tests.benchmarks.handmade import SIMULT, E, make_record

    rng = np.random.default_rng(0)
    recs = []
    for i in range(n_opt):
        for s in range(2):
            recs.append(make_record(STAGED, f"opt-{i:02d}", s, list(rng.uniform(1.5, 6, 3)), (60.0, True, 50.0)))
            recs.append(make_record(SIMULT, f"opt-{i:02d}", s, [E(v) for v in rng.uniform(60, 120, 2)], (90.0, True, 100.0)))
    return load_runs(recs)


def _inside(fig, artist) -> bool:
    fig.canvas.draw()
    box, page = artist.get_window_extent(), fig.bbox
    return page.x0 - 1 <= box.x0 and box.x1 <= page.x1 + 1 and page.y0 - 1 <= box.y0 and box.y1 <= page.y1 + 1


@pytest.mark.slow
def test_forty_optimisers_get_forty_distinct_lines_and_a_legend_outside_the_panels():
    runs = _many_runs(40)
    for plan in ("paper-staged", "paper-simultaneous"):
        for fig in (F.curves_figure(runs, plan), F.ecdf_figure(runs, plan)):
            (ax,) = fig.axes
            styles = {(line.get_color(), line.get_linestyle()) for line in ax.get_lines() if line.get_label().startswith("opt-")}
            assert len(styles) == 40
            assert ax.get_legend() is None and len(fig.legends) == 1
            (legend,) = fig.legends
            assert len(legend.get_texts()) == 40 and _inside(fig, legend)
            fig.canvas.draw()
            assert not legend.get_window_extent().overlaps(ax.get_window_extent())
            assert _inside(fig, fig._suptitle)


def test_a_few_optimisers_keep_the_colour_cycle_and_the_legend_in_the_first_panel():
    runs = load_runs(records())
    fig = F.curves_figure(runs, STAGED)
    assert fig.axes[0].get_legend() is not None and fig.legends == []
    assert {line.get_linestyle() for line in fig.axes[0].get_lines() if line.get_label() in ("random", "cmaes")} == {"-"}


def test_the_title_of_a_one_panel_figure_fits_in_it():
    fig = F.curves_figure(load_runs(records()), "paper-simultaneous", x="wall time")
    assert len(fig.axes) == 1 and _inside(fig, fig._suptitle)


def test_a_name_with_a_dollar_sign_is_drawn_as_written():
    """Names are data: a pair of '$' in an optimiser name would start matplotlib's mathtext and fail the save."""
    import io

    from tests.benchmarks.handmade import make_record

    name = "my$\\frac$opt"  # paired dollars: mathtext, and \frac without arguments does not parse
    recs = [make_record(STAGED, o, s, [3.0 + s, 2.5, 2.0], (60.0, True, 50.0)) for o in (name, "random") for s in range(2)]
    runs = load_runs(recs)
    figures = [F.curves_figure(runs, STAGED), F.ecdf_figure(runs, STAGED)]
    opts, rate = T.winrate(runs)
    figures.append(F.winrate_figure(opts, rate))
    problems, solvers, _ = T.profile_problems(runs)
    _, _, times = T.profile_tables(runs)
    figures.append(F.profiles_figure(times, [p.dim for p in problems], solvers))
    for fig in figures:
        fig.savefig(io.BytesIO(), format="png")
        texts = [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]
        assert any(name in t.replace("\\$", "$") for t in texts)
