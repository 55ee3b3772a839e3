"""The benchmark report: from ``root/records`` and the flights beside them to ``summary.md``, CSV files and figures.

:func:`build_report` reads the records (damaged ones are moved into ``records/damaged/`` and
named), completes ``closing_flights.json`` (:mod:`benchmarks.report.flights`: the closing flights
the equal-count comparison and the model-based rows need, which no record holds), computes every
table from those two (:func:`report_tables`), assembles the :class:`~benchmarks.report.document.Report`
(:func:`make_report`) and writes it once as Markdown and, if asked, once as HTML, with one CSV per
table. The safety section's judgements that old records lack (their envelope values) and the
closing flights under a specification are made once into ``judged_envelopes.json``
(:mod:`benchmarks.report.judging`). Every number comes from the records and those two files,
except the paper's figures (:mod:`tuners.paper`), labelled as such.
"""

from __future__ import annotations

import csv
import shlex
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.report import comparison as C
from benchmarks.report import flights as F
from benchmarks.report import judging as J
from benchmarks.report import risk as RK
from benchmarks.report import safety as SF
from benchmarks.report import sections as S
from benchmarks.report import tables as T
from benchmarks.report.cells import Column, Table
from benchmarks.report.commands import grid_command, provenance_blocks
from benchmarks.report.document import Bullets, Code, Item, Paragraph, Report, prose
from benchmarks.report.figures import curves_figure, ecdf_figure, profiles_figure, winrate_figure
from benchmarks.report.profiles import TAUS
from benchmarks.report.runs import Run, load_runs, optimizers_of, plans_of, vehicles_of
from benchmarks.store import RecordStore
from tuners.paper import SIMULINK_S_PER_EVAL
from uuv_envs.fileio import atomic_path, atomic_write_text

__all__ = ["build_report", "report_tables", "make_report", "ReportTables", "CSV_FILES"]

#: The CSV files build_report writes (beside summary.md), one per table of :class:`ReportTables`.
CSV_FILES = (
    "performance.csv", "cost.csv", "targets.csv", "success.csv", "paper_hits.csv", "anytime.csv", "data_profiles.csv",
    "performance_profiles.csv", "staged_vs_simultaneous.csv", "scores.csv", "winrate.csv", "runs.csv",
    "square_plans.csv", "verdict_by_vehicle.csv", "leaders_by_vehicle.csv", "safety.csv", "specification.csv",
    "unsafe_staged_vs_simultaneous.csv", "unsafe_verdict.csv", "unsafe_leaders.csv",
)


@dataclass(frozen=True, kw_only=True)
class ReportTables:
    """Every table of a report, the comparisons and verdicts they come from, and what the profiles need."""

    performance: Table
    cost: Table
    targets: Table
    success: Table
    paper_hits: Table
    anytime: Table
    data_profiles: Table
    performance_profiles: Table
    comparisons: tuple[C.Comparison, ...]
    staged_vs_simultaneous: Table
    verdicts: tuple[C.Verdict, ...]
    verdict_by_vehicle: Table
    leaders_by_vehicle: Table
    square_plans: Table
    scores: Table
    winrate: Table
    runs: Table
    safety: Table
    specification: Table
    unsafe_staged_vs_simultaneous: Table
    unsafe_verdict: Table
    unsafe_leaders: Table
    times: dict[float, np.ndarray]
    n_problems: int
    left_out: int
    design_notes: tuple[str, ...] = ()
    safety_notes: tuple[str, ...] = ()

    def csv_tables(self) -> dict[str, Table]:
        """CSV file name -> table (:data:`CSV_FILES`)."""
        return {name: getattr(self, name.removesuffix(".csv")) for name in CSV_FILES}


_RUNS = (
    Column("key", "key"), Column("vehicle", "vehicle"), Column("plan", "plan"), Column("optimizer", "optimizer"),
    Column("seed", "seed"), Column("evaluations", "evaluations"), Column("wall_s", "wall_s", "{:.3f}"),
    Column("sim_s", "sim_s", "{:.3f}"), Column("opt_s", "opt_s", "{:.3f}"), Column("closing_completed", "closing_completed"),
    Column("closing_completion_s", "closing_completion_s", "{!r}"),
    Column("closing_log_etxiae", "closing_log_etxiae", "{!r}"), Column("source_hash", "source_hash"),
)


