"""The report's numbers on a small hand-made set of records (known answers) and on real quick runs."""

from __future__ import annotations

import csv
import math
from dataclasses import asdict

import numpy as np
import pytest
from scipy.stats import ranksums

from benchmarks import report as R
from benchmarks.grid import RunSpec
from benchmarks.store import RecordStore
from tests.benchmarks.helpers import CSV_FILES
from tuners.results import ClosingEvaluation, Evaluation, PlanResult, StageResult

STAGED, SIMULT = "paper-staged", "paper-simultaneous"
E = math.exp


def _stage(name, env_id, costs, threshold, budget, optimizer, seed):
    evs = tuple(
        Evaluation(index=i, gains=(float(i), 0.0, 0.0), cost=float(c), log_cost=math.log(c), crashed=False,
                   completed=True, sim_time_s=0.5, opt_time_s=0.25)
        for i, c in enumerate(costs)
    )
    bi = int(np.argmin([e.log_cost for e in evs]))
    best = float(costs[bi])
    return StageResult(
        stage=name, env_id=env_id, loops=("roll",), optimizer=optimizer, seed=seed, evaluations=evs, best_index=bi,
        best_gains=evs[bi].gains, full_gains=(0.0,) * 18, best_cost=best, best_log_cost=math.log(best),
        cost_threshold=threshold, threshold_reached=threshold is not None and best < threshold,
        max_evaluations=budget, stop_reason="threshold" if threshold is not None and best < threshold else "budget",
        sim_time_s=0.5 * len(evs), opt_time_s=0.25 * len(evs), wall_time_s=1.0 * len(evs),
    )


def _closing(label, log_cost, completed, t):
    return ClosingEvaluation(label=label, gains=(0.0,) * 18, cost=E(log_cost), log_cost=log_cost, completed=completed,
                             completion_time_s=t if completed else math.inf, crashed=False, cap_s=300.0)


def _record(plan, optimizer, seed, stage_costs, tuned):
    spec = RunSpec(optimizer, plan, seed, budget_scale=0.05)
    if plan == STAGED:
        stages = (_stage("roll", "UUVStep-roll", stage_costs, 2.14, 3, optimizer, seed),)
    else:
        stages = (_stage("square", "UUVSquare", stage_costs, 6e21, 3, optimizer, seed),)
    res = PlanResult(plan=plan, optimizer=optimizer, seed=seed, stages=stages, final_gains=(0.0,) * 18,
                     closing=(_closing("tuned", *tuned), _closing("manual", 157.0, True, 158.9)),
                     wall_time_s=float(sum(len(s.evaluations) for s in stages)) + 0.5, options={})
    return {"key": spec.key, "spec": asdict(spec), "host": "h", "started": 0.0, "finished": 1.0, "status": "ok",
            "result": res.to_dict()}


# (plan, optimizer, seed) -> (stage costs, tuned closing (ln eTxIAE, completed, completion time))
DATA = {
    (STAGED, "random", 0): ([5.0, 3.0, 2.0], (60.0, True, 50.0)),  # reaches 2.14 at the 3rd evaluation
    (STAGED, "random", 1): ([4.0, 4.0, 4.0], (120.0, False, 0.0)),
    (STAGED, "cmaes", 0): ([2.1, 9.0, 9.0], (70.0, True, 60.0)),  # reaches it at the 1st
    (STAGED, "cmaes", 1): ([3.5, 3.0, 3.9], (80.0, True, 70.0)),
    (SIMULT, "random", 0): ([E(100), E(90)], (90.0, True, 100.0)),
    (SIMULT, "random", 1): ([E(80)], (100.0, True, 110.0)),
    (SIMULT, "cmaes", 0): ([E(95)], (110.0, True, 120.0)),
    (SIMULT, "cmaes", 1): ([E(80)], (130.0, False, 0.0)),  # ties random on seed 1
}


@pytest.fixture
def records():
    return [_record(p, o, s, costs, tuned) for (p, o, s), (costs, tuned) in DATA.items()]


@pytest.fixture
def runs(records):
    return R._runs(records)


def _rows(header, rows):
    return [dict(zip(header, r)) for r in rows]


