"""The benchmark report, regenerated from the run records alone.

``build_report(root)`` reads ``root/records`` (damaged records are moved into
``records/damaged/`` and named), and writes ``summary.md``, one CSV per table
(:mod:`benchmarks.tables`) and PNG figures (:mod:`benchmarks.figures`). Every number comes
from the records, except the paper's figures (:mod:`tuners.paper`), labelled as such.
"""

from __future__ import annotations

import csv
import shlex
from collections import Counter
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import comparison as C
from benchmarks import tables as T
from benchmarks.figures import curves_figure, ecdf_figure, profiles_figure, winrate_figure
from benchmarks.grid import DEFAULT_OPTIMIZERS
from benchmarks.profiles import TAUS
from benchmarks.provenance import is_stale, provenance
from benchmarks.runs import Run, load_runs, plans_of
from benchmarks.stats import N_BOOT
from benchmarks.store import RecordStore
from tuners.paper import SIMULINK_S_PER_EVAL, SIMULTANEOUS, STAGED
from tuners.results import ClosingEvaluation
from uuv_envs.fileio import atomic_path, atomic_write_json, atomic_write_text

__all__ = ["build_report", "CSV_FILES", "model_based_closing", "load_robustness", "robustness_command",
           "ROBUSTNESS_FOLDER", "MODEL_BASED_FILE"]

#: The CSV files build_report writes (beside summary.md).
CSV_FILES = (
    "performance.csv",
    "cost.csv",
    "targets.csv",
    "success.csv",
    "paper_hits.csv",
    "anytime.csv",
    "data_profiles.csv",
    "performance_profiles.csv",
    "staged_vs_simultaneous.csv",
    "scores.csv",
    "winrate.csv",
    "runs.csv",
    "square_plans.csv",
    "verdict_by_vehicle.csv",
    "leaders_by_vehicle.csv",
)

CAN_AND_CANNOT = """\
* **Success rates** (Wilson score 95 % intervals): per optimiser and stage the seeds are
  independent trials, so the interval is a sound statement about the chance that a run
  reaches the threshold. The pooled per-plan stage rate counts the stages of one run as
  separate trials; they are not independent (a position stage starts from that run's own
  attitude gains), so that interval is too narrow; the per-run rate (every threshold of the
  plan reached) is the sound one. With 10 seeds an interval spans about +-0.3: only large
  differences show.
* **Evaluations to threshold**: runs that did not reach the threshold are right-censored at
  the budget; the median is exact while fewer than half are censored and reads `>budget`
  otherwise. The percentile bootstrap over the seeds (seeded, {n_boot} resamples) is rough
  for 10 seeds (the median takes few distinct values). It cannot rank optimisers that both
  miss the threshold in most runs: use the anytime table for those.
* **Anytime (best so far at equal evaluation counts)**: compares optimisers at the same cost
  without any threshold. A run that stopped at its threshold keeps its last best value, which
  favours no one at counts below the stop and is exact above it.
* **Data and performance profiles** (Moré and Wild 2009): each (plan, stage, seed) is a
  problem. Our optimisers draw their own first points, so `f(x0)` is the median over
  optimisers of their first value, and `f_L` the best value any optimiser found; the profiles
  say how often and how fast each optimiser closes the fraction `1 - tau` of that gap, relative
  to the field that ran, not to the true optimum. Position stages of the staged plan start
  from each optimiser's own attitude gains, so they are the same stage but not exactly the
  same function across optimisers.
* **Staged against simultaneous**: the test compares the closing square ln eTxIAE (the
  paper's performance measure) of the two plans at their own budgets ({budgets}): a
  Wilcoxon-Mann-Whitney rank-sum test, two-sided, with the
  probability that a staged run beats a simultaneous one and the shift of medians, each with a
  seeded bootstrap interval. This test can fail: the staged plan has the smaller budget, so a
  simultaneous plan that tunes better shows as P < 0.5 and a positive shift. It cannot say
  which plan needs fewer evaluations to reach a common quality: the staged plan's square
  quality is observable only after all its stages, so no "evaluations to quality" exists for
  it. Evaluations used and wall time are shown as medians only: each is capped by its plan's
  budget, so "the staged plan uses fewer evaluations" cannot lose and is not a
  test. p-values are not corrected for the several optimisers tested.
"""


def _table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    return T.markdown_table(header, list(rows))


