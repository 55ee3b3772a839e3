"""benchmarks.tables on the hand-made records (numbers worked out by hand) and on real quick runs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from benchmarks import tables as T
from benchmarks.runs import load_runs
from benchmarks.stats import wilson_interval
from tests.benchmarks.handmade import DATA, SIMULT, STAGED, make_record, records

E = math.exp


@pytest.fixture
def runs():
    return load_runs(records())


def _rows(table):
    header, rows = table
    return [dict(zip(header, r)) for r in rows]


def _rate(k, n):
    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} = {k / n:.2f} [{lo:.2f}, {hi:.2f}]"


def test_runs_read_through_plan_result(runs):
    assert len(runs) == len(DATA)
    assert [(r.plan, r.optimizer, r.seed) for r in runs] == sorted(DATA)
    for r in runs:
        costs, _ = DATA[(r.plan, r.optimizer, r.seed)]
        assert r.n == len(costs) == sum(st.n for st in r.stages)
        (st,) = r.stages
        assert np.array_equal(st.curve, np.minimum.accumulate(np.log(costs) if r.plan == SIMULT else costs))
        assert st.time[-1] == pytest.approx(0.75 * len(costs))
    to_target = {(r.plan, r.optimizer, r.seed): r.stages[0].evals_to_target for r in runs}
    assert to_target[(STAGED, "random", 0)] == 3
    assert to_target[(STAGED, "cmaes", 0)] == 1
    assert to_target[(STAGED, "random", 1)] is None and to_target[(STAGED, "cmaes", 1)] is None
    assert all(v is None for k, v in to_target.items() if k[0] == SIMULT)
    assert len(load_runs([*records(), {"key": "x", "status": "failed", "error": "E"}])) == len(DATA)


def test_cost_table(runs):
    t = {(r["optimizer"], r["plan"]): r for r in _rows(T.cost_table(runs))}
    assert list(t) == [("cmaes", STAGED), ("cmaes", SIMULT), ("random", STAGED), ("random", SIMULT)]
    assert t[("random", STAGED)]["evaluations mean (std)"] == "3.0 (0.0)"
    assert t[("random", SIMULT)]["evaluations mean (std)"] == "1.5 (0.7)"  # 2 and 1 evaluations
    assert t[("random", SIMULT)]["wall [s] mean (std)"] == "2.0 (0.7)"
    # 3 step evaluations x 49 s; 1.5 square evaluations x 230 s (docs/model.md section 6)
    assert t[("random", STAGED)]["Simulink-equivalent [h]"] == f"{3 * 49 / 3600:.2f} (0.00)"
    assert t[("random", SIMULT)]["Simulink-equivalent [h]"].startswith(f"{1.5 * 230 / 3600:.2f} (")
    assert t[("random", STAGED)]["paper evaluations"] == "613.25 (167.41)"  # docs/model.md section 6.4


def test_performance_table(runs):
    t = _rows(T.performance_table(runs))
    assert (t[0]["optimizer"], t[0]["gains"], t[0]["ln eTxIAE median"]) == ("-", "manual", "157.00")
    assert t[0]["paper completion [s]"] == 158.9  # docs/model.md section 6.1
    by = {(r["optimizer"], r["gains"]): r for r in t[1:]}
    rs = by[("random", "staged")]
    assert (rs["runs"], rs["ln eTxIAE median"], rs["not completing"]) == (2, "90.00", 1)
    assert rs["completion [s] mean (std)"] == "50.00 (0.00)"  # only the completing run
    m, s = np.mean([E(60), E(120)]), np.std([E(60), E(120)], ddof=1)
    assert rs["eTxIAE mean (std)"] == f"{m:.4g} ({s:.4g})"
    assert by[("cmaes", "simultaneous")]["not completing"] == 1


def test_score_table_normalises_between_best_and_random_median(runs):
    t = {(r["plan"], r["stage"]): r for r in _rows(T.score_table(runs))}
    roll = t[(STAGED, "roll")]  # best 2.0, random median 3.0: random (0 + 2)/2, cmaes (0.1 + 1)/2
    assert (roll["best found"], roll["random median"], roll["random"], roll["cmaes"]) == ("2", "3", "1.000", "0.550")
    sq = t[(SIMULT, "square")]  # on ln cost: best 80, random median 85
    assert (sq["best found"], sq["random median"], sq["random"], sq["cmaes"]) == ("ln 80.00", "ln 85.00", "1.000",
                                                                                   "1.500")


def test_winrate_matrix(runs):
    opts, rate = T.winrate(runs)
    assert opts == ["cmaes", "random"]
    # random beats cmaes on (roll, 0) and (square, 0), loses (roll, 1), ties (square, 1): 2.5 / 4
    assert rate[1, 0] == pytest.approx(0.625) and rate[0, 1] == pytest.approx(0.375)
    assert np.isnan(rate[0, 0]) and np.isnan(rate[1, 1])


def test_target_table_success_with_wilson_and_censored_median(runs):
    t = {(r["stage"], r["optimizer"]): r for r in _rows(T.target_table(runs))}
    # roll: random reaches at evaluation 3 on seed 0 and never on seed 1 (budget 3)
    r = t[("roll", "random")]
    assert (r["threshold"], r["budget"], r["runs"]) == ("2.14", 3, 2)
    assert r["reached [95% CI]"] == _rate(1, 2)
    assert r["median evals to threshold"] == ">3"  # the upper middle of 2 runs is censored
    assert r["median 95% CI"] == "[3.0, >3]"
    assert t[("square", "cmaes")]["threshold"] == "6e+21"
    assert t[("square", "cmaes")]["reached [95% CI]"] == _rate(0, 2)
    assert t[("square", "cmaes")]["median 95% CI"] == "[>3, >3]"


def test_target_table_uncensored_median():
    recs = [make_record(STAGED, "tpe", s, c, (50.0, True, 40.0))
            for s, c in enumerate([[1.0], [3.0, 2.0], [3.0, 3.0, 2.0]])]
    (row,) = _rows(T.target_table(load_runs(recs)))
    assert row["reached [95% CI]"] == _rate(3, 3)
    assert row["median evals to threshold"] == "2.0"


def test_success_and_paper_hits_tables(runs):
    t = {(r["optimizer"], r["plan"]): r for r in _rows(T.success_table(runs))}
    assert t[("random", STAGED)]["stage thresholds reached [95% CI]"] == _rate(1, 2)
    assert t[("random", STAGED)]["runs reaching every threshold [95% CI]"] == _rate(1, 2)
    assert t[("cmaes", SIMULT)]["runs reaching every threshold [95% CI]"] == _rate(0, 2)
    hits = _rows(T.paper_hits_table(runs))
    # the recorded MATLAB runs (docs/model.md sections 6.1 and 6.2): attitude 6 of 12, position 4 of 12, square 1 of 4
    assert hits[0]["attitude reached [95% CI]"] == _rate(6, 12)
    assert hits[0]["position reached [95% CI]"] == _rate(4, 12)
    assert hits[0]["square reached [95% CI]"] == _rate(1, 4)
    by = {r["optimizer"]: r for r in hits[1:]}
    assert by["random"]["attitude reached [95% CI]"] == _rate(1, 2)  # roll only
    assert by["random"]["position reached [95% CI]"] == "-"


def test_anytime_table_at_equal_evaluations(runs):
    t = {(r["stage"], r["evaluations"], r["optimizer"]): r for r in _rows(T.anytime_table(runs))}
    assert {k[1] for k in t} == {3}  # counts within the budget of 3, and the budget
    assert t[("roll", 3, "random")]["median best so far"] == "3"  # best [2, 4]
    assert t[("roll", 3, "cmaes")]["median best so far"] == "2.55"  # best [2.1, 3.0]
    assert t[("square", 3, "random")]["median best so far"] == "85"  # [100, 90] held at 90; [80]
    assert t[("square", 3, "random")]["scale"] == "ln eTxIAE"
    assert t[("roll", 3, "random")]["95% CI"] == "[2, 4]"


def test_profile_tables_over_the_stage_problems(runs):
    problems, solvers, left_out = T.profile_problems(runs)
    assert solvers == ["cmaes", "random"] and left_out == 0
    assert [p.name for p in problems] == [f"{SIMULT}/square/seed0", f"{SIMULT}/square/seed1",
                                          f"{STAGED}/roll/seed0", f"{STAGED}/roll/seed1"]
    (dh, drows), (ph, prows), times = T.profile_tables(runs)
    # by hand, tau = 0.1: square 0 (f0 97.5, f_L 90) random at 2; square 1 both at 1;
    # roll 0 (f0 3.55, f_L 2) cmaes at 1, random at 3; roll 1 (f0 3.75, f_L 3) cmaes at 2
    assert times[0.1].tolist() == [[np.inf, 2], [1, 1], [1, 3], [2, np.inf]]
    d = {(r[0], r[1]): r[2:] for r in drows}
    assert d[("0.1", 1)] == ["0.75", "0.75"]  # within d + 1 = 4 evaluations
    p = {(r[0], r[1]): r[2:] for r in prows}
    assert p[("0.1", 1)] == ["0.75", "0.50"] and p[("0.1", 4)] == ["0.75", "0.75"]


def test_profile_problems_leave_out_incomplete_cells(runs):
    extra = make_record(STAGED, "tpe", 0, [1.0], (50.0, True, 40.0))
    problems, solvers, left_out = T.profile_problems(load_runs([*records(), extra]))
    assert solvers == ["tpe", "cmaes", "random"]
    assert [p.name for p in problems] == [f"{STAGED}/roll/seed0"] and left_out == 3


def test_plan_comparison_rank_sum_on_closing_cost(runs):
    t = {r["optimizer"]: r for r in _rows(T.plan_comparison_table(runs))}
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
    (row,) = _rows(T.square_table(load_runs(recs)))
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
    (row,) = _rows(T.plan_comparison_table(runs_))
    assert (row["staged plan"], row["other plan"]) == (staged_full, sq_full)
    assert row["basis"] == f"equal counts ({T.EQUAL_COUNT} evaluations)"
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
    h, rows = T.plan_comparison_table(load_runs(recs))
    pairs = {(r[h.index("vehicle")], r[h.index("optimizer")], r[h.index("staged plan")], r[h.index("other plan")])
             for r in rows}
    assert pairs == {("vita1", o, STAGED, SIMULT) for o in ("cmaes", "random")} | {
        ("bluerov2-heavy", o, "bluerov2-staged", "bluerov2-simultaneous") for o in ("cmaes", "random")}
    # the same numbers on both vehicles give the same statistics
    by = {(r[0], r[1]): r[5:] for r in rows}
    assert by[("vita1", "cmaes")] == by[("bluerov2-heavy", "cmaes")]
    vh, vrows = T.verdict_table((h, rows))
    assert [r[0] for r in vrows] == ["vita1", "bluerov2-heavy"]
    lh, lrows = T.leaders_table(load_runs(recs))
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
    (row,) = _rows(T.plan_comparison_table(load_runs(recs)))
    assert (row["staged plan"], row["other plan"], row["basis"]) == (staged_full, "bluerov2-simultaneous",
                                                                      "equal counts (900 evaluations)")
    assert row["other median ln eTxIAE"] == "31.00"
    # with a threshold, the same runs are not a full-budget plan
    for r in recs[3:]:
        r["result"]["stages"][0]["cost_threshold"] = 6e21
    assert _rows(T.plan_comparison_table(load_runs(recs))) == []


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
    assert T._closing_at_count([run], 2) == [pytest.approx(manual, abs=0)]  # not 100, its value at the 100 s cap
    assert T._closing_at_count([run], 3) == [40.0]  # the final best: the run's own closing
