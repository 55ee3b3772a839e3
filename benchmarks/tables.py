"""The report's tables, each ``(header, rows)`` computed from :class:`benchmarks.runs.Run` items.

The paper's two tables (performance, computational cost) sit beside the comparison the
derivative-free field expects: success rates with Wilson intervals, evaluations to threshold
as a censored quantity with bootstrap intervals, best-so-far at equal evaluation counts,
data and performance profiles, and the staged-against-simultaneous rank-sum test.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from typing import Any

import numpy as np

from benchmarks.profiles import TAUS, Problem, data_profile, performance_profile, solve_times
from benchmarks.runs import PLAN_LABEL, Run, optimizers_of, plans_of, stage_order, stage_problems, vehicles_of
from benchmarks.stats import (
    best_so_far_at,
    bootstrap_interval,
    censored_median,
    censored_median_interval,
    rank_sum,
    wilson_interval,
)
from tuners.paper import MATLAB_HITS, REPORTED, SIMULTANEOUS, STAGED
from tuners.results import ClosingEvaluation

__all__ = [
    "Table",
    "performance_table",
    "cost_table",
    "score_table",
    "winrate",
    "target_table",
    "success_table",
    "paper_hits_table",
    "anytime_table",
    "profile_problems",
    "profile_tables",
    "plan_comparison_table",
    "square_table",
    "EQUAL_COUNT",
    "robustness_table",
    "markdown_table",
    "ANYTIME_COUNTS",
    "PROFILE_ALPHAS",
    "PROFILE_RATIOS",
]

Table = tuple[list[str], list[list[Any]]]

#: Evaluation counts of the anytime comparison (those within a stage's budget, plus the budget).
ANYTIME_COUNTS = (10, 25, 50, 100, 200, 500, 1000)
#: Budgets in simplex gradients (evaluations / (d + 1)) at which the data profiles are tabled.
PROFILE_ALPHAS = (1, 2, 5, 10, 25, 50)
#: Performance ratios at which the performance profiles are tabled.
PROFILE_RATIOS = (1, 2, 4, 8, 16)
#: The evaluation count of the equal-budget comparison: the staged plan's whole budget.
EQUAL_COUNT = 900
#: Stage groups of the paper-staged plan whose MATLAB hit counts the paper reports.
_GROUPS = {"attitude": (STAGED, ("roll", "pitch", "yaw")), "position": (STAGED, ("x", "y", "z")),
           "square": (SIMULTANEOUS, ("square",))}


# ---------------------------------------------------------------------------------- formatting
def markdown_table(header: Sequence[Any], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub-flavoured markdown table."""
    lines = ["| " + " | ".join(str(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _ms(values: Sequence[float], fmt: str = "{:.4g}") -> str:
    """'mean (std)' with the sample std, '-' when empty."""
    v = [x for x in values if math.isfinite(x)]
    if not v:
        return "-"
    m = float(np.mean(v))
    s = float(np.std(v, ddof=1)) if len(v) > 1 else 0.0
    return f"{fmt.format(m)} ({fmt.format(s)})"


def _num(v: float, fmt: str, budget: int | None = None) -> str:
    if math.isinf(v):
        return f">{budget}" if budget is not None else "inf"
    if math.isnan(v):
        return "-"
    return fmt.format(v)


def _ci(lo: float, hi: float, fmt: str = "{:.3g}", budget: int | None = None) -> str:
    return f"[{_num(lo, fmt, budget)}, {_num(hi, fmt, budget)}]"


def _rate(k: int, n: int) -> str:
    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} = {k / n:.2f} [{lo:.2f}, {hi:.2f}]"


# ---------------------------------------------------------------------------------- the paper's tables
def performance_table(runs: list[Run], designed: Sequence[ClosingEvaluation] = ()) -> Table:
    """The paper's Performance Comparison: closing eTxIAE and completion time per optimiser.

    ``designed`` are gain sets made without tuning evaluations (the model-based design), each
    a row ``<label> | designed | 1 | ...`` after the manual gains.
    """
    header = ["optimizer", "gains", "runs", "eTxIAE mean (std)", "ln eTxIAE median", "completion [s] mean (std)",
              "not completing", "paper eTxIAE", "paper completion [s]"]
    rows: list[list[Any]] = []
    manual = [r.manual for r in runs if r.manual is not None]
    if manual:
        m = manual[0]
        rows.append(["-", "manual", 1, f"{m.cost:.4g}", f"{m.log_cost:.2f}", f"{m.completion_time_s:.2f}",
                     0 if m.completed else 1, f"{REPORTED['manual']['etxiae']:.4g}", REPORTED["manual"]["completion_s"]])
    for c in designed:
        rows.append([c.label, "designed", 1, f"{c.cost:.4g}", f"{c.log_cost:.2f}",
                     f"{c.completion_time_s:.2f}" if c.completed else "-", 0 if c.completed else 1, "-", "-"])
    for opt in optimizers_of(runs):
        for plan in plans_of(runs):
            sel = [r.tuned for r in runs if r.optimizer == opt and r.plan == plan and r.tuned is not None]
            if not sel:
                continue
            paper = REPORTED.get(plan)
            rows.append([
                opt,
                PLAN_LABEL.get(plan, plan),
                len(sel),
                _ms([c.cost for c in sel]),
                f"{np.median([c.log_cost for c in sel]):.2f}",
                _ms([c.completion_time_s for c in sel if c.completed], "{:.2f}"),
                sum(not c.completed for c in sel),
                f"{paper['etxiae']:.4g}" if paper else "-",
                paper["completion_s"] if paper else "-",
            ])
    return header, rows


def cost_table(runs: list[Run]) -> Table:
    """The paper's Computational Cost: evaluations and wall time, split into sim and optimiser."""
    header = ["optimizer", "plan", "runs", "evaluations mean (std)", "wall [s] mean (std)", "simulation [s]",
              "optimizer [s]", "Simulink-equivalent [h]", "paper evaluations", "paper time [h]"]
    rows = []
    for opt in optimizers_of(runs):
        for plan in plans_of(runs):
            sel = [r for r in runs if r.optimizer == opt and r.plan == plan]
            if not sel:
                continue
            p = REPORTED.get(plan)
            rows.append([
                opt, plan, len(sel),
                _ms([r.n for r in sel], "{:.1f}"),
                _ms([r.wall for r in sel], "{:.1f}"),
                _ms([r.sim for r in sel], "{:.1f}"),
                _ms([r.opt for r in sel], "{:.1f}"),
                _ms([r.simulink_h for r in sel], "{:.2f}"),
                f"{p['samples'][0]} ({p['samples'][1]})" if p else "-",
                f"{p['hours'][0]} ({p['hours'][1]})" if p else "-",
            ])
    return header, rows


# ---------------------------------------------------------------------------------- scores and wins
def score_table(runs: list[Run]) -> Table:
    """Final best value normalised per stage: 0 = best found by any run, 1 = random search's median."""
    opts = optimizers_of(runs)
    header = ["plan", "stage", "best found", "random median", *opts]
    rows = []
    for (plan, stage), by_opt in sorted(stage_problems(runs).items()):
        allv = [st.best for sts in by_opt.values() for st in sts]
        square = next(iter(by_opt.values()))[0].log_scale
        best = min(allv)
        ref = float(np.median([st.best for st in by_opt["random"]] if "random" in by_opt else allv))
        span = ref - best
        cells = [
            f"{np.mean([(st.best - best) / span if span > 0 else 0.0 for st in by_opt[o]]):.3f}" if o in by_opt else "-"
            for o in opts
        ]
        fmt = (lambda v: f"ln {v:.2f}") if square else (lambda v: f"{v:.4g}")
        rows.append([plan, stage, fmt(best), fmt(ref), *cells])
    return header, rows


def winrate(runs: list[Run]) -> tuple[list[str], np.ndarray]:
    """Share of (plan, stage, seed) problems where the row optimiser ends better than the column one."""
    opts = optimizers_of(runs)
    idx = {o: i for i, o in enumerate(opts)}
    wins = np.zeros((len(opts), len(opts)))
    games = np.zeros((len(opts), len(opts)))
    for by_opt in stage_problems(runs).values():
        by_seed: dict[int, dict[str, float]] = defaultdict(dict)
        for o, sts in by_opt.items():
            for st in sts:
                by_seed[st.seed][o] = st.best
        for res in by_seed.values():
            for a, va in res.items():
                for b, vb in res.items():
                    if a != b:
                        games[idx[a], idx[b]] += 1
                        wins[idx[a], idx[b]] += 1.0 if va < vb else (0.5 if va == vb else 0.0)
    with np.errstate(invalid="ignore"):
        rate = np.where(games > 0, wins / np.maximum(games, 1), np.nan)
    return opts, rate


# ---------------------------------------------------------------------------------- success and evaluations
def target_table(runs: list[Run]) -> Table:
    """Per optimiser x stage: success rate (Wilson 95 %) and the censored median of evaluations to threshold.

    Unreached runs count as needing more than the budget (right-censored); the median is
    ``>budget`` when half or more of the runs did not reach the threshold. Its interval is a
    seeded percentile bootstrap over the seeds.
    """
    header = ["plan", "stage", "threshold", "budget", "optimizer", "runs", "reached [95% CI]",
              "median evals to threshold", "median 95% CI"]
    rows = []
    probs = stage_problems(runs)
    for plan in plans_of(runs):
        for stage in stage_order(runs, plan):
            by_opt = probs[(plan, stage)]
            for o in optimizers_of(runs):
                sts = by_opt.get(o)
                if not sts or sts[0].threshold is None:
                    continue
                budget = max(st.budget for st in sts)
                hits = [st.evals_to_target for st in sts]
                k = sum(h is not None for h in hits)
                thr = sts[0].threshold
                med = censored_median(hits)
                lo, hi = censored_median_interval(hits)
                rows.append([plan, stage, f"{math.exp(thr) if sts[0].log_scale else thr:.4g}", budget, o, len(sts),
                             _rate(k, len(sts)), _num(med, "{:.1f}", budget), _ci(lo, hi, "{:.1f}", budget)])
    return header, rows


def success_table(runs: list[Run]) -> Table:
    """Per optimiser x plan: stage thresholds reached over all stages and seeds, and whole runs reaching all.

    The pooled stage rate treats the stages of one run as separate trials; they are not
    independent (later stages start from the earlier stages' gains), so its interval is
    optimistic; the per-run rate has independent trials (one per seed).
    """
    header = ["optimizer", "plan", "stage thresholds reached [95% CI]", "runs reaching every threshold [95% CI]"]
    rows = []
    for opt in optimizers_of(runs):
        for plan in plans_of(runs):
            sel = [r for r in runs if r.optimizer == opt and r.plan == plan]
            stages = [st for r in sel for st in r.stages if st.threshold is not None]
            if not stages:
                continue
            full = [all(st.reached for st in r.stages if st.threshold is not None) for r in sel]
            rows.append([opt, plan, _rate(sum(st.reached for st in stages), len(stages)), _rate(sum(full), len(full))])
    return header, rows


def paper_hits_table(runs: list[Run]) -> Table:
    """Threshold hits on the stage groups the paper reports (attitude, position, square), beside MATLAB's runs."""
    header = ["optimizer", *(f"{g} reached [95% CI]" for g in _GROUPS)]
    rows = [["MATLAB bayesopt (recorded runs)", *(_rate(*MATLAB_HITS[g]) for g in _GROUPS)]]
    for opt in optimizers_of(runs):
        cells = []
        for plan, names in _GROUPS.values():
            sts = [st for r in runs if r.optimizer == opt and r.plan == plan for st in r.stages
                   if st.stage in names and st.threshold is not None]
            cells.append(_rate(sum(st.reached for st in sts), len(sts)) if sts else "-")
        if any(c != "-" for c in cells):
            rows.append([opt, *cells])
    return header, rows


def anytime_table(runs: list[Run]) -> Table:
    """Best value so far at equal evaluation counts: median over seeds with a bootstrap 95 % interval.

    Counts are :data:`ANYTIME_COUNTS` within the stage's budget, and the budget itself. A run
    that stopped early (threshold reached) keeps its last best value.
    """
    header = ["plan", "stage", "scale", "evaluations", "optimizer", "runs", "median best so far", "95% CI"]
    rows = []
    probs = stage_problems(runs)
    for plan in plans_of(runs):
        for stage in stage_order(runs, plan):
            by_opt = probs[(plan, stage)]
            any_st = next(iter(by_opt.values()))[0]
            budget = max(st.budget for sts in by_opt.values() for st in sts)
            counts = sorted({k for k in ANYTIME_COUNTS if k <= budget} | {budget})
            for k in counts:
                for o in optimizers_of(runs):
                    sts = by_opt.get(o)
                    if not sts:
                        continue
                    v = np.array([best_so_far_at(st.curve, k, st.budget) for st in sts])
                    v = v[np.isfinite(v)]
                    if not v.size:
                        continue
                    lo, hi = bootstrap_interval(v, lambda s: np.median(s, axis=1))
                    rows.append([plan, stage, "ln eTxIAE" if any_st.log_scale else "IAE", k, o, v.size,
                                 f"{np.median(v):.4g}", _ci(lo, hi, "{:.4g}")])
    return header, rows


# ---------------------------------------------------------------------------------- profiles
def profile_problems(runs: list[Run]) -> tuple[list[Problem], list[str], int]:
    """The profiles' problems: every (plan, stage, seed) that every optimiser present ran.

    Returns the problems, the solvers, and how many (plan, stage, seed) were left out because
    some optimiser has no record of them.
    """
    solvers = optimizers_of(runs)
    cells: dict[tuple[str, str, int], dict[str, Any]] = defaultdict(dict)
    for r in runs:
        for st in r.stages:
            cells[(r.plan, st.stage, r.seed)][r.optimizer] = st
    problems, left_out = [], 0
    for (plan, stage, seed), by_opt in sorted(cells.items()):
        if set(by_opt) != set(solvers):
            left_out += 1
            continue
        dim = next(iter(by_opt.values())).dim
        problems.append(Problem(name=f"{plan}/{stage}/seed{seed}", dim=dim,
                                values={o: st.values for o, st in by_opt.items()}))
    return problems, solvers, left_out


def profile_tables(runs: list[Run]) -> tuple[Table, Table, dict[float, np.ndarray]]:
    """Data and performance profiles tabled at :data:`PROFILE_ALPHAS` / :data:`PROFILE_RATIOS` per tau.

    Also returns ``tau -> t`` (the solve times, problems x solvers) for the figures.
    """
    problems, solvers, _ = profile_problems(runs)
    dims = [p.dim for p in problems]
    dh = ["tau", "budget [simplex gradients]", *solvers]
    ph = ["tau", "ratio to fastest", *solvers]
    drows, prows, times = [], [], {}
    for tau in TAUS:
        t = solve_times(problems, solvers, tau) if problems else np.zeros((0, len(solvers)))
        times[tau] = t
        if not problems:
            continue
        d = data_profile(t, dims, np.array(PROFILE_ALPHAS, float))
        rho = performance_profile(t, np.array(PROFILE_RATIOS, float))
        drows += [[f"{tau:g}", a, *(f"{v:.2f}" for v in d[i])] for i, a in enumerate(PROFILE_ALPHAS)]
        prows += [[f"{tau:g}", r, *(f"{v:.2f}" for v in rho[i])] for i, r in enumerate(PROFILE_RATIOS)]
    return (dh, drows), (ph, prows), times


# ---------------------------------------------------------------------------------- staged against simultaneous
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
    """ln eTxIAE of ``gains`` on the shipped ``vehicle``'s square with a ``cap_s`` cap (the closing flight)."""
    from uuv_envs import simulate
    from uuv_envs.vehicles import get_vehicle

    v = get_vehicle(vehicle)
    return float(simulate(np.asarray(gains, dtype=float), v.square_task(max_duration_s=cap_s), plant=v.plant()).log_cost)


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


# ---------------------------------------------------------------------------------- robustness
def _seconds(v: float) -> str:
    return f"{v:.1f}" if math.isfinite(v) else "inf"


def robustness_table(rows: Sequence[dict[str, Any]]) -> Table:
    """Held-out completion per (plan, optimiser) from :mod:`benchmarks.studies.robustness` rows (one per gain set).

    Columns: the mean of the runs' completion rates with its range; the pooled completions
    (completed flights over all runs and scenarios) with a Wilson 95 % interval, which treats
    every flight as an independent trial: the runs share the held-out scenarios and each run's
    flights share its gains, so it is narrower than the run-to-run spread and speaks for these
    runs, not for a new one; the seeded percentile bootstrap 95 % interval of the mean rate over
    the seeds (runs are independent), which does; the median over runs of each run's median
    completion time; the worst completion time of any run (inf: some scenario not completed);
    the crashes over all flights; the median nominal completion time.
    """
    header = ["plan", "optimizer", "runs", "held-out completion rate, mean [min, max]",
              "pooled completions [Wilson 95 %]", "mean rate, bootstrap 95 % over seeds",
              "median completion [s], median of runs", "worst completion [s], worst run", "crashed flights",
              "nominal completion [s], median"]
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((str(r["plan"]), str(r["optimizer"])), []).append(r)
    out = []
    for (plan, opt), rs in groups.items():
        rate = np.array([float(r["completion_rate"]) for r in rs])
        n = [int(r.get("n_scenarios", 0)) for r in rs]
        k = [int(r["n_completed"]) if "n_completed" in r else round(float(r["completion_rate"]) * m)
             for r, m in zip(rs, n)]
        pooled = "-"
        if sum(n) > 0:
            lo, hi = wilson_interval(sum(k), sum(n))
            pooled = f"{sum(k)}/{sum(n)} = {sum(k) / sum(n):.3f} [{lo:.3f}, {hi:.3f}]"
        boot = (_ci(*bootstrap_interval(rate, lambda s: np.mean(s, axis=1)), "{:.3f}") if len(rs) > 1 else "-")
        med = np.array([float(r["median_completion_s"]) for r in rs])
        worst = np.array([float(r["worst_completion_s"]) for r in rs])
        nom = np.array([float(r["nominal_completion_s"]) for r in rs])
        crashed = sum(int(r.get("n_crashed", 0)) for r in rs)
        out.append([plan, opt, len(rs), f"{rate.mean():.3f} [{rate.min():.3f}, {rate.max():.3f}]", pooled, boot,
                    _seconds(float(np.median(med))), _seconds(float(worst.max())), crashed,
                    _seconds(float(np.median(nom)))])
    return header, out