#: Where ``uuv-bench robustness --out ROOT`` writes its table, inside ROOT.
ROBUSTNESS_FOLDER = "robustness"
#: The model-based closing evaluation, cached beside the records (recomputed for other source code).
MODEL_BASED_FILE = "model_based.json"


#: (source hash, cap) -> the model-based closing, once per process (the design takes seconds).
_MODEL_BASED: dict[tuple[str, float], ClosingEvaluation] = {}


def model_based_closing(root: Path, cap_s: float = 300.0) -> tuple[ClosingEvaluation | None, str]:
    """The model-based gains (:func:`uuv_envs.analysis.design.design_gains`, zero evaluations) flown on the square.

    The same closing evaluation as the manual gains' (:func:`tuners.runner.closing_evaluation`,
    ``cap_s`` cap). Cached in ``root/model_based.json`` with the provenance of the code that made
    it and recomputed when the source differs. Returns ``(closing, note)``: ``closing`` is None
    when the design cannot be made here (the ``analysis`` extra missing, or the design raising),
    and ``note`` says why.
    """
    import json

    path = root / MODEL_BASED_FILE
    current = provenance()
    try:
        cached = json.loads(path.read_text())
        if not is_stale(cached, current) and cached.get("cap_s") == cap_s:
            return ClosingEvaluation.from_dict(cached["closing"]), ""
    except (OSError, ValueError, KeyError, TypeError):
        pass
    key = (current["source_hash"], float(cap_s))
    c = _MODEL_BASED.get(key)
    if c is None:
        try:
            from uuv_envs.analysis.design import design_gains

            gains, _ = design_gains()
        except ImportError as exc:
            return None, f"the model-based row needs the 'analysis' extra ({exc})."
        except Exception as exc:  # noqa: BLE001 - a failing design must not cost the whole report
            return None, f"the model-based design failed here ({type(exc).__name__}: {exc})."
        from tuners.runner import closing_evaluation

        c = _MODEL_BASED[key] = closing_evaluation(np.asarray(gains, dtype=float), "model-based", cap_s=cap_s)
    atomic_write_json(path, {"provenance": current, "cap_s": cap_s, "closing": c.to_dict()}, indent=1)
    return c, ""


def load_robustness(root: Path) -> dict[str, Any] | None:
    """``root/robustness/robustness.json`` (:mod:`benchmarks.studies.robustness`), or None when absent or unreadable."""
    import json

    try:
        data = json.loads((root / ROBUSTNESS_FOLDER / "robustness.json").read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("rows"), list) else None


def robustness_command(data: dict[str, Any] | None, root: Path) -> str:
    """The ``uuv-bench robustness`` command that makes (or remakes) the table in ``root``."""
    if data is None:
        return f"uuv-bench robustness --seeds 10 --optimizers tpe,cmaes --out {shlex.quote(str(root))}"
    tuned = [r for r in data["rows"] if r.get("plan") != "manual"]
    opts = list(dict.fromkeys(str(r["optimizer"]) for r in tuned)) or ["tpe", "cmaes"]
    seeds = max((int(r["seed"]) for r in tuned), default=9) + 1
    argv = ["--seeds", str(seeds), "--optimizers", ",".join(opts)]
    h, t = data.get("heldout", {}), data.get("train", {})
    defaults = (("--budget-scale", data.get("budget_scale"), 1.0), ("--scenarios", h.get("name"), "all"),
                ("--aggregate", t.get("aggregate"), "cvar:0.9"), ("--train-n", t.get("n"), 16),
                ("--heldout-n", h.get("n"), 200), ("--heldout-seed", h.get("seed"), 1000))
    for flag, value, default in defaults:
        if value is not None and value != default:
            argv += [flag, f"{value:g}" if isinstance(value, float) else str(value)]
    return "uuv-bench robustness " + shlex.join([*argv, "--out", str(root)])


