"""The report's sections, each made from typed tables and test results (never from formatted text)."""

from __future__ import annotations

import shlex
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.report.cells import Estimate, Rate, Table
from benchmarks.report.commands import ROBUSTNESS_FOLDER, robustness_command
from benchmarks.report.comparison import Comparison, Verdict
from benchmarks.report.document import Bullets, Code, Figure, Inline, Item, Paragraph, Section, Strong, prose
from benchmarks.report.runs import Run
from benchmarks.report.safety import FAMILIES, family_rows
from benchmarks.report.stats import N_BOOT
from benchmarks.report.tables import robustness_table
from tuners.paper import SIMULTANEOUS, STAGED

__all__ = ["verdict_section", "statistics_section", "can_and_cannot_section", "robustness_section", "text_section",
           "figures_section", "safety_section", "budgets_text", "CAN_AND_CANNOT", "SAFETY_TEXT",
           "RISK_TEXT", "LEADERS_TEXT"]

CAN_AND_CANNOT = (
    "**Success rates** (Wilson score 95 % intervals): per optimiser and stage the seeds are independent trials, so the "
    "interval is a sound statement about the chance that a run reaches the threshold. The pooled per-plan stage rate "
    "counts the stages of one run as separate trials; they are not independent (a position stage starts from that "
    "run's own attitude gains), so that interval is too narrow; the per-run rate (every threshold of the plan reached) "
    "is the sound one. With 10 seeds an interval spans about +-0.3: only large differences show.",
    "**Evaluations to threshold**: runs that did not reach the threshold are right-censored at the budget; the median "
    "is exact while fewer than half are censored and reads `>budget` otherwise. The percentile bootstrap over the seeds "
    "(seeded, {n_boot} resamples) is rough for 10 seeds (the median takes few distinct values). It cannot rank "
    "optimisers that both miss the threshold in most runs: use the anytime table for those.",
    "**Anytime (best so far at equal evaluation counts)**: compares optimisers at the same cost without any threshold. "
    "A run that stopped at its threshold keeps its last best value, which favours no one at counts below the stop and "
    "is exact above it.",
    "**Data and performance profiles** (Moré and Wild 2009): each (plan, stage, seed) is a problem. Our optimisers draw "
    "their own first points, so `f(x0)` is the median over optimisers of their first value, and `f_L` the best value "
    "any optimiser found; the profiles say how often and how fast each optimiser closes the fraction `1 - tau` of that "
    "gap, relative to the field that ran, not to the true optimum. Position stages of the staged plan start from each "
    "optimiser's own attitude gains, so they are the same stage but not exactly the same function across optimisers.",
    "**Staged against simultaneous**: the test compares the closing square ln eTxIAE (the paper's performance measure) "
    "of the two plans at their own budgets ({budgets}): a Wilcoxon-Mann-Whitney rank-sum test, two-sided, with the "
    "probability that a staged run beats a simultaneous one and the shift of medians, each with a seeded bootstrap "
    "interval. This test can fail: the staged plan has the smaller budget, so a simultaneous plan that tunes better "
    "shows as P < 0.5 and a positive shift. It cannot say which plan needs fewer evaluations to reach a common quality: "
    "the staged plan's square quality is observable only after all its stages, so no \"evaluations to quality\" exists "
    "for it. Evaluations used and wall time are shown as medians only: each is capped by its plan's budget, so \"the "
    "staged plan uses fewer evaluations\" cannot lose and is not a test. p-values are not corrected for the several "
    "optimisers tested. At equal counts, the square plans' best gains after the staged plan's whole budget are valued "
    "by their closing flight, as the staged plan's are.",
)


def text_section(title: str, kind: str, *blocks: Any) -> Section:
    """A section of blocks; a ``str`` block is the project's own prose (:func:`prose`)."""
    return Section(title, kind, tuple(Paragraph(prose(b)) if isinstance(b, str) else b for b in blocks))  # type: ignore[arg-type]


def _names(cs: Sequence[Comparison]) -> str:
    return ", ".join(f"{c.optimizer} (p {c.test.p_value:.2g})" for c in cs) or "none"


def verdict_items(verdicts: Sequence[Verdict], leaders: Table) -> list[Item]:
    """One bullet per vehicle: a sub-bullet per comparison, one for the two leaders of each plan."""
    vehicles = list(dict.fromkeys([v.vehicle for v in verdicts] + leaders.values("vehicle")))
    out = []
    for veh in vehicles:
        subs = [Item((f"against {v.other_plan}, {v.basis}: the staged plan is better for {_names(v.staged)}; alike for "
                      f"{_names(v.alike)}; worse for {_names(v.other)}.",)) for v in verdicts if v.vehicle == veh]
        by_plan: dict[str, list[str]] = {}
        for row in leaders.records():
            if row["vehicle"] == veh and row["rank"] <= 2:
                by_plan.setdefault(row["plan"], []).append(f"{row['optimizer']} {row['closing'].text('{:.2f}')}")
        if by_plan:
            subs.append(Item(("lowest median closing ln eTxIAE [95 % CI]: "
                              + "; ".join(f"{plan}: {', '.join(t)}" for plan, t in by_plan.items()) + ".",)))
        out.append(Item((Strong((veh,)),), tuple(subs)))
    return out


