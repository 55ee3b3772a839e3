"""benchmarks.report.comparison on hand-made records: staged against simultaneous per vehicle, the verdict, the leaders."""

from __future__ import annotations

import json
import math

import pytest
from scipy.stats import mannwhitneyu

from benchmarks.report import comparison as C
from benchmarks.report.cells import Rate
from benchmarks.report.flights import Flights, complete_flights
from benchmarks.report.runs import load_runs
from benchmarks.report.stats import RankSum
from tests.benchmarks.handmade import SIMULT, STAGED, make_record, records
from tests.benchmarks.handmade import table_rows as _rows

E = math.exp
NO_FLIGHTS = Flights({}, {})


@pytest.fixture
def runs():
    return load_runs(records())


def _table(runs, flights=NO_FLIGHTS):
    return C.comparison_table(C.comparisons(runs, flights))


def test_plan_comparison_rank_sum_on_closing_cost(runs):
    t = {r["optimizer"]: r for r in _rows(_table(runs))}
    # cmaes: staged [70, 80] all below simultaneous [110, 130]: exact two-sided p = 2 / C(4, 2)
    c = t["cmaes"]
    assert (c["u"], c["staged_median"], c["other_median"]) == (0.0, 75.0, 120.0)
    assert (c["staged_plan"], c["other_plan"]) == (STAGED, SIMULT)
    assert c["p_value"] == pytest.approx(2 / 6, rel=1e-12)
    assert c["staged_better"].value == 1.0 and c["shift"].value == -45.0
    # random: staged [60, 120] against [90, 100]: half the pairs each way
    r = t["random"]
    assert r["staged_better"].value == 0.5 and r["p_value"] == pytest.approx(1.0)
    assert (r["evaluations"].a, r["evaluations"].b) == (3.0, 1.5)
    assert "| 3 / 2 |" in _table(runs).markdown()  # medians of 3 and 3, 2 and 1 evaluations, as shown


def _comparison(p: float, median_a: float, median_b: float) -> C.Comparison:
    test = RankSum(n_a=10, n_b=10, median_a=median_a, median_b=median_b, u=20.0, p_value=p, a_better=0.8,
                   a_better_ci=(0.6, 0.95), shift=median_a - median_b, shift_ci=(-1.0, 0.0))
    return C.Comparison(vehicle="vita1", optimizer="bo", staged_plan=STAGED, other_plan=SIMULT, basis=C.OWN_BUDGETS,
                        count=None, test=test, evaluations=(900.0, 1000.0), wall_s=(1.0, 2.0))


def test_the_verdict_is_read_from_the_test_not_from_its_printed_digits():
    """p = 0.04996 prints as 0.05 and is significant; medians equal to 2 decimals are still ordered."""
    c = _comparison(0.04996, 47.001, 47.004)
    assert f"{c.test.p_value:.3g}" == "0.05" and C.comparison_table([c]).records()[0]["p_value"] == 0.04996
    (v,) = C.verdict([c])
    assert (len(v.staged), len(v.alike), len(v.other)) == (1, 0, 0)
    (v,) = C.verdict([_comparison(0.05004, 47.001, 47.004)])  # also prints as 0.05: not significant
    assert (len(v.staged), len(v.alike), len(v.other)) == (0, 1, 0)


def test_medians_equal_to_two_decimals_end_to_end():
    """Four staged runs all below four simultaneous ones (exact p = 2/70), every median 1.00 when rounded."""
    recs = [make_record(STAGED, "bo", s, [3.0], (v, True, 40.0)) for s, v in enumerate([1.000, 1.0005, 1.001, 1.0015])]
    recs += [make_record(SIMULT, "bo", s, [E(100)], (v, True, 40.0)) for s, v in enumerate([1.002, 1.0025, 1.003, 1.0035])]
    (comp,) = C.comparisons(load_runs(recs), NO_FLIGHTS)
    expected = mannwhitneyu([1.000, 1.0005, 1.001, 1.0015], [1.002, 1.0025, 1.003, 1.0035], alternative="two-sided").pvalue
    assert comp.test.p_value == pytest.approx(expected) and expected < 0.05
    assert f"{comp.test.median_a:.2f}" == f"{comp.test.median_b:.2f}" == "1.00"
    assert comp.side == "staged"  # 0.4.0 compared the printed medians and called it "other better"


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
    assert row["completed"] == Rate(k=2, n=3) and row["reached"] == Rate(k=2, n=3)
    assert row["to_completion"].value == 2  # [1, 2, >budget]
    assert row["to_target"].value == 3  # [2, 3, >budget]
    assert row["closing"].value == 45.0


