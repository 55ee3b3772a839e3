"""benchmarks.comparison on hand-made records: staged against simultaneous per vehicle, the verdict, the leaders."""

from __future__ import annotations

import json
import math

import pytest

from benchmarks import comparison as C
from benchmarks.runs import load_runs
from tests.benchmarks.handmade import SIMULT, STAGED, make_record, records
from tests.benchmarks.handmade import rate_text as _rate
from tests.benchmarks.handmade import table_rows as _rows

E = math.exp


@pytest.fixture
def runs():
    return load_runs(records())


def test_plan_comparison_rank_sum_on_closing_cost(runs):
    t = {r["optimizer"]: r for r in _rows(C.plan_comparison_table(runs))}
    # cmaes: staged [70, 80] all below simultaneous [110, 130]: exact two-sided p = 2 / C(4, 2)
    c = t["cmaes"]
    assert (c["U"], c["staged median ln eTxIAE"], c["other median ln eTxIAE"]) == ("0", "75.00", "120.00")
    assert (c["staged plan"], c["other plan"]) == (STAGED, SIMULT)
    assert float(c["p-value"]) == pytest.approx(2 / 6, abs=1e-3)
    assert c["P(staged better) [95% CI]"].startswith("1.00 ")
    assert c["shift (staged - other) [95% CI]"].startswith("-45.00 ")
    # random: staged [60, 120] against [90, 100]: half the pairs each way
    r = t["random"]
    assert r["P(staged better) [95% CI]"].startswith("0.50 ") and float(r["p-value"]) == pytest.approx(1.0)
    assert r["evaluations used (median staged / other)"] == "3 / 2"


PROGRESS = "paper-simultaneous-progress"


def test_square_table_counts_first_completion_and_6e21_on_the_papers_cost():
    recs = [
        # completes at the 2nd evaluation, below 6e21 (ln 50.2) at the 3rd
        make_record(PROGRESS, "bo", 0, [E(110), E(60), E(40)], (40.0, True, 38.0), [False, True, True]),
        # never completes
        make_record(PROGRESS, "bo", 1, [E(105), E(104)], (150.0, True, 140.0), [False, False]),
        make_record(PROGRESS, "bo", 2, [E(70), E(45)], (45.0, True, 40.0), [True, True]),
    ]
    (row,) = _rows(C.square_table(load_runs(recs)))
    assert row["plan"] == PROGRESS and row["runs"] == 3
    assert row["completed a square [95% CI]"] == _rate(2, 3)
    assert row["6e21 reached [95% CI]"] == _rate(2, 3)
    assert row["median evals to first completion [95% CI]"].startswith("2 ")  # [1, 2, >budget]
    assert row["median evals to 6e21 [95% CI]"].startswith("3 ")  # [2, 3, >budget]
    assert row["closing median ln eTxIAE [95% CI]"].startswith("45.00 ")


def test_equal_count_comparison_uses_full_budget_runs_and_the_threshold_of_the_source_plan():
    staged_full, sq_full = "paper-staged-full-budget", PROGRESS + "-full-budget"
    recs = [make_record(staged_full, "bo", s, [3.0, 2.0], (c, True, 40.0), budget=900, threshold=False)
            for s, c in enumerate([44.0, 45.0, 46.0])]
    # square runs: best paper ln eTxIAE by evaluation 900 of 30, 31, 32 (one of them completes later, unseen)
    recs += [make_record(sq_full, "bo", s, [E(100), E(c)], (c, True, 30.0), budget=1000, threshold=False)
             for s, c in enumerate([30.0, 31.0, 32.0])]
    runs_ = load_runs(recs)
    (row,) = _rows(C.plan_comparison_table(runs_))
    assert (row["staged plan"], row["other plan"]) == (staged_full, sq_full)
    assert row["basis"] == f"equal counts ({C.EQUAL_COUNT} evaluations)"
    assert (row["staged median ln eTxIAE"], row["other median ln eTxIAE"]) == ("45.00", "31.00")
    assert row["P(staged better) [95% CI]"].startswith("0.00 ") and row["U"] == "9"
    # without a threshold, a full-budget run is measured against its source plan's 6e21
    sq = [r for r in runs_ if r.plan == sq_full]
    assert all(r.stages[0].threshold == pytest.approx(math.log(6e21)) for r in sq)
    assert [r.stages[0].evals_to_target for r in sq] == [2, 2, 2]