def runs_table(runs: Sequence[Run]) -> Table:
    """One row per run: its identity, evaluations, times and closing flight."""
    return Table(_RUNS, [[r.key, r.vehicle, r.plan, r.optimizer, r.seed, r.n, r.wall, r.sim, r.opt,
                          r.tuned.completed if r.tuned else None, r.tuned.completion_time_s if r.tuned else None,
                          r.tuned.log_cost if r.tuned else None, (r.provenance or {}).get("source_hash")]
                         for r in runs])


def _shipped_contents(runs: Sequence[Run]) -> list[tuple[str, str, str]]:
    """(label, vehicle name, content digest) of each vehicle the runs flew whose content is recorded.

    The model-based rows are designed for these (a vehicle file of a plan's record is identified
    by the plan's digest alone, not by its content: it has none).
    """
    out = []
    for v in vehicles_of(runs):
        r = next(r for r in runs if r.vehicle == v)
        digest = r.vehicle_content[1]
        if isinstance(digest, str) and not digest.startswith("plan "):
            out.append((v, r.result.vehicle, digest))
    return out


def report_tables(runs: list[Run], flights: F.Flights, design_notes: Sequence[str] = (),
                  safety_notes: Sequence[str] = ()) -> ReportTables:
    """Every table of the report, from the runs (their safety judged: :func:`benchmarks.report.judging.judge_runs`)
    and the flights alone."""
    designed = [(label, flights.designed[F.design_key(digest, 300.0)]) for label, _, digest in _shipped_contents(runs)
                if F.design_key(digest, 300.0) in flights.designed]
    dprof, pprof, times = T.profile_tables(runs)
    problems, _, left_out = T.profile_problems(runs)
    comps = C.comparisons(runs, flights)
    verdicts = C.verdict(comps)
    opts, rate = T.winrate(runs)
    risks = RK.risk_comparisons(runs)
    return ReportTables(
        performance=T.performance_table(runs, designed), cost=T.cost_table(runs), targets=T.target_table(runs),
        success=T.success_table(runs), paper_hits=T.paper_hits_table(runs), anytime=T.anytime_table(runs),
        data_profiles=dprof, performance_profiles=pprof, comparisons=tuple(comps),
        staged_vs_simultaneous=C.comparison_table(comps), verdicts=tuple(verdicts),
        verdict_by_vehicle=C.verdict_table(verdicts), leaders_by_vehicle=C.leaders_table(runs),
        square_plans=C.square_table(runs), scores=T.score_table(runs), winrate=T.winrate_table(opts, rate),
        runs=runs_table(runs), safety=SF.safety_table(runs), specification=SF.specification_table(runs),
        unsafe_staged_vs_simultaneous=RK.risk_comparison_table(risks), unsafe_verdict=RK.risk_verdict_table(risks),
        unsafe_leaders=RK.risk_leaders_table(runs), times=times,
        n_problems=len(problems), left_out=left_out, design_notes=tuple(design_notes), safety_notes=tuple(safety_notes),
    )


