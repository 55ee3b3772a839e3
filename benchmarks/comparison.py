"""Staged against simultaneous: per vehicle, the rank-sum tests of the closing flights, the verdict, the leaders.

Each table is ``(header, rows)`` computed from :class:`benchmarks.runs.Run` items, as in
:mod:`benchmarks.tables`: the comparison of each vehicle's staged plan with its square plans at
their own budgets and at equal evaluation counts, the verdict it gives per vehicle, the optimisers
ranked on each plan, and the square plans' own table (completing gains, thresholds, closing).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from benchmarks.runs import Run, optimizers_of, plans_of, vehicles_of
from benchmarks.stats import bootstrap_interval, censored_median, censored_median_interval, rank_sum
from benchmarks.tables import Table, _ci, _num, _rate

__all__ = ["EQUAL_COUNT", "plan_comparison_table", "verdict_table", "leaders_table", "square_table"]

#: The evaluation count of the equal-budget comparison: the staged plan's whole budget.
EQUAL_COUNT = 900


def _square_plans(runs: list[Run]) -> list[str]:
    """Plans present whose stages are one square stage (the simultaneous plans and their variants)."""
    return [p for p in plans_of(runs)
            if {st.env_id for r in runs if r.plan == p for st in r.stages} == {"UUVSquare"}]


def _runs_to_budget(runs: list[Run], plan: str) -> bool:
    """True if ``plan``'s runs have no threshold at all: every one ran its whole budget, as a full-budget run does."""
    return all(st.cost_threshold is None for r in runs if r.plan == plan for st in r.result.stages)


def _closing_values(runs: list[Run]) -> list[float]:
    return [r.tuned.log_cost for r in runs if r.tuned is not None]


def _closing_at_count(runs: list[Run], k: int) -> list[float]:
    """The closing ln eTxIAE of each square run's best gains after ``k`` evaluations (the paper's cost).

    On the closing flight's scale, so that it stands beside the staged plan's closing: the run's own
    closing when its best by ``k`` is its final best; the tuning value when those gains completed
    the square within the tuning cap (the episode ends at completion, so the value is the closing
    flight's, bit for bit); otherwise the gains are flown again on the vehicle's square with the run's
    closing cap (an unfinished square's value at the 100 s tuning cap is far below its closing value
    and would favour the simultaneous plan). Runs whose gains cannot be flown again (a vehicle file's
    run, a square stage that tunes fewer than 18 gains) are left out.
    """
    from uuv_envs.gains import DOFS
    from uuv_envs.vehicles import VEHICLE_NAMES

    out = []
    for r in runs:
        st = r.result.stages[0]
        evs = st.evaluations[:k]
        if not evs or r.tuned is None:
            continue
        i = min(range(len(evs)), key=lambda j: (evs[j].log_cost, j))
        if i == st.best_index:
            out.append(float(r.tuned.log_cost))
        elif evs[i].completed:
            out.append(float(evs[i].log_cost))
        elif tuple(st.loops) == DOFS and r.vehicle in VEHICLE_NAMES:
            out.append(_fly(r.vehicle, evs[i].gains, r.tuned.cap_s))
    return out


def _fly(vehicle: str, gains: Sequence[float], cap_s: float) -> float:
    """ln eTxIAE of the closing flight (:func:`tuners.closing.closing_evaluation`) of ``gains`` on the shipped ``vehicle``."""
    from tuners.closing import closing_evaluation

    return float(closing_evaluation(np.asarray(gains, dtype=float), "equal count", cap_s=cap_s, vehicle=vehicle).log_cost)


def _comparison_row(opt: str, a_label: str, b_label: str, a: list[float], b: list[float],
                    a_runs: list[Run], b_runs: list[Run], basis: str) -> list[Any]:
    t = rank_sum(a, b)
    return [
        opt, a_label, b_label, basis, t.n_a, t.n_b, f"{t.median_a:.2f}", f"{t.median_b:.2f}",
        f"{t.shift:.2f} {_ci(*t.shift_ci, '{:.2f}')}",
        f"{t.a_better:.2f} {_ci(*t.a_better_ci, '{:.2f}')}",
        f"{t.u:g}", f"{t.p_value:.3g}",
        f"{np.median([r.n for r in a_runs]):.0f} / {np.median([r.n for r in b_runs]):.0f}",
        f"{np.median([r.wall for r in a_runs]):.1f} / {np.median([r.wall for r in b_runs]):.1f}",
    ]