def _robustness_section(root: Path) -> list[str]:
    from benchmarks.studies.robustness import setup_text

    data = load_robustness(root)
    head = ["## Robustness: nominal-tuned against robust-tuned gains on held-out scenarios", ""]
    if data is None:
        return head + [
            f"No robustness table in this folder yet. `{robustness_command(None, root)}` makes it (paper-staged "
            "against paper-staged-robust, each final gain set flown over the same 200 held-out scenarios; about "
            f"20-30 min on 2 cores), and the next `uuv-bench report {shlex.quote(str(root))}` shows it here.", ""]
    rows = data["rows"]
    hashes = Counter((r.get("provenance") or {}).get("source_hash") or r.get("source_hash") for r in rows)
    made = "; ".join(f"{n} row(s) by {'no recorded source' if h is None else f'source `{h[:16]}`'}"
                     for h, n in hashes.most_common())
    lib = (data.get("provenance") or {}).get("libraries") or {}
    return head + [
        setup_text(data.get("heldout", {}), data.get("train", {}), float(data.get("budget_scale", 1.0))),
        f"From `{ROBUSTNESS_FOLDER}/robustness.json` ({made}"
        + (f"; {', '.join(f'{k} {v}' for k, v in lib.items())}" if lib else "")
        + f"); per gain set in `{ROBUSTNESS_FOLDER}/robustness.csv`. Remake with `{robustness_command(data, root)}`.",
        "",
        _table(*T.robustness_table(rows)),
        "",
        "The pooled Wilson interval counts every flight as an independent trial; the runs share the held-out "
        "scenarios and a run's flights share its gains, so it describes these runs and is narrower than the "
        "run-to-run spread. The bootstrap interval over the seeds (independent runs) is the one for a new run. "
        "Completion times are inf where a scenario was not completed within the cap.",
        "",
    ]


def _write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    with atomic_path(path) as tmp, tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def _save_figure(fig: Any, path: Path) -> None:
    """Write a matplotlib figure to ``path`` atomically (a symbolic link there is replaced, not followed)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)


def _tag(plan: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in Path(plan).name.removesuffix(".toml"))


def grid_command(records: Sequence[dict[str, Any]], root: Path) -> str:
    """The ``uuv-bench`` command that regenerates the grid these records came from.

    Runs with and without ``--full-budget`` need a command each; they are joined by ``&&``.
    """
    specs = [r["spec"] for r in records]
    if not specs:
        return f"uuv-bench report {shlex.quote(str(root))}"
    full = [r for r in records if r["spec"].get("full_budget")]
    if full and len(full) < len(records):
        rest = [r for r in records if not r["spec"].get("full_budget")]
        return grid_command(rest, root) + " && " + grid_command(full, root)
    opts = sorted({s["optimizer"] for s in specs},
                  key=lambda o: (DEFAULT_OPTIMIZERS.index(o) if o in DEFAULT_OPTIMIZERS else len(DEFAULT_OPTIMIZERS), o))
    names = {s["plan"] for s in specs}
    plans = [p for p in (STAGED, SIMULTANEOUS) if p in names] + sorted(names - {STAGED, SIMULTANEOUS})
    seeds = max(int(s["seed"]) for s in specs) + 1
    argv = ["--optimizers", ",".join(opts), "--plans", ",".join(plans), "--seeds", str(seeds)]
    scales = sorted({float(s.get("budget_scale", 1.0)) for s in specs})
    if len(scales) == 1 and scales != [1.0]:
        argv += ["--budget-scale", f"{scales[0]!r}"]
    opt_sets = {s["optimizer"]: s.get("options") for s in specs if s.get("options")}
    if opt_sets:
        import json

        argv += ["--options", json.dumps(opt_sets, sort_keys=True, separators=(",", ":"))]
    if full:
        argv.append("--full-budget")
    return "uuv-bench " + shlex.join([*argv, "--out", str(root)])


def _budgets(runs: Sequence[Run]) -> str:
    """'N evaluations staged against M simultaneous', from the runs' stage budgets."""
    tot = {}
    for plan in (STAGED, SIMULTANEOUS):
        r = next((r for r in runs if r.plan == plan), None)
        tot[plan] = sum(st.budget for st in r.stages) if r else None
    if None in tot.values():
        return "900 evaluations staged against 1000 simultaneous in the paper's protocol"
    return f"{tot[STAGED]} evaluations staged against {tot[SIMULTANEOUS]} simultaneous"


def _provenance_lines(records: Sequence[dict[str, Any]]) -> list[str]:
    """Which source (sha256 prefix) and library versions made the records; a warning when they differ."""
    def prov(r):
        return r.get("provenance") if isinstance(r.get("provenance"), dict) else {}

    hashes = Counter(prov(r).get("source_hash") for r in records)
    lines = []
    if len(hashes) > 1:
        lines.append(f"**Warning: these records were made by {len(hashes)} different versions of the code**; "
                     "`uuv-bench --rerun-stale` reruns those not made by the current checkout.")
    for h, n in hashes.most_common():
        label = "no recorded source (made before records carried provenance)" if h is None else f"source `{h[:16]}`"
        lines.append(f"* {n} record(s) made by {label}")
    libs = Counter(tuple(sorted((prov(r).get("libraries") or {}).items())) for r in records if prov(r))
    for libset, n in libs.most_common():
        lines.append(f"* {n} record(s) with " + ", ".join(f"{k} {v}" for k, v in libset))
    machines = Counter(_machine_label(prov(r).get("machine")) for r in records if prov(r).get("machine"))
    for label, n in machines.most_common():
        lines.append(f"* {n} record(s) on {label}")
    return lines