def test_equal_count_comparison_uses_full_budget_runs_and_the_threshold_of_the_source_plan():
    staged_full, sq_full = "paper-staged-full-budget", PROGRESS + "-full-budget"
    recs = [make_record(staged_full, "bo", s, [3.0, 2.0], (c, True, 40.0), budget=900, threshold=False)
            for s, c in enumerate([44.0, 45.0, 46.0])]
    # square runs: best paper ln eTxIAE by evaluation 900 of 30, 31, 32 (one of them completes later, unseen)
    recs += [make_record(sq_full, "bo", s, [E(100), E(c)], (c, True, 30.0), budget=1000, threshold=False)
             for s, c in enumerate([30.0, 31.0, 32.0])]
    runs_ = load_runs(recs)
    (row,) = _rows(_table(runs_))
    assert (row["staged_plan"], row["other_plan"]) == (staged_full, sq_full)
    assert row["basis"] == "equal counts (900 evaluations)"
    assert (row["staged_median"], row["other_median"]) == (45.0, 31.0)
    assert row["staged_better"].value == 0.0 and row["u"] == 9.0
    # without a threshold, a full-budget run is measured against its source plan's 6e21
    sq = [r for r in runs_ if r.plan == sq_full]
    assert all(r.stages[0].threshold == pytest.approx(math.log(6e21)) for r in sq)
    assert [r.stages[0].evals_to_target for r in sq] == [2, 2, 2]


def test_equal_counts_follow_the_staged_budget_of_a_scaled_grid():
    """On a grid at budget scale 0.05 the staged plan has 45 evaluations: the square plan is valued after 45, not 900."""
    staged_full, sq_full = "paper-staged-full-budget", PROGRESS + "-full-budget"
    recs = [make_record(staged_full, "bo", s, [3.0] * 45, (c, True, 40.0), budget=45, threshold=False)
            for s, c in enumerate([44.0, 45.0, 46.0])]
    # each square run completes with ln 60 at evaluation 45 and improves to ln 30 + s at its 50th
    recs += [make_record(sq_full, "bo", s, [E(100)] * 44 + [E(60)] * 5 + [E(30 + s)], (30.0 + s, True, 30.0),
                         budget=50, threshold=False) for s in range(3)]
    (row,) = _rows(_table(load_runs(recs)))
    assert row["basis"] == "equal counts (45 evaluations)"
    assert row["other_median"] == 60.0  # 0.4.0 said "900 evaluations" and compared the final 31.0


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
    comps = C.comparisons(load_runs(recs), NO_FLIGHTS)
    pairs = {(c.vehicle, c.optimizer, c.staged_plan, c.other_plan) for c in comps}
    assert pairs == {("vita1", o, STAGED, SIMULT) for o in ("cmaes", "random")} | {
        ("bluerov2-heavy", o, "bluerov2-staged", "bluerov2-simultaneous") for o in ("cmaes", "random")}
    # the same numbers on both vehicles give the same statistics
    by = {(c.vehicle, c.optimizer): c.test for c in comps}
    assert by[("vita1", "cmaes")] == by[("bluerov2-heavy", "cmaes")]
    assert [v.vehicle for v in C.verdict(comps)] == ["vita1", "bluerov2-heavy"]
    first = {(r["vehicle"], r["plan"]): r["optimizer"] for r in _rows(C.leaders_table(load_runs(recs))) if r["rank"] == 1}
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
    (row,) = _rows(_table(load_runs(recs)))
    assert (row["staged_plan"], row["other_plan"], row["basis"]) == (staged_full, "bluerov2-simultaneous",
                                                                      "equal counts (900 evaluations)")
    assert row["other_median"] == 31.0
    # with a threshold, the same runs are not a full-budget plan
    for r in recs[3:]:
        r["result"]["stages"][0]["cost_threshold"] = 6e21
    assert _rows(_table(load_runs(recs))) == []