def _staged_plans(runs: list[Run]) -> tuple[str | None, str | None]:
    """The staged plan of one vehicle's runs (``<prefix>-staged``) and its full-budget runs' plan, if present."""
    from tuners.plan_model import FULL_BUDGET_SUFFIX

    names = {r.plan for r in runs}
    staged = sorted({p.removesuffix(FULL_BUDGET_SUFFIX) for p in names}
                    & {p for p in {n.removesuffix(FULL_BUDGET_SUFFIX) for n in names} if p.endswith("-staged")})
    if not staged:
        return None, None
    own = staged[0]
    return (own if own in names else None), (own + FULL_BUDGET_SUFFIX if own + FULL_BUDGET_SUFFIX in names else None)


def plan_comparison_table(runs: list[Run]) -> Table:
    """Per vehicle, its staged plan against each of its simultaneous plans, per optimiser: the rank-sum test on ln eTxIAE.

    Two bases:

    * **own budgets**: the staged plan (``paper-staged``, ``bluerov2-staged``: 900 evaluations,
      thresholds) against each square plan of the same vehicle with its threshold (1000,
      ``<prefix>-simultaneous`` and ``<prefix>-simultaneous-progress``): the closing ln eTxIAE of
      the final 18 gains (the vehicle's square flown with a 300 s cap). The staged plan has the
      smaller budget, so a staged win is not an artefact of budget; a simultaneous win would show.
    * **equal counts** (when ``--full-budget`` runs are present): ``<prefix>-staged-full-budget``
      (all 900 evaluations) against each square plan's full-budget runs after the same
      :data:`EQUAL_COUNT` = 900 evaluations: the closing ln eTxIAE of the best gains found by
      then (:func:`_closing_at_count`), on the same scale as the staged plan's closing flight. A
      square plan without a threshold (the BlueROV2's: none of its runs can stop early) is its
      own full-budget plan and is compared as run.

    Each row: Wilcoxon-Mann-Whitney two-sided, the probability that a staged run beats the other
    and the shift of medians, each with a seeded bootstrap 95 % interval. Evaluations used and
    wall time are medians only: every run's evaluations are capped by its plan's budget.
    """
    from tuners.plan_model import FULL_BUDGET_SUFFIX

    header = ["vehicle", "optimizer", "staged plan", "other plan", "basis", "n staged", "n other",
              "staged median ln eTxIAE", "other median ln eTxIAE", "shift (staged - other) [95% CI]",
              "P(staged better) [95% CI]", "U", "p-value", "evaluations used (median staged / other)",
              "wall [s] (median staged / other)"]
    rows = []
    for vehicle in vehicles_of(runs):
        of_vehicle = [r for r in runs if r.vehicle == vehicle]
        own, full = _staged_plans(of_vehicle)
        squares = _square_plans(of_vehicle)
        for opt in optimizers_of(of_vehicle):
            mine = [r for r in of_vehicle if r.optimizer == opt]
            staged = [r for r in mine if r.plan == own and r.tuned is not None]
            staged_full = [r for r in mine if r.plan == full and r.tuned is not None]
            for sq in squares:
                other = [r for r in mine if r.plan == sq]
                if staged_full and other and not sq.endswith(FULL_BUDGET_SUFFIX) and _runs_to_budget(other, sq) \
                        and sq + FULL_BUDGET_SUFFIX not in squares:
                    rows.append([vehicle, *_comparison_row(opt, full, sq, _closing_values(staged_full),
                                                           _closing_at_count(other, EQUAL_COUNT), staged_full, other,
                                                           f"equal counts ({EQUAL_COUNT} evaluations)")])
                if sq.endswith(FULL_BUDGET_SUFFIX):
                    if staged_full and other:
                        rows.append([vehicle, *_comparison_row(opt, full, sq, _closing_values(staged_full),
                                                               _closing_at_count(other, EQUAL_COUNT), staged_full, other,
                                                               f"equal counts ({EQUAL_COUNT} evaluations)")])
                else:
                    other = [r for r in other if r.tuned is not None]
                    if staged and other:
                        rows.append([vehicle, *_comparison_row(opt, own, sq, _closing_values(staged),
                                                               _closing_values(other), staged, other,
                                                               "own budgets (closing flight)")])
    return header, rows


