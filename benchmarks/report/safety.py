"""What each optimiser risks while it tunes, and whether it meets the specification: the safety tables and figure.

Per plan family (the staged plans, whose stages are steps; the simultaneous plans, one square
stage) two tables:

* :func:`safety_table`, per optimiser x plan: the unsafe evaluations per run (outside the vehicle's
  safety envelope, docs/constraints.md section 3; median and largest over the runs), the runs with
  none (k/n, Wilson 95 %), the share of all evaluations that were unsafe (pooled over runs; the
  evaluations of a run are not independent trials, so no interval); for a plan with a
  specification the stage thresholds reached by a feasible evaluation (pooled over stages, as the
  success table) and the runs whose final gains meet it (k/n, Wilson 95 %): for a simultaneous plan
  on its closing square flight, for a staged plan every stage's best gains;
* :func:`specification_table`, per optimiser x plan x stage of the plans with a specification:
  the first feasible evaluation (right-censored at the budget, its median exact while fewer than
  half the runs found none, ``>budget`` otherwise, with a seeded bootstrap interval), the share
  of feasible evaluations, the stage runs whose best gains are feasible, the best feasible value
  (median over runs; a run with none counts as inf) and the feasible thresholds reached.

Runs whose safety is unknown (:mod:`benchmarks.report.judging`) are counted apart and left out of
the safety figures. :func:`unsafe_figure` draws the unsafe evaluations so far against the
evaluations (the plan's stages one after another), median over seeds per optimiser, a panel per plan.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from benchmarks.report.cells import Bounds, Censored, Column, Rate, Table
from benchmarks.report.figures import _grid, _legend, _styles, _title, literal
from benchmarks.report.runs import Run, StageRun, has_specification, optimizers_of, plans_of, stage_order
from benchmarks.report.stats import censored_median, censored_median_interval

__all__ = ["FAMILIES", "family_of", "safety_table", "specification_table", "family_rows", "unsafe_figure"]

#: The plan families, each a table of its own: step stages (staged plans), one square stage (simultaneous).
FAMILIES = ("staged", "simultaneous")


def family_of(runs: Sequence[Run], plan: str) -> str:
    """``"simultaneous"`` for a plan of square stages only, else ``"staged"``."""
    envs = {st.env_id for r in runs if r.plan == plan for st in r.stages}
    return "simultaneous" if envs == {"UUVSquare"} else "staged"


def _meets(r: Run, family: str) -> bool | None:
    """Whether ``r``'s final gains meet its specification (None: unknown)."""
    if family == "simultaneous":
        return r.closing_feasible
    return all(st.best_feasible for st in r.stages)


_SAFETY = (
    Column("family", "family"), Column("vehicle", "vehicle"), Column("plan", "plan"), Column("optimizer", "optimizer"),
    Column("runs", "runs"), Column("not_judged", "runs not judged"),
    Column("unsafe_median", "unsafe evaluations per run, median", "{:.1f}"),
    Column("unsafe_max", "unsafe per run, max"), Column("none", "runs with none unsafe [95% CI]"),
    Column("unsafe_share", "unsafe share of all evaluations", "{:.3f}"), Column("evaluations", "evaluations judged"),
    Column("feasible_thresholds", "stage thresholds reached by a feasible evaluation [95% CI]"),
    Column("meets_spec", "final gains meet the specification [95% CI]"),
)


def _safety_row(family: str, plan: str, opt: str, sel: Sequence[Run]) -> list[Any]:
    judged = [r for r in sel if r.judged]
    unsafe = [int(r.n_unsafe) for r in judged]  # type: ignore[arg-type]
    n_evals = sum(r.n for r in judged)
    thresholds = meets = None
    if has_specification(sel):
        stages = [st for r in sel for st in r.stages if st.threshold is not None]
        thresholds = Rate(k=sum(st.reached for st in stages), n=len(stages)) if stages else None
        known = [m for m in (_meets(r, family) for r in sel) if m is not None]
        meets = Rate(k=sum(known), n=len(known)) if known else None
    return [family, sel[0].vehicle, plan, opt, len(sel), len(sel) - len(judged),
            float(np.median(unsafe)) if unsafe else None, max(unsafe) if unsafe else None,
            Rate(k=sum(u == 0 for u in unsafe), n=len(unsafe)) if unsafe else None,
            sum(unsafe) / n_evals if n_evals else None, n_evals if judged else None, thresholds, meets]


def _groups(runs: Sequence[Run]) -> list[tuple[str, str, str, list[Run]]]:
    """(family, plan, optimizer, runs) in the families' order, then optimiser, then plan."""
    out = []
    plans = plans_of(runs)
    for family in FAMILIES:
        mine = [p for p in plans if family_of(runs, p) == family]
        for opt in optimizers_of(runs):
            for plan in mine:
                sel = [r for r in runs if r.optimizer == opt and r.plan == plan]
                if sel:
                    out.append((family, plan, opt, sel))
    return out