def _machine_label(machine: dict[str, Any]) -> str:
    """'CPU, cores, BLAS kernels' of a record's machine (GP trajectories depend on the BLAS kernel)."""
    blas = sorted({f"{b.get('internal_api')} {b.get('version')} ({b.get('architecture')})"
                   for b in machine.get("blas") or () if b.get("user_api") == "blas"})
    return (f"{machine.get('cpu')} ({machine.get('machine')}, {machine.get('cpu_count')} cores), BLAS "
            + (", ".join(blas) or "unknown"))


def _names(cell: str) -> str:
    return "none" if cell == "-" else cell


def verdict_lines(verdict: T.Table, leaders: T.Table) -> list[str]:
    """The verdict per vehicle, a few sentences each: which plan wins for which optimisers, and who leads each plan.

    From :func:`benchmarks.tables.verdict_table` (two-sided rank-sum p < 0.05 on the closing ln eTxIAE) and
    :func:`benchmarks.tables.leaders_table` (medians with bootstrap 95 % intervals). Markdown: one bullet
    per vehicle, one sub-bullet per comparison and one for the leaders.
    """
    vh, vrows = verdict
    lh, lrows = leaders
    out: list[str] = []
    vehicles = list(dict.fromkeys([r[0] for r in vrows] + [r[0] for r in lrows]))
    for v in vehicles:
        out.append(f"* **{v}**")
        for r in vrows:
            d = dict(zip(vh, r))
            if d["vehicle"] == v:
                out.append(f"    * against {d['other plan']}, {d['basis']}: the staged plan is better for "
                           f"{_names(d['staged better'])}; alike for {_names(d['alike'])}; worse for "
                           f"{_names(d['other better'])}.")
        by_plan: dict[str, list[str]] = {}
        for r in lrows:
            d = dict(zip(lh, r))
            if d["vehicle"] == v and int(d["rank"]) <= 2:
                by_plan.setdefault(d["plan"], []).append(f"{d['optimizer']} {d['closing median ln eTxIAE [95% CI]']}")
        if by_plan:
            out.append("    * lowest median closing ln eTxIAE [95 % CI]: "
                       + "; ".join(f"{plan}: {', '.join(t)}" for plan, t in by_plan.items()) + ".")
    return out


def _sentences(comparison: T.Table, success: T.Table) -> list[str]:
    out = []
    h, rows = comparison
    for r in rows:
        d = dict(zip(h, r))
        out.append(
            f"* {d['vehicle']}, {d['optimizer']}, {d['staged plan']} against {d['other plan']} ({d['basis']}): ln eTxIAE, staged "
            f"median {d['staged median ln eTxIAE']} against {d['other median ln eTxIAE']}; shift "
            f"{d['shift (staged - other) [95% CI]']}; P(a staged run beats the other) = "
            f"{d['P(staged better) [95% CI]']}; Mann-Whitney U = {d['U']}, two-sided p = {d['p-value']} "
            f"(n = {d['n staged']} and {d['n other']})."
        )
    h, rows = success
    for r in rows:
        d = dict(zip(h, r))
        out.append(f"* {d['optimizer']} on {d['plan']}: runs reaching every threshold "
                   f"{d['runs reaching every threshold [95% CI]']} (Wilson 95 %).")
    return out


def _write_figures(root: Path, runs: Sequence[Run], times: Any, dims: Sequence[int], solvers: Sequence[str],
                   opts: Sequence[str], rate: np.ndarray) -> list[str]:
    """Write the report's PNG figures under ``root``; returns their file names."""
    figs: list[str] = []
    for plan in plans_of(runs):
        for x in ("evaluations", "wall time"):
            fig = curves_figure(runs, plan, x=x)
            if fig is not None:
                name = f"curves_{_tag(plan)}_{'evals' if x == 'evaluations' else 'time'}.png"
                _save_figure(fig, root / name)
                figs.append(name)
        fig = ecdf_figure(runs, plan)
        if fig is not None:
            _save_figure(fig, root / f"ecdf_{_tag(plan)}.png")
            figs.append(f"ecdf_{_tag(plan)}.png")
    fig = profiles_figure(times, dims, solvers)
    if fig is not None:
        _save_figure(fig, root / "profiles.png")
        figs.append("profiles.png")
    if len(opts) > 1:
        _save_figure(winrate_figure(opts, rate), root / "winrate.png")
        figs.append("winrate.png")
    return figs