def _write_csv(path: Path, table: Table) -> None:
    with atomic_path(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerows(table.csv_rows())


def _save_figure(fig: Any, path: Path) -> None:
    """Write a matplotlib figure to ``path`` atomically (a symbolic link there is replaced, not followed)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)


def _tag(plan: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in Path(plan).name.removesuffix(".toml"))


def write_figures(root: Path, runs: Sequence[Run], t: ReportTables) -> list[str]:
    """Write the report's PNG figures under ``root``; returns their file names."""
    figs: list[str] = []

    def save(fig: Any, name: str) -> None:
        if fig is not None:
            _save_figure(fig, root / name)
            figs.append(name)

    for plan in plans_of(runs):
        for x in ("evaluations", "wall time"):
            save(curves_figure(runs, plan, x=x), f"curves_{_tag(plan)}_{'evals' if x == 'evaluations' else 'time'}.png")
        save(ecdf_figure(runs, plan), f"ecdf_{_tag(plan)}.png")
    problems, solvers, _ = T.profile_problems(list(runs))
    save(profiles_figure(t.times, [p.dim for p in problems], solvers), "profiles.png")
    opts, rate = T.winrate(list(runs))
    if len(opts) > 1:
        save(winrate_figure(opts, rate), "winrate.png")
    save(SF.unsafe_figure(runs), "unsafe.png")
    return figs


def _opening(runs: Sequence[Run], records: Sequence[dict[str, Any]], failed: int, root: Path,
             damaged: Sequence[str]) -> tuple[Paragraph | Bullets, ...]:
    opts = optimizers_of(runs)
    regen = f"uuv-bench report {shlex.quote(str(root))}"
    blocks: list[Paragraph | Bullets] = [
        Paragraph((f"{len(runs)} finished runs and {failed} failed runs, read from ", Code("records/"),
                   f" (optimizers: {', '.join(opts) or '-'}).")),
        Bullets((Item(("Regenerate this report from the records: ", Code(regen))),
                 Item(("Rerun the grid (finished runs are reused): ", Code(grid_command(records, root)))))),
    ]
    if damaged:
        blocks.append(Paragraph((f"{len(damaged)} damaged record file(s) were moved into ", Code("records/damaged/"),
                                 " (kept, and their runs rerun by the next uuv-bench): " + ", ".join(damaged))))
    return tuple(blocks)


def make_report(root: Path, runs: list[Run], records: Sequence[dict[str, Any]], t: ReportTables, *,
                failed: Sequence[dict[str, Any]] = (), damaged: Sequence[str] = (), figures: Sequence[str] = ()) -> Report:
    """The report's document: every section, from the tables (module docstring)."""
    regen = f"uuv-bench report {shlex.quote(str(root))}"
    robustness, _ = S.robustness_section(root)
    sections = [
        S.verdict_section(t.verdicts, t.leaders_by_vehicle),
        S.statistics_section(t.comparisons, t.success, regen),
        S.text_section("The verdict by vehicle", "headline",
                       "Per vehicle and comparison, the optimisers for which the staged plan is better, alike or worse "
                       "(two-sided rank-sum test of the closing ln eTxIAE, p < 0.05; the rows of the staged-against-"
                       "simultaneous table below), then the optimisers ranked by their median closing ln eTxIAE on each "
                       "plan.", t.verdict_by_vehicle, t.leaders_by_vehicle),
        S.can_and_cannot_section(runs),
        S.text_section("Performance comparison (closing square evaluation, 300 s cap)", "headline",
                       Paragraph(prose("Each vehicle's `manual` row flies its own manual gains; the paper's figures "
                                         "stand beside VITA-1's rows only. The `model-based` rows fly, per shipped "
                                         "vehicle, the gains of `uuv_envs.analysis.design.design_gains()` (loop "
                                         "shaping on the linearised plant, zero tuning evaluations) with the same "
                                         "closing evaluation.")
                                 + ((" Left out here: " + " ".join(t.design_notes),) if t.design_notes else ())),
                       t.performance),
        robustness,
        S.text_section("Computational cost", "detail",
                       "Wall time is ours on this machine, split into simulation and optimizer overhead; "
                       "'Simulink-equivalent' is the evaluations times the original's cost per evaluation "
                       f"({SIMULINK_S_PER_EVAL['step']:g} s per step, {SIMULINK_S_PER_EVAL['square']:g} s per square "
                       "episode). The paper's columns are its own figures.", t.cost),
        S.text_section("Staged against simultaneous (ln eTxIAE, rank-sum test at the plans' own budgets and at equal "
                       "counts)", "headline",
                       "Own budgets: the closing flights of each plan as run, with its threshold stops. Equal counts "
                       "(runs made with `--full-budget`): the staged plan's whole budget as run against the best gains "
                       "of each simultaneous plan after as many evaluations (the count is in each row's basis), valued "
                       "by their closing flight (`closing_flights.json`); see "
                       "`benchmarks.report.comparison.comparisons`.", t.staged_vs_simultaneous),
        S.text_section("The square plans: completing gains, 6e21 and the closing (paper's cost; Wilson and bootstrap "
                       "95 %)", "headline",
                       "Every figure is on the paper's eTxIAE, also for the plans whose optimiser was told the progress "
                       "cost (docs/objectives.md). Evaluation counts are censored at the budget (`>N`: not reached in "
                       "half the runs).", t.square_plans),
        S.safety_section(t.safety, t.specification, t.safety_notes, t.unsafe_verdict, t.unsafe_leaders),
        S.text_section("Unsafe evaluations per run, staged against simultaneous (rank-sum test, whole campaign and "
                       "equal counts)", "detail",
                       "Each row: the unsafe evaluations per run of the staged plan against one simultaneous plan of "
                       "the same kind (with or without a specification), one optimiser; see "
                       "`benchmarks.report.risk.risk_comparisons`.", t.unsafe_staged_vs_simultaneous),
        S.text_section("Success rates per plan (Wilson 95 %)", "detail", t.success),
        S.text_section("Threshold hits on the paper's stage groups, beside the recorded MATLAB runs", "detail",
                       t.paper_hits),
        S.text_section("Evaluations to the paper's thresholds (censored at the budget; bootstrap 95 % intervals)",
                       "detail", t.targets),
        S.text_section("Best so far at equal evaluation counts (median over seeds, bootstrap 95 % intervals)", "detail",
                       t.anytime),
        S.text_section(f"Data profiles (share of {t.n_problems} stage problems solved within a budget of simplex "
                       "gradients)", "detail",
                       Paragraph((f"Tolerances tau = {', '.join(f'{x:g}' for x in TAUS)} on the scale f(x0) - f_L of "
                                  "each problem." + (f" {t.left_out} (plan, stage, seed) left out: not run by every "
                                                     "optimizer." if t.left_out else ""),)), t.data_profiles),
        S.text_section("Performance profiles (share of problems solved within a ratio of the fastest optimizer's "
                       "evaluations)", "detail", t.performance_profiles),
        S.text_section("Normalised scores (0 = best value found by any run, 1 = random search's median)", "detail",
                       t.scores),
        S.text_section("Win rates (row beats column on a stage and seed)", "detail", _winrate_display(runs)),
    ]
    if failed:
        sections.append(S.text_section(
            "Failed runs", "detail", "Tracebacks: the `traceback` field of each record file in `records/`.",
            Table((Column("key", "key"), Column("error", "error")),
                  [[str(r.get("key", "")), str(r.get("error", ""))] for r in failed])))
    if figures:
        sections.append(S.figures_section(figures))
    return Report("Benchmark report", _opening(runs, records, len(failed), root, damaged), tuple(provenance_blocks(records)),
                  tuple(sections))


def _winrate_display(runs: list[Run]) -> Table:
    opts, rate = T.winrate(runs)
    return T.winrate_table(opts, rate, fmt="{:.2f}", title="")


def build_report(root: str | Path, *, figures: bool = True, html: bool = False, fly: bool = True) -> Path:
    """Write ``summary.md``, the CSV files and the figures under ``root`` from ``root/records``.

    ``figures=False`` leaves the PNG figures out (they take most of the time: seconds per figure).
    ``html=True`` also writes ``summary.html``, the same report as one self-contained page
    (:mod:`benchmarks.report.html`). ``fly=False`` makes no flight: what ``closing_flights.json``
    lacks is left out of the tables, what ``judged_envelopes.json`` lacks is shown as not judged, and
    said so. Returns the Markdown file's path.
    """
    root = Path(root)
    store = RecordStore(root)
    scan = store.scan(quarantine=True)
    records = [r.record for r in scan.records]
    runs, safety_notes = J.judge_runs(root, load_runs(scan.records), fly=fly)
    failed = sorted((r for r in records if r.get("status") != "ok"), key=lambda r: str(r.get("key")))
    damaged_dir = store.folder / "damaged"
    damaged = sorted(p.name for p in damaged_dir.iterdir()) if damaged_dir.is_dir() else []
    if fly:
        designs = [(name, digest) for _, name, digest in _shipped_contents(runs)]
        flights, notes = F.complete_flights(root, C.equal_count_flights(runs), designs)
    else:
        flights, notes = F.load_flights(root), ["no flights were made for this report (fly=False)."]
    t = report_tables(runs, flights, notes, safety_notes)
    for name, table in t.csv_tables().items():
        _write_csv(root / name, table)
    figs = write_figures(root, runs, t) if figures else []
    report = make_report(root, runs, records, t, failed=failed, damaged=damaged, figures=figs)
    path = atomic_write_text(root / "summary.md", report.markdown())
    if html:
        from benchmarks.report.html import write_html

        write_html(root, report)
    return path