def verdict_table(comparison: Table, alpha: float = 0.05) -> Table:
    """Per vehicle and comparison basis, how many optimisers each side wins: the verdict in one row.

    From :func:`plan_comparison_table`: a comparison is won by the staged plan when its two-sided
    p-value is below ``alpha`` and the staged median is lower, by the other plan when it is below
    and the other median is lower, and is "alike" otherwise. The optimisers are listed in each cell.
    """
    h, rows = comparison
    header = ["vehicle", "other plan", "basis", "staged better", "alike", "other better"]
    groups: dict[tuple[str, str, str], dict[str, list[str]]] = {}
    for r in rows:
        d = dict(zip(h, r))
        cell = groups.setdefault((d["vehicle"], d["other plan"], d["basis"]), {"s": [], "a": [], "o": []})
        p, a, b = float(d["p-value"]), float(d["staged median ln eTxIAE"]), float(d["other median ln eTxIAE"])
        side = "a" if not p < alpha else ("s" if a < b else "o")
        cell[side].append(f"{d['optimizer']} (p {p:.2g})")
    out = [[v, o, b, ", ".join(c["s"]) or "-", ", ".join(c["a"]) or "-", ", ".join(c["o"]) or "-"]
           for (v, o, b), c in groups.items()]
    return header, out


def leaders_table(runs: list[Run]) -> Table:
    """Per vehicle and plan, the optimisers ranked by their median closing ln eTxIAE (the paper's cost, 300 s cap).

    Each cell is ``optimizer median [bootstrap 95 % CI] (completed k/n)``; a median whose interval
    overlaps the leader's is not told apart from it by these runs.
    """
    header = ["vehicle", "plan", "rank", "optimizer", "closing median ln eTxIAE [95% CI]", "closing completed [95% CI]"]
    rows = []
    for vehicle in vehicles_of(runs):
        of_vehicle = [r for r in runs if r.vehicle == vehicle]
        for plan in plans_of(of_vehicle):
            ranked = []
            for opt in optimizers_of(of_vehicle):
                sel = [r for r in of_vehicle if r.plan == plan and r.optimizer == opt and r.tuned is not None]
                if sel:
                    v = np.array(_closing_values(sel))
                    lo, hi = bootstrap_interval(v, lambda x: np.median(x, axis=1))
                    done = sum(bool(r.tuned.completed) for r in sel)
                    ranked.append((float(np.median(v)), opt, f"{np.median(v):.2f} {_ci(lo, hi, '{:.2f}')}",
                                   _rate(done, len(sel))))
            for i, (_, opt, med, done) in enumerate(sorted(ranked), 1):
                rows.append([vehicle, plan, i, opt, med, done])
    return header, rows


def square_table(runs: list[Run]) -> Table:
    """Per square plan x optimiser: the 6e21 rate, evaluations to the first completing gains and to 6e21, the closing.

    Rates carry Wilson 95 % intervals; evaluation counts are censored at the budget (a run that
    never got there needs more than the budget) with a seeded bootstrap 95 % interval of the
    median; the closing ln eTxIAE is the median over runs with a bootstrap interval. Every figure
    is on the paper's cost, whatever the optimiser was told.
    """
    header = ["plan", "optimizer", "runs", "completed a square [95% CI]", "median evals to first completion [95% CI]",
              "6e21 reached [95% CI]", "median evals to 6e21 [95% CI]", "closing median ln eTxIAE [95% CI]"]
    rows = []
    for plan in _square_plans(runs):
        for opt in optimizers_of(runs):
            sel = [r for r in runs if r.plan == plan and r.optimizer == opt]
            if not sel:
                continue
            sts = [r.stages[0] for r in sel]
            budget = max(st.budget for st in sts)
            first = [st.evals_to_completion for st in sts]
            hit = [st.evals_to_target for st in sts]
            closing = np.array(_closing_values(sel))
            cells = []
            for counts in (first, hit):
                k = sum(c is not None for c in counts)
                lo, hi = censored_median_interval(counts)
                cells += [_rate(k, len(counts)),
                          f"{_num(censored_median(counts), '{:.0f}', budget)} {_ci(lo, hi, '{:.0f}', budget)}"]
            if closing.size:
                lo, hi = bootstrap_interval(closing, lambda v: np.median(v, axis=1))
                close = f"{np.median(closing):.2f} {_ci(lo, hi, '{:.2f}')}"
            else:
                close = "-"
            rows.append([plan, opt, len(sel), *cells, close])
    return header, rows
