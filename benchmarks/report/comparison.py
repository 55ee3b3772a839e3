"""Staged against simultaneous, per vehicle: the rank-sum tests of the closing flights, the verdict, the leaders.

:func:`comparisons` returns :class:`Comparison` objects, each holding its
:class:`~benchmarks.report.stats.RankSum` result; :func:`comparison_table` shows them and
:func:`verdict` decides from them (the p-value and the medians themselves, never their printed
digits). :func:`leaders_table` ranks the optimisers on each plan and :func:`square_table` gives
the square plans' own figures (completing gains, thresholds, closing).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from benchmarks.report.cells import Column, Estimate, Pair, Rate, Table
from benchmarks.report.flights import Flight, Flights, flight_for
from benchmarks.report.runs import Run, has_specification, optimizers_of, plans_of, vehicles_of
from benchmarks.report.stats import RankSum, censored_median, censored_median_interval, rank_sum
from benchmarks.report.tables import median_estimate
from uuv_envs.gains import DOFS

__all__ = ["Comparison", "comparisons", "comparison_table", "equal_count_flights", "Verdict", "verdict", "verdict_table",
           "leaders_table", "square_table", "rank_sum_cells", "OWN_BUDGETS", "EQUAL_COUNTS", "ALPHA"]

#: The two comparison bases.
OWN_BUDGETS, EQUAL_COUNTS = "own budgets", "equal counts"
#: The significance level of the verdict (two-sided).
ALPHA = 0.05


def _square_plans(runs: list[Run]) -> list[str]:
    """Plans present whose stages are one square stage (the simultaneous plans and their variants)."""
    return [p for p in plans_of(runs)
            if {st.env_id for r in runs if r.plan == p for st in r.stages} == {"UUVSquare"}]


def _runs_to_budget(runs: list[Run], plan: str) -> bool:
    """True if ``plan``'s runs have no threshold at all: every one ran its whole budget, as a full-budget run does."""
    return all(st.cost_threshold is None for r in runs if r.plan == plan for st in r.result.stages)


def _closing_values(runs: list[Run]) -> list[float]:
    return [r.tuned.log_cost for r in runs if r.tuned is not None]


def _best_by(r: Run, k: int) -> tuple[int, bool]:
    """The index of ``r``'s best square evaluation within its first ``k``, and whether that is its final best."""
    st = r.result.stages[0]
    evs = st.evaluations[:k]
    i = min(range(len(evs)), key=lambda j: (evs[j].log_cost, j))
    return i, i == st.best_index


def _reflight(r: Run, k: int) -> Flight | None:
    """The closing flight that gives ``r``'s value at ``k`` evaluations, when the record does not hold it."""
    st = r.result.stages[0]
    if not st.evaluations[:k] or r.tuned is None:
        return None
    i, final = _best_by(r, k)
    if final or st.evaluations[i].completed or tuple(st.loops) != DOFS:
        return None
    return flight_for(r, st.evaluations[i].gains, "equal count", r.tuned.cap_s)


def _closing_at_count(runs: list[Run], k: int, flights: Flights) -> tuple[list[float], int]:
    """The closing ln eTxIAE of each square run's best gains after ``k`` evaluations, and how many had to be left out.

    On the closing flight's scale, so that it stands beside the staged plan's closing: the run's own
    closing when its best by ``k`` is its final best; the tuning value when those gains completed
    the square within the tuning cap (the episode ends at completion, so the value is the closing
    flight's, bit for bit); otherwise the closing flight of those gains from ``flights``
    (:mod:`benchmarks.report.flights`; an unfinished square's value at the 100 s tuning cap is far below
    its closing value and would favour the simultaneous plan). A run whose flight is not there (its
    vehicle's content not recorded or changed, a square stage that tunes fewer than 18 gains) is left out.
    """
    out, left_out = [], 0
    for r in runs:
        st = r.result.stages[0]
        if not st.evaluations[:k] or r.tuned is None:
            continue
        i, final = _best_by(r, k)
        if final:
            out.append(float(r.tuned.log_cost))
        elif st.evaluations[i].completed:
            out.append(float(st.evaluations[i].log_cost))
        else:
            c = flights.get(_reflight(r, k))
            if c is None:
                left_out += 1
            else:
                out.append(float(c.log_cost))
    return out, left_out


