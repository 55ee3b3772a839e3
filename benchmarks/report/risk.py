"""Tests on what a tuning campaign risks: unsafe evaluations, staged against simultaneous and optimiser against optimiser.

The cost verdicts (:mod:`benchmarks.report.comparison`) ask which plan and optimiser tune better;
these ask which fly fewer unsafe evaluations (outside the vehicle's safety envelope,
docs/constraints.md section 3) on the way. The sample is a run's count of unsafe evaluations;
seeds are independent runs, so the two-sided Wilcoxon-Mann-Whitney test of
:func:`benchmarks.report.stats.rank_sum` applies, with its exact permutation p-value
(``method="permutation"``): counts tie often (at 0 above all), and the normal approximation
would call ten runs of 0 against one run of 1 significant (p 0.004; the permutation p is 1/11).

* :func:`risk_comparisons`: per vehicle and optimiser, each staged plan against each square plan
  of the same kind (both with a specification or both without; both full-budget or neither), on
  two bases: the **whole campaign** (every evaluation each run flew, at its own budget) and
  **equal counts** (each run's first ``k`` evaluations, ``k`` the staged plan's whole budget as
  run: a staged run that stopped early at its thresholds counts all it flew).
* :func:`risk_leaders_table`: per vehicle and plan, the optimisers ranked by their median unsafe
  count, each tested against the one with the fewest (no correction for the multiple tests; the
  p-values are for reading one row, not for a family-wise claim).

Runs not judged (:mod:`benchmarks.report.judging`) are left out of both.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from benchmarks.report.cells import Column, Estimate, Table
from benchmarks.report.comparison import ALPHA, rank_sum_cells
from benchmarks.report.runs import Run, has_specification, optimizers_of, plans_of, vehicles_of
from benchmarks.report.safety import family_of
from benchmarks.report.stats import RankSum, rank_sum

__all__ = ["WHOLE", "RiskComparison", "risk_comparisons", "risk_comparison_table", "risk_verdict_table",
           "risk_leaders_table"]

#: The whole-campaign basis.
WHOLE = "whole campaign"


@dataclass(frozen=True, kw_only=True)
class RiskComparison:
    """One vehicle's staged plan against one square plan, for one optimiser, on unsafe evaluations per run.

    ``count`` is the evaluation count of an equal-count comparison, None for the whole campaign.
    """

    vehicle: str
    optimizer: str
    staged_plan: str
    other_plan: str
    count: int | None
    test: RankSum

    @property
    def basis_label(self) -> str:
        return WHOLE if self.count is None else f"equal counts (first {self.count} evaluations)"

    @property
    def side(self) -> str:
        """``'staged'`` (fewer unsafe), ``'other'`` or ``'alike'``, at :data:`ALPHA`, from the test itself."""
        t = self.test
        if not t.p_value < ALPHA:
            return "alike"
        return "staged" if t.a_better > 0.5 else "other"


def _unsafe(r: Run, first: int | None = None) -> int:
    """Unsafe evaluations of ``r`` (judged), over its stages one after another, within its first ``first``."""
    flags = np.concatenate([~np.asarray(st.safe, bool) for st in r.stages]) if r.stages else np.zeros(0, bool)
    return int(np.count_nonzero(flags if first is None else flags[:first]))


def _kind(runs: Sequence[Run], plan: str) -> tuple[bool, bool]:
    """(has a specification, is a full-budget plan) of ``plan``."""
    from tuners.plans.model import FULL_BUDGET_SUFFIX

    return has_specification(runs, plan), plan.endswith(FULL_BUDGET_SUFFIX)


def risk_comparisons(runs: Sequence[Run]) -> list[RiskComparison]:
    """Staged against simultaneous plans on unsafe evaluations per run (module doc), judged runs only."""
    judged = [r for r in runs if r.judged]
    out = []
    for vehicle in vehicles_of(judged):
        mine = [r for r in judged if r.vehicle == vehicle]
        plans = plans_of(mine)
        staged = [p for p in plans if family_of(mine, p) == "staged"]
        squares = [p for p in plans if family_of(mine, p) == "simultaneous"]
        for opt in optimizers_of(mine):
            for sp in staged:
                a_runs = [r for r in mine if r.plan == sp and r.optimizer == opt]
                for sq in squares:
                    b_runs = [r for r in mine if r.plan == sq and r.optimizer == opt]
                    if not a_runs or not b_runs or _kind(mine, sp) != _kind(mine, sq):
                        continue
                    k = max(sum(st.budget for st in r.stages) for r in a_runs)
                    for count in (None, k):
                        a = [_unsafe(r, count) for r in a_runs]
                        b = [_unsafe(r, count) for r in b_runs]
                        out.append(RiskComparison(vehicle=vehicle, optimizer=opt, staged_plan=sp, other_plan=sq,
                                                  count=count, test=rank_sum(a, b, method="permutation")))
    return out


_COMPARISON = (
    Column("vehicle", "vehicle"), Column("optimizer", "optimizer"), Column("staged_plan", "staged plan"),
    Column("other_plan", "other plan"), Column("basis", "basis"), Column("n_staged", "n staged"),
    Column("n_other", "n other"), Column("staged_median", "staged median unsafe per run", "{:.1f}"),
    Column("other_median", "other median unsafe per run", "{:.1f}"),
    Column("shift", "shift (staged - other) [95% CI]", "{:.1f}"),
    Column("staged_fewer", "P(staged fewer) [95% CI]", "{:.2f}"), Column("p_value", "p-value", "{:.3g}"),
)


def risk_comparison_table(comps: Sequence[RiskComparison]) -> Table:
    """The comparisons as a table, one row each."""
    rows = [[c.vehicle, c.optimizer, c.staged_plan, c.other_plan, c.basis_label, *rank_sum_cells(c.test),
             c.test.p_value] for c in comps]
    return Table(_COMPARISON, rows)


def _names(cs: Sequence[RiskComparison]) -> str | None:
    return ", ".join(f"{c.optimizer} (p {c.test.p_value:.2g})" for c in cs) or None


def risk_verdict_table(comps: Sequence[RiskComparison]) -> Table:
    """Per vehicle, staged plan, other plan and basis: the optimisers for which each side flies fewer unsafe evaluations."""
    groups: dict[tuple[str, str, str, str], list[RiskComparison]] = {}
    for c in comps:
        groups.setdefault((c.vehicle, c.staged_plan, c.other_plan, c.basis_label), []).append(c)
    cols = (Column("vehicle", "vehicle"), Column("staged_plan", "staged plan"), Column("other_plan", "other plan"),
            Column("basis", "basis"), Column("staged", "staged fewer unsafe"), Column("alike", "alike"),
            Column("other", "other fewer unsafe"))
    rows = [[v, s, o, b, *(_names([c for c in cs if c.side == side]) for side in ("staged", "alike", "other"))]
            for (v, s, o, b), cs in groups.items()]
    return Table(cols, rows)


def risk_leaders_table(runs: Sequence[Run]) -> Table:
    """Per vehicle and plan, optimisers by median unsafe evaluations per run, each tested against the fewest."""
    cols = (Column("vehicle", "vehicle"), Column("plan", "plan"), Column("rank", "rank"),
            Column("optimizer", "optimizer"), Column("runs", "runs"),
            Column("median", "unsafe per run, median", "{:.1f}"), Column("mean", "mean", "{:.1f}"),
            Column("leader_fewer", "P(leader fewer) [95% CI]", "{:.2f}"), Column("p_value", "p against the leader", "{:.3g}"))
    rows: list[list[Any]] = []
    judged = [r for r in runs if r.judged]
    for vehicle in vehicles_of(judged):
        mine = [r for r in judged if r.vehicle == vehicle]
        for plan in plans_of(mine):
            counts = {o: [_unsafe(r) for r in mine if r.plan == plan and r.optimizer == o] for o in optimizers_of(mine)}
            ranked = sorted(((float(np.median(v)), float(np.mean(v)), o) for o, v in counts.items() if v))
            if not ranked:
                continue
            lead = counts[ranked[0][2]]
            for i, (med, mean, o) in enumerate(ranked, 1):
                t = rank_sum(lead, counts[o], method="permutation") if i > 1 else None
                rows.append([vehicle, plan, i, o, len(counts[o]), med, mean,
                             Estimate(value=t.a_better, lo=t.a_better_ci[0], hi=t.a_better_ci[1]) if t else None,
                             t.p_value if t else None])
    return Table(cols, rows)
