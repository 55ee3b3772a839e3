"""Reports of a benchmark, regenerated from the run records alone.

``build_report(records_folder_root)`` writes ``summary.md``, CSV files and PNG figures:

* the paper's Performance Comparison table (closing square eTxIAE and completion time of the
  manual, staged and simultaneous gains, mean (std) over seeds, and the count of runs whose
  gains do not complete the square), per optimiser;
* the paper's Computational Cost table (evaluations and wall time, mean (std), the time split
  into simulation and optimiser overhead, the paper's own figures beside);
* best-so-far curves per stage (median and interquartile band over seeds, against evaluations
  and against wall time);
* the empirical distribution (ECDF) of evaluations needed to reach each stage's threshold;
* scores normalised between random search (1) and the best cost found (0);
* a win-rate matrix between optimisers;
* Wilcoxon rank-sum tests (scipy) of staged against simultaneous for evaluations, time and
  closing cost.

Every number comes from the record files; nothing is typed in except the paper's figures,
which are labelled as such.
"""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter, ScalarFormatter

from benchmarks.store import RecordStore

__all__ = ["build_report", "PAPER"]

STAGED, SIMULTANEOUS = "paper-staged", "paper-simultaneous"
#: The paper's own figures (SPEC 6.1, 6.2, 6.4), mean (std) over its four runs.
PAPER = {
    STAGED: {"hours": (8.41, 2.30), "samples": (613.25, 167.41), "etxiae": 5.50e21, "completion_s": 48.8},
    SIMULTANEOUS: {"hours": (61.46, 6.54), "samples": (955.25, 89.50), "etxiae": 5.33e34, "completion_s": 66.7},
    "manual": {"etxiae": 2.413e68, "completion_s": 158.9},
}
#: Simulink wall time per evaluation of the original (SPEC 6): step stages and square path.
SIMULINK_S = {"step": 49.0, "square": 230.0}


# ---------------------------------------------------------------------------------- helpers
def _f(v: Any) -> float:
    return float(v)


def _ms(values: Sequence[float], fmt: str = "{:.4g}") -> str:
    """'mean (std)' with the sample std, '-' when empty."""
    v = [x for x in values if math.isfinite(x)]
    if not v:
        return "-"
    m = float(np.mean(v))
    s = float(np.std(v, ddof=1)) if len(v) > 1 else 0.0
    return f"{fmt.format(m)} ({fmt.format(s)})"