def test_runs_flatten_and_count_evaluations(records, runs):
    assert len(runs) == len(DATA)
    assert [(r["plan"], r["optimizer"], r["seed"]) for r in runs] == sorted(DATA)
    for r in runs:
        costs, _ = DATA[(r["plan"], r["optimizer"], r["seed"])]
        assert r["n"] == len(costs) == sum(st["n"] for st in r["stages"])
        (st,) = r["stages"]
        assert np.array_equal(st["curve"], np.minimum.accumulate(np.log(costs) if r["plan"] == SIMULT else costs))
        assert st["time"][-1] == pytest.approx(0.75 * len(costs))
    to_target = {(r["plan"], r["optimizer"], r["seed"]): r["stages"][0]["evals_to_target"] for r in runs}
    assert to_target[(STAGED, "random", 0)] == 3
    assert to_target[(STAGED, "cmaes", 0)] == 1
    assert to_target[(STAGED, "random", 1)] is None and to_target[(STAGED, "cmaes", 1)] is None
    assert all(v is None for k, v in to_target.items() if k[0] == SIMULT)
    # failed records are left out
    assert len(R._runs([*records, {"key": "x", "status": "failed", "error": "E"}])) == len(DATA)


def test_cost_table(runs):
    h, rows = R.cost_table(runs)
    t = {(r["optimizer"], r["plan"]): r for r in _rows(h, rows)}
    assert list(t) == [("cmaes", STAGED), ("cmaes", SIMULT), ("random", STAGED), ("random", SIMULT)]
    assert t[("random", STAGED)]["evaluations mean (std)"] == "3.0 (0.0)"
    assert t[("random", SIMULT)]["evaluations mean (std)"] == "1.5 (0.7)"  # 2 and 1 evaluations
    assert t[("cmaes", SIMULT)]["evaluations mean (std)"] == "1.0 (0.0)"
    assert t[("random", SIMULT)]["wall [s] mean (std)"] == "2.0 (0.7)"
    assert all(r["runs"] == 2 for r in t.values())
    # 3 step evaluations x 49 s; 1.5 square evaluations x 230 s
    assert t[("random", STAGED)]["Simulink-equivalent [h]"] == f"{3 * 49 / 3600:.2f} (0.00)"
    assert t[("random", SIMULT)]["Simulink-equivalent [h]"].startswith(f"{1.5 * 230 / 3600:.2f} (")


def test_performance_table(runs):
    h, rows = R.performance_table(runs)
    t = _rows(h, rows)
    assert (t[0]["optimizer"], t[0]["gains"], t[0]["ln eTxIAE median"]) == ("-", "manual", "157.00")
    by = {(r["optimizer"], r["gains"]): r for r in t[1:]}
    assert set(by) == {(o, g) for o in ("random", "cmaes") for g in ("staged", "simultaneous")}
    rs = by[("random", "staged")]
    assert rs["runs"] == 2
    assert rs["ln eTxIAE median"] == "90.00"
    assert rs["not completing"] == 1
    assert rs["completion [s] mean (std)"] == "50.00 (0.00)"  # only the completing run
    m, s = np.mean([E(60), E(120)]), np.std([E(60), E(120)], ddof=1)
    assert rs["eTxIAE mean (std)"] == f"{m:.4g} ({s:.4g})"
    assert by[("cmaes", "staged")]["completion [s] mean (std)"] == f"65.00 ({np.std([60, 70], ddof=1):.2f})"
    assert by[("cmaes", "simultaneous")]["not completing"] == 1


def test_score_table_normalises_between_best_and_random_median(runs):
    h, rows = R.score_table(runs)
    t = {(r["plan"], r["stage"]): r for r in _rows(h, rows)}
    roll = t[(STAGED, "roll")]  # best 2.0, random median 3.0: random (0 + 2)/2, cmaes (0.1 + 1)/2
    assert (roll["best found"], roll["random median"]) == ("2", "3")
    assert (roll["random"], roll["cmaes"]) == ("1.000", "0.550")
    sq = t[(SIMULT, "square")]  # on ln cost: best 80, random median 85: random (2 + 0)/2, cmaes (3 + 0)/2
    assert (sq["best found"], sq["random median"]) == ("ln 80.00", "ln 85.00")
    assert (sq["random"], sq["cmaes"]) == ("1.000", "1.500")


def test_winrate_matrix(runs):
    opts, rate = R.winrate(runs)
    assert opts == ["cmaes", "random"]
    # random beats cmaes on (roll, 0) and (square, 0), loses (roll, 1), ties (square, 1): 2.5 / 4
    assert rate[1, 0] == pytest.approx(0.625) and rate[0, 1] == pytest.approx(0.375)
    assert np.isnan(rate[0, 0]) and np.isnan(rate[1, 1])


def test_winrate_with_missing_pairs_and_three_optimizers(records):
    extra = _record(STAGED, "tpe", 0, [1.0], (50.0, True, 40.0))  # tpe only on (roll, seed 0): best of all
    opts, rate = R.winrate(R._runs([*records, extra]))
    assert opts == ["tpe", "cmaes", "random"]
    assert rate[0, 1] == 1.0 and rate[0, 2] == 1.0 and rate[1, 0] == 0.0
    _check_winrate(rate)