def test_plan_comparison_pairs_plans_within_each_vehicle():
    """A second vehicle's runs are compared with its own staged plan, never with VITA-1's."""
    def on_bluerov2(rec, plan):
        rec = json.loads(json.dumps(rec))
        rec["key"] += "-bluerov2"
        rec["result"].update(plan=plan, vehicle="bluerov2-heavy")
        return rec

    recs = records()
    recs += [on_bluerov2(r, "bluerov2-staged" if r["result"]["plan"] == STAGED else "bluerov2-simultaneous")
             for r in records()]
    h, rows = C.plan_comparison_table(load_runs(recs))
    pairs = {(r[h.index("vehicle")], r[h.index("optimizer")], r[h.index("staged plan")], r[h.index("other plan")])
             for r in rows}
    assert pairs == {("vita1", o, STAGED, SIMULT) for o in ("cmaes", "random")} | {
        ("bluerov2-heavy", o, "bluerov2-staged", "bluerov2-simultaneous") for o in ("cmaes", "random")}
    # the same numbers on both vehicles give the same statistics
    by = {(r[0], r[1]): r[5:] for r in rows}
    assert by[("vita1", "cmaes")] == by[("bluerov2-heavy", "cmaes")]
    vh, vrows = C.verdict_table((h, rows))
    assert [r[0] for r in vrows] == ["vita1", "bluerov2-heavy"]
    lh, lrows = C.leaders_table(load_runs(recs))
    first = {(r[0], r[1]): r[3] for r in lrows if r[2] == 1}
    assert first[("vita1", STAGED)] == first[("bluerov2-heavy", "bluerov2-staged")] == "cmaes"


def test_a_square_plan_without_threshold_is_its_own_full_budget_plan():
    """Its runs ran their budget: at equal counts they stand beside the staged plan's full-budget runs as run."""
    staged_full = "bluerov2-staged-full-budget"

    def on_bluerov2(rec, plan):
        rec = json.loads(json.dumps(rec))
        rec["key"] += "-" + plan
        rec["result"].update(plan=plan, vehicle="bluerov2-heavy")
        return rec

    recs = [on_bluerov2(make_record(STAGED, "bo", s, [3.0, 2.0], (c, True, 40.0), budget=900, threshold=False),
                        staged_full) for s, c in enumerate([44.0, 45.0, 46.0])]
    recs += [on_bluerov2(make_record(SIMULT, "bo", s, [E(100), E(c)], (c, True, 30.0), budget=1000, threshold=False),
                         "bluerov2-simultaneous") for s, c in enumerate([30.0, 31.0, 32.0])]
    (row,) = _rows(C.plan_comparison_table(load_runs(recs)))
    assert (row["staged plan"], row["other plan"], row["basis"]) == (staged_full, "bluerov2-simultaneous",
                                                                      "equal counts (900 evaluations)")
    assert row["other median ln eTxIAE"] == "31.00"
    # with a threshold, the same runs are not a full-budget plan
    for r in recs[3:]:
        r["result"]["stages"][0]["cost_threshold"] = 6e21
    assert _rows(C.plan_comparison_table(load_runs(recs))) == []


def test_equal_counts_fly_unfinished_best_gains_on_the_closing_cap():
    """A best-by-900 that did not complete within the tuning cap is flown again with the closing cap, not taken at 100 s."""
    from uuv_envs import MANUAL_GAINS, SquareTask, simulate

    rec = make_record(SIMULT, "bo", 0, [E(101), E(100), E(40)], (40.0, True, 39.0), completed=[False, False, True],
                      budget=1000, threshold=False)
    st = rec["result"]["stages"][0]
    st["loops"] = ["x", "y", "z", "roll", "pitch", "yaw"]
    for ev in st["evaluations"]:
        ev["gains"] = list(MANUAL_GAINS)
    (run,) = load_runs([rec])
    manual = simulate(MANUAL_GAINS, SquareTask(max_duration_s=300.0)).log_cost  # 157.4: completes at 159 s
    assert C._closing_at_count([run], 2) == [pytest.approx(manual, abs=0)]  # not 100, its value at the 100 s cap
    assert C._closing_at_count([run], 3) == [40.0]  # the final best: the run's own closing