@dataclass(frozen=True, kw_only=True)
class Comparison:
    """One vehicle's staged plan against one square plan, for one optimiser, on one basis.

    ``count`` is the evaluation count of an equal-count comparison (the staged plan's whole
    budget as run), None on own budgets; ``left_out`` the square runs that could not be valued
    at that count (:func:`_closing_at_count`).
    """

    vehicle: str
    optimizer: str
    staged_plan: str
    other_plan: str
    basis: str
    count: int | None
    test: RankSum
    evaluations: tuple[float, float]
    wall_s: tuple[float, float]
    left_out: int = 0

    @property
    def basis_label(self) -> str:
        return f"equal counts ({self.count} evaluations)" if self.count is not None else "own budgets (closing flight)"

    @property
    def side(self) -> str:
        """``'staged'``, ``'other'`` or ``'alike'``: who is better at :data:`ALPHA`, from the test itself."""
        t = self.test
        if not t.p_value < ALPHA or t.median_a == t.median_b:
            return "alike"
        return "staged" if t.median_a < t.median_b else "other"


def _staged_plans(runs: list[Run]) -> list[tuple[str | None, str | None]]:
    """The staged plans of one vehicle's runs (``<prefix>-staged``, ``<prefix>-staged-spec``), each with its full-budget plan.

    Each item: (the plan as run, or None; its full-budget runs' plan, or None).
    """
    from tuners.plans.model import FULL_BUDGET_SUFFIX

    names = {r.plan for r in runs}
    bases = {n.removesuffix(FULL_BUDGET_SUFFIX) for n in names}
    staged = sorted(p for p in bases if p.split(" [", 1)[0].endswith(("-staged", "-staged-spec")))
    return [((p if p in names else None), (p + FULL_BUDGET_SUFFIX if p + FULL_BUDGET_SUFFIX in names else None))
            for p in staged]


def _whole_budget(runs: list[Run]) -> int:
    """The staged plan's whole budget as run (the sum of its stages' budgets; the largest if runs differ)."""
    return max(sum(st.budget for st in r.stages) for r in runs)


def _pairs(runs: list[Run]):
    """Per vehicle, staged plan, optimiser and square plan of the staged plan's kind (with or without a
    specification): (staged runs, other runs, basis, count) to compare."""
    for vehicle in vehicles_of(runs):
        of_vehicle = [r for r in runs if r.vehicle == vehicle]
        for own, full in _staged_plans(of_vehicle):
            spec = has_specification(of_vehicle, own or full)
            squares = [sq for sq in _square_plans(of_vehicle) if has_specification(of_vehicle, sq) == spec]
            yield from _plan_pairs(vehicle, of_vehicle, own, full, squares)


def _plan_pairs(vehicle: str, of_vehicle: list[Run], own: str | None, full: str | None, squares: list[str]):
    """:func:`_pairs` of one staged plan (and its full-budget runs) against the square plans of its kind."""
    from tuners.plans.model import FULL_BUDGET_SUFFIX

    for opt in optimizers_of(of_vehicle):
        mine = [r for r in of_vehicle if r.optimizer == opt]
        staged = [r for r in mine if r.plan == own and r.tuned is not None]
        staged_full = [r for r in mine if r.plan == full and r.tuned is not None]
        for sq in squares:
            other = [r for r in mine if r.plan == sq]
            as_full = sq.endswith(FULL_BUDGET_SUFFIX) or (
                _runs_to_budget(other, sq) and sq + FULL_BUDGET_SUFFIX not in squares)
            if staged_full and other and as_full:
                yield vehicle, opt, staged_full, other, EQUAL_COUNTS, _whole_budget(staged_full)
            if not sq.endswith(FULL_BUDGET_SUFFIX):
                other = [r for r in other if r.tuned is not None]
                if staged and other:
                    yield vehicle, opt, staged, other, OWN_BUDGETS, None


def equal_count_flights(runs: list[Run]) -> list[Flight]:
    """The closing flights the equal-count comparisons need that the records do not hold."""
    out = []
    for _, _, _, other, basis, count in _pairs(runs):
        if basis == EQUAL_COUNTS:
            out += [f for f in (_reflight(r, count) for r in other) if f is not None]
    return out