def _check_winrate(rate):
    n = len(rate)
    for a in range(n):
        assert np.isnan(rate[a, a])
        for b in range(n):
            if a != b and np.isfinite(rate[a, b]):
                assert 0.0 <= rate[a, b] <= 1.0
                assert rate[a, b] + rate[b, a] == pytest.approx(1.0)


def test_rank_sum_tests_match_scipy(runs):
    h, rows = R.rank_sum_tests(runs)
    t = {(r["optimizer"], r["quantity"]): r for r in _rows(h, rows)}
    assert len(t) == 6
    ev = t[("random", "evaluations")]
    stat, p = ranksums([3, 3], [2, 1])
    assert (ev["statistic"], ev["p-value"]) == (f"{stat:.3f}", f"{p:.3g}")
    assert (ev["staged median"], ev["simultaneous median"], ev["n staged"], ev["n simult."]) == ("3", "1.5", 2, 2)
    cl = t[("cmaes", "closing ln eTxIAE")]
    stat, p = ranksums([70.0, 80.0], [110.0, 130.0])
    assert (cl["statistic"], cl["p-value"]) == (f"{stat:.3f}", f"{p:.3g}")
    for r in t.values():
        assert 0.0 <= float(r["p-value"]) <= 1.0


def test_target_table(runs):
    h, rows = R.target_table(runs)
    t = {(r["stage"], r["optimizer"]): r for r in _rows(h, rows)}
    assert t[("roll", "random")]["reached"] == "1/2" and t[("roll", "random")]["median evals to target"] == "3"
    assert t[("roll", "cmaes")]["reached"] == "1/2" and t[("roll", "cmaes")]["median evals to target"] == "1"
    assert t[("square", "random")]["reached"] == "0/2" and t[("square", "random")]["median evals to target"] == "-"
    assert t[("roll", "random")]["threshold"] == "2.14"


def test_figures_plot_the_medians(runs):
    fig = R.curves_figure(runs, STAGED)
    ax = fig.axes[0]
    lines = {ln.get_label(): ln for ln in ax.lines if not ln.get_label().startswith("_")}
    # roll best-so-far: random seeds [5, 3, 2] and [4, 4, 4] -> median [4.5, 3.5, 3]
    assert np.allclose(lines["random"].get_xdata(), [1, 2, 3])
    assert np.allclose(lines["random"].get_ydata(), [4.5, 3.5, 3.0])
    assert np.allclose(lines["cmaes"].get_ydata(), [2.8, 2.55, 2.55])
    ecdf = R.ecdf_figure(runs, STAGED).axes[0]
    steps = {ln.get_label(): ln.get_ydata() for ln in ecdf.lines}
    assert np.allclose(steps["random"], [0, 0, 0.5]) and np.allclose(steps["cmaes"], [0.5, 0.5, 0.5])
    assert R.curves_figure(runs, "no-such-plan") is None


def test_build_report_on_hand_made_records(records, tmp_path):
    store = RecordStore(tmp_path)
    for rec in records:
        store.write(rec)
    store.write({"key": "paper-staged__gp-bo__seed0__0000000000", "spec": {"optimizer": "gp-bo"}, "status": "failed",
                 "error": "RuntimeError: boom", "traceback": "..."})
    path = R.build_report(tmp_path)
    summary = path.read_text()
    assert f"{len(DATA)} finished runs and 1 failed runs" in summary
    assert "| paper-staged__gp-bo__seed0__0000000000 | RuntimeError: boom |" in summary
    for name in CSV_FILES:
        assert (tmp_path / name).is_file()
    with (tmp_path / "winrate.csv").open() as f:
        win = list(csv.reader(f))
    assert win == [["optimizer", "cmaes", "random"], ["cmaes", "nan", "0.375"], ["random", "0.625", "nan"]]
    assert (tmp_path / "winrate.png").is_file()


def test_report_numbers_on_quick_runs(quick_pool):
    runs = R._runs(quick_pool["records"].values())
    assert len(runs) == 8
    for r in runs:
        rec = quick_pool["records"][r["key"]]
        assert r["n"] == sum(len(s["evaluations"]) for s in rec["result"]["stages"])
        assert r["n"] == (45 if r["plan"] == STAGED else 50)
    opts, rate = R.winrate(runs)
    assert opts == ["cmaes", "random"]
    assert np.isfinite(rate[0, 1])  # they met on every stage and seed
    _check_winrate(rate)
    _, rows = R.rank_sum_tests(runs)
    assert len(rows) == 6 and all(0.0 <= float(r[5]) <= 1.0 for r in rows)
    header, scores = R.score_table(runs)
    col = header.index("random")
    assert len(scores) == 7 and all(r[col] == "1.000" for r in scores)  # random's median of 2 seeds is its mean