def verdict_section(verdicts: Sequence[Verdict], leaders: Table) -> Section:
    intro = ("Per vehicle, from the closing flights of the tuned gains (the paper's ln eTxIAE, 300 s cap; two-sided "
             "rank-sum test, p < 0.05) and the optimisers' medians with bootstrap 95 % intervals:")
    items = verdict_items(verdicts, leaders) or [Item(("(no finished runs yet)",))]
    return text_section("Verdict", "verdict", intro, Bullets(tuple(items)))


def _comparison_sentence(c: Comparison) -> tuple[Inline, ...]:
    t = c.test
    shift = Estimate(value=t.shift, lo=t.shift_ci[0], hi=t.shift_ci[1]).text("{:.2f}")
    better = Estimate(value=t.a_better, lo=t.a_better_ci[0], hi=t.a_better_ci[1]).text("{:.2f}")
    left = (f"; {c.left_out} square run(s) left out: their best gains by then could not be flown again"
            if c.left_out else "")
    return (f"{c.vehicle}, {c.optimizer}, {c.staged_plan} against {c.other_plan} ({c.basis_label}): ln eTxIAE, staged "
            f"median {t.median_a:.2f} against {t.median_b:.2f}; shift {shift}; P(a staged run beats the other) = "
            f"{better}; Mann-Whitney U = {t.u:g}, two-sided p = {t.p_value:.3g} (n = {t.n_a} and {t.n_b}){left}.",)


def statistics_section(comps: Sequence[Comparison], success: Table, regen: str) -> Section:
    items = [Item(_comparison_sentence(c)) for c in comps]
    for row in success.records():
        rate: Rate = row["runs"]
        items.append(Item((f"{row['optimizer']} on {row['plan']}: runs reaching every threshold {rate.text('')} "
                           "(Wilson 95 %).",)))
    intro = Paragraph((f"Each interval is 95 %; bootstrap intervals are seeded ({N_BOOT} resamples). Regenerate with ",
                       Code(regen), "."))
    return Section("Statistical results", "detail", (
        intro, Bullets(tuple(items or [Item(("(no run of both paper plans with one optimiser yet)",))]))))


def budgets_text(runs: Sequence[Run]) -> str:
    """'N evaluations staged against M simultaneous', from the runs' stage budgets."""
    tot = {}
    for plan in (STAGED, SIMULTANEOUS):
        r = next((r for r in runs if r.plan == plan), None)
        tot[plan] = sum(st.budget for st in r.stages) if r else None
    if None in tot.values():
        return "900 evaluations staged against 1000 simultaneous in the paper's protocol"
    return f"{tot[STAGED]} evaluations staged against {tot[SIMULTANEOUS]} simultaneous"


def can_and_cannot_section(runs: Sequence[Run]) -> Section:
    items = tuple(Item(prose(t.format(n_boot=N_BOOT, budgets=budgets_text(runs)))) for t in CAN_AND_CANNOT)
    return Section("What each test can and cannot show", "detail", (Bullets(items),))


