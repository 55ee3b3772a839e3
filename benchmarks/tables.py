"""The report's tables, each ``(header, rows)`` computed from :class:`benchmarks.runs.Run` items.

The paper's two tables (performance, computational cost) sit beside the comparison the
derivative-free field expects: success rates with Wilson intervals, evaluations to threshold
as a censored quantity with bootstrap intervals, best-so-far at equal evaluation counts,
data and performance profiles. The staged-against-simultaneous comparisons are
:mod:`benchmarks.comparison`.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from typing import Any

import numpy as np

from benchmarks.profiles import TAUS, Problem, data_profile, performance_profile, solve_times
from benchmarks.runs import PLAN_LABEL, Run, optimizers_of, plans_of, stage_order, stage_problems
from benchmarks.stats import (
    best_so_far_at,
    bootstrap_interval,
    censored_median,
    censored_median_interval,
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