def comparisons(runs: list[Run], flights: Flights) -> list[Comparison]:
    """Per vehicle, its staged plan against each of its simultaneous plans, per optimiser: the rank-sum test on ln eTxIAE.

    Two bases:

    * **own budgets**: the staged plan (``paper-staged``, ``bluerov2-staged``: 900 evaluations,
      thresholds) against each square plan of the same vehicle with its threshold (1000): the
      closing ln eTxIAE of the final 18 gains (the vehicle's square flown with a 300 s cap). The
      staged plan has the smaller budget, so a staged win is not an artefact of budget; a
      simultaneous win would show.
    * **equal counts** (when ``--full-budget`` runs are present): ``<prefix>-staged-full-budget``
      against each square plan's full-budget runs after as many evaluations as the staged plan's
      whole budget as run (900 at the paper's budgets; fewer on a ``--quick`` or
      ``--budget-scale`` grid): the closing ln eTxIAE of the best gains found by then
      (:func:`_closing_at_count`). A square plan without a threshold (the BlueROV2's: none of its
      runs can stop early) is its own full-budget plan and is compared as run.

    Each: Wilcoxon-Mann-Whitney two-sided, the probability that a staged run beats the other and
    the shift of medians, each with a seeded bootstrap 95 % interval. Evaluations used and wall
    time are medians only: every run's evaluations are capped by its plan's budget.
    """
    out = []
    for vehicle, opt, staged, other, basis, count in _pairs(runs):
        a = _closing_values(staged)
        b, left_out = _closing_at_count(other, count, flights) if count is not None else (_closing_values(other), 0)
        if not a or not b:
            continue
        out.append(Comparison(
            vehicle=vehicle, optimizer=opt, staged_plan=staged[0].plan, other_plan=other[0].plan, basis=basis,
            count=count, test=rank_sum(a, b), left_out=left_out,
            evaluations=(float(np.median([r.n for r in staged])), float(np.median([r.n for r in other]))),
            wall_s=(float(np.median([r.wall for r in staged])), float(np.median([r.wall for r in other]))),
        ))
    return out


_COMPARISON = (
    Column("vehicle", "vehicle"), Column("optimizer", "optimizer"), Column("staged_plan", "staged plan"),
    Column("other_plan", "other plan"), Column("basis", "basis"), Column("n_staged", "n staged"),
    Column("n_other", "n other"), Column("staged_median", "staged median ln eTxIAE", "{:.2f}"),
    Column("other_median", "other median ln eTxIAE", "{:.2f}"),
    Column("shift", "shift (staged - other) [95% CI]", "{:.2f}"),
    Column("staged_better", "P(staged better) [95% CI]", "{:.2f}"), Column("u", "U", "{:g}"),
    Column("p_value", "p-value", "{:.3g}"), Column("evaluations", "evaluations used (median staged / other)", "{:.0f}"),
    Column("wall", "wall [s] (median staged / other)", "{:.1f}"),
)


def rank_sum_cells(t: RankSum) -> list[Any]:
    """The cells of a staged-against-other row from its test: sizes, medians, shift and P(staged better)."""
    return [t.n_a, t.n_b, t.median_a, t.median_b, Estimate(value=t.shift, lo=t.shift_ci[0], hi=t.shift_ci[1]),
            Estimate(value=t.a_better, lo=t.a_better_ci[0], hi=t.a_better_ci[1])]


def comparison_table(comps: Sequence[Comparison]) -> Table:
    """The comparisons as a table, one row each."""
    rows = [[c.vehicle, c.optimizer, c.staged_plan, c.other_plan, c.basis_label, *rank_sum_cells(c.test), c.test.u,
             c.test.p_value, Pair(a=c.evaluations[0], b=c.evaluations[1]), Pair(a=c.wall_s[0], b=c.wall_s[1])]
            for c in comps]
    return Table(_COMPARISON, rows)


@dataclass(frozen=True, kw_only=True)
class Verdict:
    """One vehicle's staged plan against one other plan on one basis: the comparisons on each side."""

    vehicle: str
    other_plan: str
    basis: str
    staged: tuple[Comparison, ...]
    alike: tuple[Comparison, ...]
    other: tuple[Comparison, ...]