def _unfinished_square_run(**record_fields):
    from uuv_envs import MANUAL_GAINS

    rec = make_record(SIMULT, "bo", 0, [E(101), E(100), E(40)], (40.0, True, 39.0), completed=[False, False, True],
                      budget=1000, threshold=False)
    rec.update(record_fields)
    st = rec["result"]["stages"][0]
    st["loops"] = ["x", "y", "z", "roll", "pitch", "yaw"]
    for ev in st["evaluations"]:
        ev["gains"] = list(MANUAL_GAINS)
    return rec


def test_equal_counts_fly_unfinished_best_gains_on_the_closing_cap(tmp_path):
    """A best-by-k that did not complete within the tuning cap is flown again with the closing cap, not taken at 100 s."""
    from uuv_envs import MANUAL_GAINS, SquareTask, simulate

    (run,) = load_runs([_unfinished_square_run()])
    manual = simulate(MANUAL_GAINS, SquareTask(max_duration_s=300.0)).log_cost  # 157.4: completes at 159 s
    flights, _ = complete_flights(tmp_path, [C._reflight(run, 2)])
    assert C._closing_at_count([run], 2, flights) == ([pytest.approx(manual, abs=0)], 0)  # not 100, its 100 s value
    assert C._closing_at_count([run], 3, flights) == ([40.0], 0)  # the final best: the run's own closing
    assert C._closing_at_count([run], 2, NO_FLIGHTS) == ([], 1)  # without its flight it is left out, and counted
    assert (tmp_path / "closing_flights.json").is_file()


def test_a_vehicle_of_another_content_is_never_flown_as_the_shipped_one(tmp_path):
    """A record whose vehicle is named vita1 but has other content (a file named like it) is left out, not re-flown."""
    (run,) = load_runs([_unfinished_square_run(vehicle_digest="0123456789ab")])
    assert run.vehicle_content == ("vita1", "0123456789ab")
    flights, _ = complete_flights(tmp_path, [C._reflight(run, 2)])
    assert C._closing_at_count([run], 2, flights) == ([], 1)


def test_a_staged_plan_with_a_specification_is_compared_with_the_square_plans_that_have_one():
    """paper-staged-spec against paper-simultaneous-spec-progress, paper-staged against paper-simultaneous; never across."""
    def with_spec(rec, plan):
        rec = json.loads(json.dumps(rec))
        rec["key"] += "-spec"
        rec["result"]["plan"] = plan
        for st in rec["result"]["stages"]:
            st["specification"] = ["overshoot <= 10"] if st["env_id"] != "UUVSquare" else ["completion >= 1"]
        return rec

    recs = records()
    recs += [with_spec(r, "paper-staged-spec" if r["result"]["plan"] == STAGED else "paper-simultaneous-spec-progress")
             for r in records()]
    comps = C.comparisons(load_runs(recs), NO_FLIGHTS)
    pairs = {(c.optimizer, c.staged_plan, c.other_plan) for c in comps}
    assert pairs == {(o, STAGED, SIMULT) for o in ("cmaes", "random")} | {
        (o, "paper-staged-spec", "paper-simultaneous-spec-progress") for o in ("cmaes", "random")}
    by = {(c.optimizer, c.staged_plan): c.test for c in comps}
    assert by[("cmaes", STAGED)] == by[("cmaes", "paper-staged-spec")]  # the same numbers, the same test