def _table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def _runs(records: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Flatten successful records into per-run rows (sorted for a deterministic report)."""
    out = []
    for rec in records:
        if rec.get("status") != "ok":
            continue
        r = rec["result"]
        closing = {c["label"]: c for c in r["closing"]}
        stages = []
        for s in r["stages"]:
            ev = s["evaluations"]
            cost = np.array([_f(e["cost"]) for e in ev])
            lcost = np.array([_f(e["log_cost"]) for e in ev])
            t = np.cumsum([e["sim_time_s"] + e["opt_time_s"] for e in ev])
            thr = s["cost_threshold"]
            hit = np.flatnonzero(cost < thr) if thr is not None else np.zeros(0, int)
            stages.append(
                {
                    "stage": s["stage"],
                    "env_id": s["env_id"],
                    "n": len(ev),
                    "max": s["max_evaluations"],
                    "best": _f(s["best_cost"]),
                    "best_log": _f(s["best_log_cost"]),
                    "threshold": thr,
                    "reached": bool(s["threshold_reached"]),
                    "evals_to_target": int(hit[0]) + 1 if len(hit) else None,
                    "curve": np.minimum.accumulate(lcost if s["env_id"] == "UUVSquare" else cost),
                    "time": t,
                }
            )
        out.append(
            {
                "key": rec["key"],
                "plan": r["plan"],
                "optimizer": rec["spec"]["optimizer"],
                "seed": r["seed"],
                "n": r["n_evaluations"],
                "wall": _f(r["wall_time_s"]),
                "sim": _f(r["sim_time_s"]),
                "opt": _f(r["opt_time_s"]),
                "simulink_h": sum(
                    st["n"] * SIMULINK_S["square" if st["env_id"] == "UUVSquare" else "step"] for st in stages
                )
                / 3600,
                "tuned": closing.get("tuned"),
                "manual": closing.get("manual"),
                "stages": stages,
            }
        )
    out.sort(key=lambda x: (x["plan"], x["optimizer"], x["seed"]))
    return out


def _plans(runs: list[dict[str, Any]]) -> list[str]:
    """Plans present, the paper's two first."""
    names = {r["plan"] for r in runs}
    return [p for p in (STAGED, SIMULTANEOUS) if p in names] + sorted(names - {STAGED, SIMULTANEOUS})


_LABEL = {STAGED: "staged", SIMULTANEOUS: "simultaneous"}


def _plain_log_ticks(ax) -> None:
    """Log axes labelled 1, 10, 100 rather than 10^0, 10^1, 10^2 (and no minor labels)."""
    for axis in (ax.xaxis, ax.yaxis):
        if axis.get_scale() == "log":
            axis.set_major_formatter(ScalarFormatter())
            axis.set_minor_formatter(NullFormatter())


def _optimizers(runs: list[dict[str, Any]]) -> list[str]:
    order = ["gp-bo", "tpe", "cmaes", "random", "rl"]
    names = sorted({r["optimizer"] for r in runs}, key=lambda o: (order.index(o) if o in order else 99, o))
    return names


# ---------------------------------------------------------------------------------- tables
def performance_table(runs: list[dict[str, Any]]) -> tuple[list[str], list[list[Any]]]:
    """The paper's Performance Comparison: closing eTxIAE and completion time per optimiser."""
    header = [
        "optimizer",
        "gains",
        "runs",
        "eTxIAE mean (std)",
        "ln eTxIAE median",
        "completion [s] mean (std)",
        "not completing",
        "paper eTxIAE",
        "paper completion [s]",
    ]
    rows: list[list[Any]] = []
    manual = [r["manual"] for r in runs if r["manual"] is not None]
    if manual:
        m = manual[0]
        rows.append(
            [
                "-",
                "manual",
                1,
                f"{_f(m['cost']):.4g}",
                f"{_f(m['log_cost']):.2f}",
                f"{_f(m['completion_time_s']):.2f}",
                0 if m["completed"] else 1,
                f"{PAPER['manual']['etxiae']:.4g}",
                PAPER["manual"]["completion_s"],
            ]
        )
    for opt in _optimizers(runs):
        for plan in _plans(runs):
            label = _LABEL.get(plan, plan)
            sel = [r["tuned"] for r in runs if r["optimizer"] == opt and r["plan"] == plan and r["tuned"]]
            if not sel:
                continue
            costs = [_f(c["cost"]) for c in sel]
            logs = [_f(c["log_cost"]) for c in sel]
            times = [_f(c["completion_time_s"]) for c in sel if c["completed"]]
            rows.append(
                [
                    opt,
                    label,
                    len(sel),
                    _ms(costs),
                    f"{np.median(logs):.2f}",
                    _ms(times, "{:.2f}"),
                    sum(not c["completed"] for c in sel),
                    f"{PAPER[plan]['etxiae']:.4g}" if plan in PAPER else "-",
                    PAPER[plan]["completion_s"] if plan in PAPER else "-",
                ]
            )
    return header, rows


def cost_table(runs: list[dict[str, Any]]) -> tuple[list[str], list[list[Any]]]:
    """The paper's Computational Cost: evaluations and wall time, split into sim and optimiser."""
    header = [
        "optimizer",
        "plan",
        "runs",
        "evaluations mean (std)",
        "wall [s] mean (std)",
        "simulation [s]",
        "optimizer [s]",
        "Simulink-equivalent [h]",
        "paper evaluations",
        "paper time [h]",
    ]
    rows = []
    for opt in _optimizers(runs):
        for plan in _plans(runs):
            sel = [r for r in runs if r["optimizer"] == opt and r["plan"] == plan]
            if not sel:
                continue
            p = PAPER.get(plan)
            rows.append(
                [
                    opt,
                    plan,
                    len(sel),
                    _ms([r["n"] for r in sel], "{:.1f}"),
                    _ms([r["wall"] for r in sel], "{:.1f}"),
                    _ms([r["sim"] for r in sel], "{:.1f}"),
                    _ms([r["opt"] for r in sel], "{:.1f}"),
                    _ms([r["simulink_h"] for r in sel], "{:.2f}"),
                    f"{p['samples'][0]} ({p['samples'][1]})" if p else "-",
                    f"{p['hours'][0]} ({p['hours'][1]})" if p else "-",
                ]
            )
    return header, rows


def _stage_problems(runs: list[dict[str, Any]]) -> dict[tuple[str, str], dict[str, list[dict[str, Any]]]]:
    """(plan, stage) -> optimizer -> list of stage rows (one per seed)."""
    out: dict[tuple[str, str], dict[str, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for r in runs:
        for st in r["stages"]:
            out[(r["plan"], st["stage"])][r["optimizer"]].append({**st, "seed": r["seed"]})
    return out


def score_table(runs: list[dict[str, Any]]) -> tuple[list[str], list[list[Any]]]:
    """Final best cost normalised per stage: 0 = best found by any run, 1 = random search's median."""
    opts = _optimizers(runs)
    problems = _stage_problems(runs)
    header = ["plan", "stage", "best found", "random median", *opts]
    rows = []
    for (plan, stage), by_opt in sorted(problems.items()):
        square = any(st["env_id"] == "UUVSquare" for sts in by_opt.values() for st in sts)
        val = (lambda st: st["best_log"]) if square else (lambda st: st["best"])
        allv = [val(st) for sts in by_opt.values() for st in sts]
        best = min(allv)
        if "random" in by_opt:
            ref = float(np.median([val(st) for st in by_opt["random"]]))
        else:
            ref = float(np.median(allv))
        span = ref - best
        cells = []
        for o in opts:
            if o not in by_opt:
                cells.append("-")
                continue
            s = [(val(st) - best) / span if span > 0 else 0.0 for st in by_opt[o]]
            cells.append(f"{np.mean(s):.3f}")
        fmt = (lambda v: f"ln {v:.2f}") if square else (lambda v: f"{v:.4g}")
        rows.append([plan, stage, fmt(best), fmt(ref), *cells])
    return header, rows


def winrate(runs: list[dict[str, Any]]) -> tuple[list[str], np.ndarray]:
    """Share of (plan, stage, seed) problems where the row optimiser ends better than the column one."""
    opts = _optimizers(runs)
    idx = {o: i for i, o in enumerate(opts)}
    wins = np.zeros((len(opts), len(opts)))
    games = np.zeros((len(opts), len(opts)))
    for (_, _), by_opt in _stage_problems(runs).items():
        by_seed: dict[int, dict[str, float]] = defaultdict(dict)
        for o, sts in by_opt.items():
            for st in sts:
                by_seed[st["seed"]][o] = st["best_log"]
        for res in by_seed.values():
            for a, va in res.items():
                for b, vb in res.items():
                    if a == b:
                        continue
                    games[idx[a], idx[b]] += 1
                    wins[idx[a], idx[b]] += 1.0 if va < vb else (0.5 if va == vb else 0.0)
    with np.errstate(invalid="ignore"):
        rate = np.where(games > 0, wins / np.maximum(games, 1), np.nan)
    return opts, rate


def rank_sum_tests(runs: list[dict[str, Any]]) -> tuple[list[str], list[list[Any]]]:
    """Wilcoxon rank-sum tests of staged against simultaneous, per optimiser."""
    from scipy.stats import ranksums

    header = ["optimizer", "quantity", "staged median", "simultaneous median", "statistic", "p-value", "n staged", "n simult."]
    rows = []
    quantities = (
        ("evaluations", lambda r: r["n"]),
        ("wall time [s]", lambda r: r["wall"]),
        ("closing ln eTxIAE", lambda r: _f(r["tuned"]["log_cost"]) if r["tuned"] else math.nan),
    )
    for opt in _optimizers(runs):
        a_runs = [r for r in runs if r["optimizer"] == opt and r["plan"] == STAGED]
        b_runs = [r for r in runs if r["optimizer"] == opt and r["plan"] == SIMULTANEOUS]
        if not a_runs or not b_runs:
            continue
        for name, get in quantities:
            a = np.array([get(r) for r in a_runs], float)
            b = np.array([get(r) for r in b_runs], float)
            stat, p = ranksums(a, b)
            rows.append(
                [opt, name, f"{np.median(a):.4g}", f"{np.median(b):.4g}", f"{stat:.3f}", f"{p:.3g}", len(a), len(b)]
            )
    return header, rows


def target_table(runs: list[dict[str, Any]]) -> tuple[list[str], list[list[Any]]]:
    """Success rate and median evaluations to reach each stage's threshold (COCO-style target)."""
    header = ["plan", "stage", "threshold", "optimizer", "runs", "reached", "median evals to target"]
    rows = []
    for (plan, stage), by_opt in sorted(_stage_problems(runs).items()):
        for o in _optimizers(runs):
            sts = by_opt.get(o)
            if not sts or sts[0]["threshold"] is None:
                continue
            hits = [st["evals_to_target"] for st in sts if st["evals_to_target"] is not None]
            rows.append(
                [
                    plan,
                    stage,
                    f"{sts[0]['threshold']:.4g}",
                    o,
                    len(sts),
                    f"{len(hits)}/{len(sts)}",
                    f"{np.median(hits):.0f}" if hits else "-",
                ]
            )
    return header, rows


# ---------------------------------------------------------------------------------- figures
def _band(curves: list[np.ndarray], length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Median and IQR of best-so-far curves, each held at its last value up to ``length``."""
    m = np.array([np.concatenate([c, np.full(length - len(c), c[-1])]) if len(c) else np.full(length, np.nan) for c in curves])
    return np.nanmedian(m, 0), np.nanpercentile(m, 25, 0), np.nanpercentile(m, 75, 0)


def curves_figure(runs: list[dict[str, Any]], plan: str, *, x: str = "evaluations") -> Figure | None:
    """Best-so-far per stage of ``plan``: median and IQR over seeds, one line per optimiser."""
    problems = {k: v for k, v in _stage_problems(runs).items() if k[0] == plan}
    if not problems:
        return None
    stages = [k[1] for k in problems]
    seen = []
    for r in runs:  # keep the plan's stage order
        if r["plan"] == plan:
            seen = [st["stage"] for st in r["stages"]]
            break
    stages = [s for s in seen if s in stages]
    cols = min(3, len(stages))
    rows = int(math.ceil(len(stages) / cols))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows), layout="constrained")
    FigureCanvasAgg(fig)
    for i, stage in enumerate(stages):
        ax = fig.add_subplot(rows, cols, i + 1)
        by_opt = problems[(plan, stage)]
        square = any(st["env_id"] == "UUVSquare" for sts in by_opt.values() for st in sts)
        for o in _optimizers(runs):
            sts = by_opt.get(o)
            if not sts:
                continue
            length = max(st["max"] for st in sts)
            med, lo, hi = _band([st["curve"] for st in sts], length)
            if x == "evaluations":
                xs = np.arange(1, length + 1)
            else:
                tmax = [np.concatenate([st["time"], np.full(length - len(st["time"]), st["time"][-1])]) for st in sts]
                xs = np.median(np.array(tmax), 0)
            (line,) = ax.plot(xs, med, label=o)
            ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
        thr = next(iter(by_opt.values()))[0]["threshold"]
        if thr is not None:
            ax.axhline(math.log(thr) if square else thr, color="k", ls="--", lw=0.8)
        if x == "evaluations":
            ax.set_xscale("log")
            ax.set_xlabel("evaluations")
        else:
            ax.set_xscale("log")
            ax.set_xlabel("wall time [s]")
        if not square:
            ax.set_yscale("log")
        ax.set_ylabel("best ln eTxIAE" if square else "best IAE")
        ax.set_title(stage)
        ax.grid(alpha=0.3)
        _plain_log_ticks(ax)
        if i == 0:
            ax.legend(fontsize=7)
    fig.suptitle(f"{plan}: best so far (median, IQR over seeds) against {x}")
    return fig


def ecdf_figure(runs: list[dict[str, Any]], plan: str) -> Figure | None:
    """ECDF of evaluations to reach each stage's threshold (unreached runs never count)."""
    problems = {k: v for k, v in _stage_problems(runs).items() if k[0] == plan}
    if not problems:
        return None
    stages = list(dict.fromkeys(k[1] for k in problems))
    cols = min(3, len(stages))
    rows = int(math.ceil(len(stages) / cols))
    fig = Figure(figsize=(4.2 * cols, 3.0 * rows), layout="constrained")
    FigureCanvasAgg(fig)
    for i, stage in enumerate(stages):
        ax = fig.add_subplot(rows, cols, i + 1)
        for o in _optimizers(runs):
            sts = problems[(plan, stage)].get(o)
            if not sts:
                continue
            length = max(st["max"] for st in sts)
            k = np.arange(1, length + 1)
            hits = np.array([st["evals_to_target"] or np.inf for st in sts])
            ax.step(k, (hits[None, :] <= k[:, None]).mean(1), where="post", label=o)
        ax.set_xscale("log")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("evaluations")
        ax.set_ylabel("share of runs at threshold")
        ax.set_title(stage)
        ax.grid(alpha=0.3)
        _plain_log_ticks(ax)
        if i == 0:
            ax.legend(fontsize=7)
    fig.suptitle(f"{plan}: evaluations to reach the paper's thresholds (ECDF over seeds)")
    return fig


def winrate_figure(opts: list[str], rate: np.ndarray) -> Figure:
    fig = Figure(figsize=(1.2 * len(opts) + 2, 1.0 * len(opts) + 1.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    im = ax.imshow(rate, vmin=0, vmax=1, cmap="RdBu")
    ax.set_xticks(range(len(opts)), opts, rotation=30)
    ax.set_yticks(range(len(opts)), opts)
    for i in range(len(opts)):
        for j in range(len(opts)):
            if i != j and np.isfinite(rate[i, j]):
                ax.text(j, i, f"{rate[i, j]:.2f}", ha="center", va="center", fontsize=8)
    ax.set_title("win rate of row over column")
    fig.colorbar(im, ax=ax, shrink=0.8)
    return fig


# ---------------------------------------------------------------------------------- report
def build_report(root: str | Path) -> Path:
    """Write ``summary.md``, the CSV files and the figures under ``root`` from ``root/records``."""
    root = Path(root)
    store = RecordStore(root)
    records = list(store.records())
    runs = _runs(records)
    failed = sorted((r for r in records if r.get("status") != "ok"), key=lambda r: r["key"])
    figs: list[str] = []

    perf_h, perf = performance_table(runs)
    cost_h, cost = cost_table(runs)
    score_h, scores = score_table(runs)
    tgt_h, tgts = target_table(runs)
    test_h, tests = rank_sum_tests(runs)
    opts, rate = winrate(runs)
    _write_csv(root / "performance.csv", perf_h, perf)
    _write_csv(root / "cost.csv", cost_h, cost)
    _write_csv(root / "scores.csv", score_h, scores)
    _write_csv(root / "targets.csv", tgt_h, tgts)
    _write_csv(root / "tests.csv", test_h, tests)
    _write_csv(root / "winrate.csv", ["optimizer", *opts], [[o, *[f"{v:.3f}" for v in rate[i]]] for i, o in enumerate(opts)])
    _write_csv(
        root / "runs.csv",
        ["key", "plan", "optimizer", "seed", "evaluations", "wall_s", "sim_s", "opt_s", "closing_completed",
         "closing_completion_s", "closing_log_etxiae"],
        [
            [r["key"], r["plan"], r["optimizer"], r["seed"], r["n"], f"{r['wall']:.3f}", f"{r['sim']:.3f}", f"{r['opt']:.3f}",
             r["tuned"]["completed"] if r["tuned"] else "", r["tuned"]["completion_time_s"] if r["tuned"] else "",
             r["tuned"]["log_cost"] if r["tuned"] else ""]
            for r in runs
        ],
    )
    for plan in _plans(runs):
        tag = "".join(c if c.isalnum() or c in "-_." else "-" for c in Path(plan).name.removesuffix(".toml"))
        for x in ("evaluations", "wall time"):
            fig = curves_figure(runs, plan, x=x)
            if fig is not None:
                name = f"curves_{tag}_{'evals' if x == 'evaluations' else 'time'}.png"
                fig.savefig(root / name, dpi=100)
                figs.append(name)
        fig = ecdf_figure(runs, plan)
        if fig is not None:
            fig.savefig(root / f"ecdf_{tag}.png", dpi=100)
            figs.append(f"ecdf_{tag}.png")
    if len(opts) > 1:
        winrate_figure(opts, rate).savefig(root / "winrate.png", dpi=100)
        figs.append("winrate.png")

    parts = [
        "# Benchmark report",
        "",
        f"{len(runs)} finished runs and {len(failed)} failed runs, read from `records/` "
        f"(optimizers: {', '.join(opts) or '-'}). Regenerate with `uuv-bench report {root}`.",
        "",
        "## Performance comparison (closing square evaluation, 300 s cap)",
        "",
        _table(perf_h, perf),
        "",
        "## Computational cost",
        "",
        "Wall time is ours on this machine, split into simulation and optimizer overhead; "
        "'Simulink-equivalent' is the evaluations times the original's cost per evaluation "
        "(49 s per step, 230 s per square episode). The paper's columns are its own figures.",
        "",
        _table(cost_h, cost),
        "",
        "## Evaluations to reach the paper's thresholds",
        "",
        _table(tgt_h, tgts),
        "",
        "## Normalised scores (0 = best cost found by any run, 1 = random search's median)",
        "",
        _table(score_h, scores),
        "",
        "## Win rates (row beats column on a stage and seed)",
        "",
        _table(["", *opts], [[o, *[("-" if i == j or not np.isfinite(rate[i, j]) else f"{rate[i, j]:.2f}")
                                  for j in range(len(opts))]] for i, o in enumerate(opts)]),
        "",
        "## Staged against simultaneous (Wilcoxon rank-sum)",
        "",
        _table(test_h, tests),
        "",
    ]
    if failed:
        parts += ["## Failed runs", "", _table(["key", "error"], [[r["key"], r.get("error", "")] for r in failed]), ""]
    if figs:
        parts += ["## Figures", ""] + [f"![{f}]({f})" for f in figs] + [""]
    path = root / "summary.md"
    path.write_text("\n".join(parts))
    return path