def verdict(comps: Sequence[Comparison]) -> list[Verdict]:
    """Per vehicle, other plan and basis, which optimisers each side wins (:attr:`Comparison.side`)."""
    groups: dict[tuple[str, str, str], list[Comparison]] = {}
    for c in comps:
        groups.setdefault((c.vehicle, c.other_plan, c.basis_label), []).append(c)
    return [Verdict(vehicle=v, other_plan=o, basis=b, **{side: tuple(c for c in cs if c.side == side)
                                                          for side in ("staged", "alike", "other")})
            for (v, o, b), cs in groups.items()]


def _names(cs: Sequence[Comparison]) -> str | None:
    return ", ".join(f"{c.optimizer} (p {c.test.p_value:.2g})" for c in cs) or None


def verdict_table(verdicts: Sequence[Verdict]) -> Table:
    """The verdict in one row per vehicle, other plan and basis; the optimisers listed in each cell."""
    cols = (Column("vehicle", "vehicle"), Column("other_plan", "other plan"), Column("basis", "basis"),
            Column("staged", "staged better"), Column("alike", "alike"), Column("other", "other better"))
    return Table(cols, [[v.vehicle, v.other_plan, v.basis, _names(v.staged), _names(v.alike), _names(v.other)]
                        for v in verdicts])


def leaders_table(runs: list[Run]) -> Table:
    """Per vehicle and plan, the optimisers ranked by their median closing ln eTxIAE (the paper's cost, 300 s cap).

    A median whose bootstrap 95 % interval overlaps the leader's is not told apart from it by these runs.
    """
    cols = (Column("vehicle", "vehicle"), Column("plan", "plan"), Column("rank", "rank"), Column("optimizer", "optimizer"),
            Column("closing", "closing median ln eTxIAE [95% CI]", "{:.2f}"),
            Column("completed", "closing completed [95% CI]"))
    rows = []
    for vehicle in vehicles_of(runs):
        of_vehicle = [r for r in runs if r.vehicle == vehicle]
        for plan in plans_of(of_vehicle):
            ranked = []
            for opt in optimizers_of(of_vehicle):
                sel = [r for r in of_vehicle if r.plan == plan and r.optimizer == opt and r.tuned is not None]
                if sel:
                    est = median_estimate(_closing_values(sel))
                    ranked.append((est.value, opt, est, Rate(k=sum(bool(r.tuned.completed) for r in sel), n=len(sel))))
            for i, (_, opt, est, done) in enumerate(sorted(ranked, key=lambda x: (x[0], x[1])), 1):
                rows.append([vehicle, plan, i, opt, est, done])
    return Table(cols, rows)


def square_table(runs: list[Run]) -> Table:
    """Per square plan x optimiser: the 6e21 rate, evaluations to the first completing gains and to 6e21, the closing.

    Rates carry Wilson 95 % intervals; evaluation counts are censored at the budget (a run that
    never got there needs more than the budget) with a seeded bootstrap 95 % interval of the
    median; the closing ln eTxIAE is the median over runs with a bootstrap interval. Every figure
    is on the paper's cost, whatever the optimiser was told.
    """
    cols = (Column("plan", "plan"), Column("optimizer", "optimizer"), Column("runs", "runs"),
            Column("completed", "completed a square [95% CI]"),
            Column("to_completion", "median evals to first completion [95% CI]", "{:.0f}"),
            Column("reached", "6e21 reached [95% CI]"), Column("to_target", "median evals to 6e21 [95% CI]", "{:.0f}"),
            Column("closing", "closing median ln eTxIAE [95% CI]", "{:.2f}"))
    rows = []
    for plan in _square_plans(runs):
        for opt in optimizers_of(runs):
            sel = [r for r in runs if r.plan == plan and r.optimizer == opt]
            if not sel:
                continue
            sts = [r.stages[0] for r in sel]
            budget = max(st.budget for st in sts)
            cells: list[object] = []
            for counts in ([st.evals_to_completion for st in sts], [st.evals_to_target for st in sts]):
                lo, hi = censored_median_interval(counts)
                cells += [Rate(k=sum(c is not None for c in counts), n=len(counts)),
                          Estimate(value=censored_median(counts), lo=lo, hi=hi, budget=budget)]
            closing = _closing_values(sel)
            rows.append([plan, opt, len(sel), *cells, median_estimate(closing) if closing else None])
    return Table(cols, rows)