def load_robustness(root: Path) -> dict[str, Any] | None:
    """``root/robustness/robustness.json`` (:mod:`benchmarks.studies.robustness`), or None when absent or unreadable."""
    import json

    try:
        data = json.loads((root / ROBUSTNESS_FOLDER / "robustness.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("rows"), list) else None


def robustness_section(root: Path) -> tuple[Section, Table | None]:
    """The robustness section, and its table (None when the folder has none yet)."""
    from benchmarks.studies.robustness import setup_text

    title = "Robustness: nominal-tuned against robust-tuned gains on held-out scenarios"
    data = load_robustness(root)
    if data is None:
        return Section(title, "detail", (Paragraph((
            "No robustness table in this folder yet. ", Code(robustness_command(None, root)),
            " makes it (paper-staged against paper-staged-robust, each final gain set flown over the same 200 held-out "
            "scenarios; about 20-30 min on 2 cores), and the next ", Code(f"uuv-bench report {shlex.quote(str(root))}"),
            " shows it here.")),)), None
    rows = data["rows"]
    hashes = Counter((r.get("provenance") or {}).get("source_hash") or r.get("source_hash") for r in rows)
    made: list[Inline] = []
    for i, (h, n) in enumerate(hashes.most_common()):
        made += [("; " if i else "") + f"{n} row(s) by " + ("no recorded source" if h is None else "source "),
                 *(() if h is None else (Code(str(h)[:16]),))]
    lib = (data.get("provenance") or {}).get("libraries") or {}
    table = robustness_table(rows)
    return Section(title, "detail", (
        Paragraph((setup_text(data.get("heldout", {}), data.get("train", {}), float(data.get("budget_scale", 1.0))),)),
        Paragraph(("From ", Code(f"{ROBUSTNESS_FOLDER}/robustness.json"), " (", *made,
                   (f"; {', '.join(f'{k} {v}' for k, v in lib.items())}" if lib else "") + "); per gain set in ",
                   Code(f"{ROBUSTNESS_FOLDER}/robustness.csv"), ". Remake with ", Code(robustness_command(data, root)),
                   ".")),
        table,
        Paragraph(prose(
            "The pooled Wilson interval counts every flight as an independent trial; the runs share the held-out "
            "scenarios and a run's flights share its gains, so it describes these runs and is narrower than the "
            "run-to-run spread. The bootstrap interval over the seeds (independent runs) is the one for a new run. "
            "Completion times are inf where a scenario was not completed within the cap.")),
    )), table


def figures_section(files: Sequence[str]) -> Section:
    return Section("Figures", "figures", tuple(Figure(f) for f in files))


SAFETY_TEXT = (
    "An evaluation is **unsafe** when its flight leaves the vehicle's safety envelope (docs/constraints.md section 3: "
    "a crash, an overshoot beyond half the step or a growing oscillation on a step; more than 1.5 m from the path or "
    "30 deg of roll or pitch on the square), whatever the plan; a **feasible** one meets its stage's specification "
    "(the `-spec` plans, `tuners.plans.specs`). Runs with none unsafe and the final gains that meet the specification "
    "are k/n over the runs with Wilson 95 % intervals (the seeds are independent trials); the unsafe share pools every "
    "evaluation of every run and has no interval (a run's evaluations are not independent). A simultaneous plan's "
    "final gains are judged on their closing square flight (the closing cap) under the plan's specification, a staged "
    "plan's by every stage's best gains. The first feasible evaluation is right-censored at the budget like the "
    "evaluations to threshold (`>budget`: half the runs or more found none); a run with no feasible evaluation counts "
    "as inf in the best feasible value. Runs not judged (made before the envelope was judged, and not flown again) are "
    "counted apart and left out of the other columns; the values of such records flown again are kept in "
    "`judged_envelopes.json`."
)


RISK_TEXT = (
    "Per vehicle, the optimisers for which the staged plan flies fewer unsafe evaluations per run than a simultaneous "
    "plan of the same kind (with or without a specification), alike, or more: two-sided rank-sum test of the runs' "
    "counts, p < 0.05, over the whole campaign and over each run's first evaluations up to the staged plan's budget."
)
LEADERS_TEXT = (
    "Per plan, the optimisers ranked by their median unsafe evaluations per run, each against the one with the fewest "
    "(rank-sum test, no correction for the several tests)."
)


def safety_section(safety: Table, specification: Table, notes: Sequence[str] = (), verdict: Table | None = None,
                   leaders: Table | None = None) -> Section:
    """What each optimiser risks and whether it meets the specification: a table per plan family (:mod:`.safety`),
    then the tests on unsafe evaluations per run (:mod:`.risk`)."""
    blocks: list[Any] = [Paragraph(prose(SAFETY_TEXT))]
    if notes:
        blocks.append(Paragraph(("Not judged here: " + " ".join(notes),)))
    if verdict is not None and len(verdict):
        blocks += [Paragraph((Strong(("Does staging lower the risk?",)), " " + RISK_TEXT)), verdict]
    for family in FAMILIES:
        risk, spec = family_rows(safety, family), family_rows(specification, family)
        if not len(risk):
            continue
        blocks += [Paragraph((Strong((f"{family.capitalize()} plans",)),
                              ": unsafe evaluations and the specification, per optimiser and plan.")), risk]
        if len(spec):
            blocks += [Paragraph((f"{family.capitalize()} plans with a specification, per stage: how soon and how well "
                                  "it is met.",)), spec]
    if leaders is not None and len(leaders):
        blocks += [Paragraph((Strong(("Which optimiser flies fewest unsafe evaluations?",)), " " + LEADERS_TEXT)),
                   leaders]
    if len(blocks) == 1:
        blocks.append(Paragraph(("(no finished runs yet)",)))
    return Section("Safety and the specification (unsafe evaluations, feasibility; Wilson 95 %)", "headline",
                   tuple(blocks))