def build_report(root: str | Path, *, figures: bool = True, html: bool = False) -> Path:
    """Write ``summary.md``, the CSV files and the figures under ``root`` from ``root/records``.

    ``figures=False`` leaves the PNG figures out (they take most of the time: seconds per figure),
    for a quick look at the tables. ``html=True`` also writes ``summary.html``, the same report as
    one self-contained page (:mod:`benchmarks.html_report`). Returns the Markdown file's path.
    """
    root = Path(root)
    store = RecordStore(root)
    scan = store.scan(quarantine=True)
    records = [r.record for r in scan.records]
    runs: list[Run] = load_runs(scan.records)
    failed = sorted((r for r in records if r.get("status") != "ok"), key=lambda r: r["key"])
    damaged_dir = store.folder / "damaged"
    damaged = sorted(p.name for p in damaged_dir.iterdir()) if damaged_dir.is_dir() else []

    designed, designed_note = model_based_closing(root)
    perf = T.performance_table(runs, designed=[designed] if designed is not None else [])
    cost = T.cost_table(runs)
    scores = T.score_table(runs)
    targets = T.target_table(runs)
    success = T.success_table(runs)
    hits = T.paper_hits_table(runs)
    anytime = T.anytime_table(runs)
    (dprof, pprof, times) = T.profile_tables(runs)
    problems, solvers, left_out = T.profile_problems(runs)
    comparison = C.plan_comparison_table(runs)
    square = C.square_table(runs)
    verdict = C.verdict_table(comparison)
    leaders = C.leaders_table(runs)
    opts, rate = T.winrate(runs)
    win = (["optimizer", *opts], [[o, *[f"{v:.3f}" for v in rate[i]]] for i, o in enumerate(opts)])
    run_rows = (
        ["key", "plan", "optimizer", "seed", "evaluations", "wall_s", "sim_s", "opt_s", "closing_completed",
         "closing_completion_s", "closing_log_etxiae", "source_hash"],
        [[r.key, r.plan, r.optimizer, r.seed, r.n, f"{r.wall:.3f}", f"{r.sim:.3f}", f"{r.opt:.3f}",
          r.tuned.completed if r.tuned else "", r.tuned.completion_time_s if r.tuned else "",
          r.tuned.log_cost if r.tuned else "", (r.provenance or {}).get("source_hash", "")] for r in runs],
    )
    tables = dict(zip(CSV_FILES, (perf, cost, targets, success, hits, anytime, dprof, pprof, comparison, scores, win,
                                  run_rows, square, verdict, leaders)))
    for name, (h, rows) in tables.items():
        _write_csv(root / name, h, rows)

    figs = _write_figures(root, runs, times, [p.dim for p in problems], solvers, opts, rate) if figures else []

    regen = f"uuv-bench report {shlex.quote(str(root))}"
    parts = [
        "# Benchmark report",
        "",
        f"{len(runs)} finished runs and {len(failed)} failed runs, read from `records/` "
        f"(optimizers: {', '.join(opts) or '-'}).",
        "",
        f"* Regenerate this report from the records: `{regen}`",
        f"* Rerun the grid (finished runs are reused): `{grid_command(records, root)}`",
        "",
        *_provenance_lines(records),
        "",
    ]
    if damaged:
        parts += [f"**{len(damaged)} damaged record file(s)** were moved into `records/damaged/` (kept, and their "
                  "runs rerun by the next `uuv-bench`): " + ", ".join(f"`{n}`" for n in damaged), ""]
    parts += [
        "## Verdict",
        "",
        "Per vehicle, from the closing flights of the tuned gains (the paper's ln eTxIAE, 300 s cap; two-sided "
        "rank-sum test, p < 0.05) and the optimisers' medians with bootstrap 95 % intervals:",
        "",
        *(verdict_lines(verdict, leaders) or ["* (no finished runs yet)"]),
        "",
        "## Statistical results",
        "",
        f"Each interval is 95 %; bootstrap intervals are seeded ({N_BOOT} resamples). Regenerate with `{regen}`.",
        "",
        *(_sentences(comparison, success) or ["* (no run of both paper plans with one optimiser yet)"]),
        "",
        "## The verdict by vehicle",
        "",
        "Per vehicle and comparison, the optimisers for which the staged plan is better, alike or worse "
        "(two-sided rank-sum test of the closing ln eTxIAE, p < 0.05; the rows of the staged-against-simultaneous "
        "table below), then the optimisers ranked by their median closing ln eTxIAE on each plan.",
        "",
        _table(*verdict),
        "",
        _table(*leaders),
        "",
        "## What each test can and cannot show",
        "",
        CAN_AND_CANNOT.format(n_boot=N_BOOT, budgets=_budgets(runs)),
        "## Performance comparison (closing square evaluation, 300 s cap)",
        "",
        "The `model-based` row flies the gains of `uuv_envs.analysis.design.design_gains()` (loop shaping on "
        "the linearised plant, zero tuning evaluations) with the same closing evaluation as the manual gains."
        + (f" Left out here: {designed_note}" if designed_note else ""),
        "",
        _table(*perf),
        "",
        *_robustness_section(root),
        "## Computational cost",
        "",
        "Wall time is ours on this machine, split into simulation and optimizer overhead; "
        "'Simulink-equivalent' is the evaluations times the original's cost per evaluation "
        f"({SIMULINK_S_PER_EVAL['step']:g} s per step, {SIMULINK_S_PER_EVAL['square']:g} s per square episode). "
        "The paper's columns are its own figures.",
        "",
        _table(*cost),
        "",
        "## Staged against simultaneous (ln eTxIAE, rank-sum test at the plans' own budgets and at equal counts)",
        "",
        "Own budgets: the closing flights of each plan as run, with its threshold stops. Equal counts (runs "
        "made with `--full-budget`): the staged plan's 900 evaluations against the best gains of the "
        f"simultaneous plan after the same {C.EQUAL_COUNT}; see `benchmarks.comparison.plan_comparison_table`.",
        "",
        _table(*comparison),
        "",
        "## The square plans: completing gains, 6e21 and the closing (paper's cost; Wilson and bootstrap 95 %)",
        "",
        "Every figure is on the paper's eTxIAE, also for the plans whose optimiser was told the progress cost "
        "(docs/objectives.md). Evaluation counts are censored at the budget (`>N`: not reached in half the runs).",
        "",
        _table(*square),
        "",
        "## Success rates per plan (Wilson 95 %)",
        "",
        _table(*success),
        "",
        "## Threshold hits on the paper's stage groups, beside the recorded MATLAB runs",
        "",
        _table(*hits),
        "",
        "## Evaluations to the paper's thresholds (censored at the budget; bootstrap 95 % intervals)",
        "",
        _table(*targets),
        "",
        "## Best so far at equal evaluation counts (median over seeds, bootstrap 95 % intervals)",
        "",
        _table(*anytime),
        "",
        f"## Data profiles (share of {len(problems)} stage problems solved within a budget of simplex gradients)",
        "",
        f"Tolerances tau = {', '.join(f'{t:g}' for t in TAUS)} on the scale f(x0) - f_L of each problem."
        + (f" {left_out} (plan, stage, seed) left out: not run by every optimizer." if left_out else ""),
        "",
        _table(*dprof),
        "",
        "## Performance profiles (share of problems solved within a ratio of the fastest optimizer's evaluations)",
        "",
        _table(*pprof),
        "",
        "## Normalised scores (0 = best value found by any run, 1 = random search's median)",
        "",
        _table(*scores),
        "",
        "## Win rates (row beats column on a stage and seed)",
        "",
        _table(["", *opts], [[o, *[("-" if i == j or not np.isfinite(rate[i, j]) else f"{rate[i, j]:.2f}")
                                  for j in range(len(opts))]] for i, o in enumerate(opts)]),
        "",
    ]
    if failed:
        parts += ["## Failed runs", "", "Tracebacks: the `traceback` field of each record file in `records/`.", "",
                  _table(["key", "error"], [[r["key"], r.get("error", "")] for r in failed]), ""]
    if figs:
        parts += ["## Figures", ""] + [line for f in figs for line in (f"![{f}]({f})", "")]
    text = "\n".join(parts)
    path = atomic_write_text(root / "summary.md", text)
    if html:
        from benchmarks.html_report import write_html

        write_html(root, text)
    return path