def safety_table(runs: Sequence[Run]) -> Table:
    """Per plan family, optimiser and plan: the unsafe evaluations and whether the specification is met (module doc)."""
    return Table(_SAFETY, [_safety_row(*g) for g in _groups(runs)])


_SPEC = (
    Column("family", "family"), Column("vehicle", "vehicle"), Column("plan", "plan"), Column("stage", "stage"),
    Column("specification", "specification"), Column("optimizer", "optimizer"), Column("runs", "runs"),
    Column("budget", "budget"), Column("first_feasible", "first feasible evaluation, median", "{:.1f}"),
    Column("first_feasible_ci", "median 95% CI", "{:.1f}"),
    Column("feasible_share", "feasible share of evaluations", "{:.3f}"),
    Column("best_feasible", "best gains feasible [95% CI]"), Column("scale", "scale"),
    Column("best_value", "best feasible value, median", "{:.4g}"),
    Column("thresholds", "threshold reached by a feasible evaluation [95% CI]"),
)


def _spec_row(family: str, vehicle: str, plan: str, stage: str, opt: str, sts: Sequence[StageRun]) -> list[Any]:
    budget = max(st.budget for st in sts)
    first = [st.first_feasible for st in sts]
    lo, hi = censored_median_interval(first)
    best = [st.best_feasible_value for st in sts]
    n_evals = sum(st.n for st in sts)
    thr = [st for st in sts if st.threshold is not None]
    return [family, vehicle, plan, stage, "; ".join(sts[0].specification), opt, len(sts), budget,
            Censored(value=censored_median(first), budget=budget), Bounds(lo=lo, hi=hi, budget=budget),
            sum(int(np.count_nonzero(st.feasible)) for st in sts) / n_evals if n_evals else None,
            Rate(k=sum(st.best_feasible for st in sts), n=len(sts)), "ln eTxIAE" if sts[0].log_scale else "IAE",
            censored_median([v if math.isfinite(v) else None for v in best]),
            Rate(k=sum(st.reached for st in thr), n=len(thr)) if thr else None]


def specification_table(runs: Sequence[Run]) -> Table:
    """Per plan family, optimiser, plan with a specification and stage: how soon and how well it is met (module doc)."""
    rows = []
    for family, plan, opt, sel in _groups(runs):
        if not has_specification(sel):
            continue
        for stage in stage_order(runs, plan):
            sts = [st for r in sel for st in r.stages if st.stage == stage]
            if sts:
                rows.append(_spec_row(family, sel[0].vehicle, plan, stage, opt, sts))
    return Table(_SPEC, rows)


def family_rows(table: Table, family: str) -> Table:
    """The rows of ``table`` of one ``family``, without the family column."""
    j = table.index("family")
    cols = tuple(c for i, c in enumerate(table.columns) if i != j)
    return Table(cols, [tuple(v for i, v in enumerate(r) if i != j) for r in table.rows if r[j] == family])


def _run_curve(r: Run) -> np.ndarray:
    """Unsafe evaluations so far over the run's stages one after another."""
    return np.cumsum(np.concatenate([~st.safe for st in r.stages]) if r.stages else np.zeros(0, bool))


def _median_curve(curves: list[np.ndarray]) -> np.ndarray:
    """Median over runs of curves each held at its last value up to the longest (a run that stopped risks no more)."""
    length = max(len(c) for c in curves)
    m = np.array([np.concatenate([c, np.full(length - len(c), c[-1] if len(c) else 0)]) for c in curves], float)
    return np.median(m, axis=0)


def unsafe_figure(runs: Sequence[Run]) -> Figure | None:
    """Unsafe evaluations so far against evaluations, median over the judged seeds per optimiser, a panel per plan."""
    plans = [p for p in plans_of(runs) if any(r.plan == p and r.judged and r.n for r in runs)]
    if not plans:
        return None
    fig, rows, cols = _grid(len(plans), 4.2, 3.2)
    opts = optimizers_of(runs)
    styles = _styles(opts)
    axes = []
    for i, plan in enumerate(plans):
        ax = fig.add_subplot(rows, cols, i + 1)
        axes.append(ax)
        for o in opts:
            curves = [_run_curve(r) for r in runs if r.plan == plan and r.optimizer == o and r.judged and r.n]
            if curves:
                med = _median_curve(curves)
                ax.plot(np.arange(1, len(med) + 1), med, label=literal(o), **styles[o])
        ax.set_xlabel("evaluations (stages one after another)")
        ax.set_ylabel("unsafe evaluations so far")
        ax.set_title(literal(plan))
        ax.grid(alpha=0.3)
    _title(fig, "Unsafe evaluations so far (outside the safety envelope; median over seeds)")
    _legend(fig, axes, len(opts))
    return fig
