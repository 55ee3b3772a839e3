"""Stages tuned on another objective than the paper's: what the optimiser is told, what is recorded and what stops the run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tuners import Stage, run_stage
from tuners.plans import PLANS, get_plan
from tuners.results import Evaluation, StageResult
from uuv_envs import MANUAL_GAINS, PlantConfig, SquareTask, simulate_batch
from uuv_envs.objectives import as_objective

SHORT = 20.0  # s: nothing completes the square this fast, so the two costs always differ


class _Told:
    """Evaluates scripted unit points and keeps what it was told."""

    def __init__(self, *, context, seed, script):
        self.script = list(script)
        self.told: list[tuple[np.ndarray, np.ndarray]] = []
        _Told.last = self

    def ask(self, n):
        return self.script.pop(0) if self.script else np.zeros((0, 18))

    def tell(self, x, cost, log_cost):
        self.told.append((np.array(cost), np.array(log_cost)))

    observe = tell

    def close(self):
        pass


@pytest.fixture
def told(register_backend):
    return register_backend("test-told-backend", _Told)


def _square(**kw) -> Stage:
    env = {"objective": "progress", "max_duration_s": SHORT}
    return Stage(name="square", env_id="UUVSquare", env_kwargs=env, **kw)


def _gains() -> np.ndarray:
    """Three gain sets: the manual gains, and two scalings of them (all unfinished in 20 s)."""
    return np.asarray(MANUAL_GAINS)[None, :] * np.array([[1.0], [2.0], [0.5]])


def test_the_optimiser_is_told_the_objective_and_the_record_keeps_both(told):
    g = _gains()
    r = run_stage(_square(max_evaluations=3, initial_points=tuple(map(tuple, g))), told, options={"script": []})
    (cost, log_cost), = _Told.last.told
    task = SquareTask(max_duration_s=SHORT)
    b = simulate_batch(np.array([e.gains for e in r.evaluations]), task)  # the flown gains (through the unit cube)
    _, prog_log = as_objective("progress", task).evaluate(b, task, PlantConfig())
    np.testing.assert_array_equal(log_cost, prog_log)  # the optimiser saw the progress cost
    np.testing.assert_array_equal([e.log_cost for e in r.evaluations], b.log_cost)  # the record: the paper's
    np.testing.assert_array_equal([e.objective_log_cost for e in r.evaluations], prog_log)
    assert all(e.objective_log_cost > e.log_cost for e in r.evaluations)
    # the best gains are chosen on the paper's cost
    assert r.best_index == int(np.argmin(b.log_cost)) and r.best_log_cost == b.log_cost.min()


def test_the_threshold_stop_follows_the_papers_cost_where_the_two_disagree(told):
    g = _gains()
    task = SquareTask(max_duration_s=SHORT)
    b = simulate_batch(g, task)
    prog_cost, _ = as_objective("progress", task).evaluate(b, task, PlantConfig())
    order = np.argsort(b.cost)
    lo, mid = order[0], order[1]
    # a threshold between the two lowest paper costs, far below every progress cost: only the
    # paper's cost can meet it, at the row of lowest paper cost
    thr = float(np.sqrt(b.cost[lo] * b.cost[mid]))
    assert prog_cost.min() > thr
    rows = tuple(map(tuple, g[[mid, lo, mid]]))
    r = run_stage(_square(max_evaluations=3, initial_points=rows, cost_threshold=thr), told, options={"script": []})
    assert r.stop_reason == "threshold" and r.n_evaluations == 2 and r.threshold_reached
    # and the same stage on the paper's own objective stops at the same evaluation
    paper = Stage(name="square", env_id="UUVSquare", env_kwargs={"max_duration_s": SHORT}, max_evaluations=3,
                  initial_points=rows, cost_threshold=thr)
    rp = run_stage(paper, told, options={"script": []})
    assert rp.n_evaluations == 2
    assert [e.cost for e in rp.evaluations] == [e.cost for e in r.evaluations]


def test_records_of_the_papers_objective_are_unchanged_and_the_objectives_round_trip():
    e = Evaluation(index=0, gains=(1.0,), cost=2.0, log_cost=0.69, crashed=False, completed=False, sim_time_s=0.1,
                   opt_time_s=0.0)
    assert set(e.to_dict()) == {"index", "gains", "cost", "log_cost", "crashed", "completed", "sim_time_s",
                                "opt_time_s"}
    assert Evaluation.from_dict(json.loads(json.dumps(e.to_dict()))) == e
    p = Evaluation(**{**e.__dict__, "objective_cost": float("inf"), "objective_log_cost": 900.0})
    back = Evaluation.from_dict(json.loads(json.dumps(p.to_dict())))
    assert back == p and back.seen_log_cost == 900.0 and e.seen_log_cost == 0.69


def test_a_progress_stage_result_round_trips(told):
    g = _gains()
    r = run_stage(_square(max_evaluations=3, initial_points=tuple(map(tuple, g))), told, options={"script": []})
    assert StageResult.from_dict(json.loads(json.dumps(r.to_dict()))) == r


def test_the_progress_plans_are_the_papers_simultaneous_plan_with_another_objective():
    paper, prog = get_plan("paper-simultaneous").stages[0], get_plan("paper-simultaneous-progress").stages[0]
    assert prog.env_kwargs == {"objective": "progress"}
    assert (prog.max_evaluations, prog.cost_threshold) == (paper.max_evaluations, paper.cost_threshold) == (1000, 6e21)
    robust = get_plan("paper-simultaneous-progress-robust").stages[0]
    assert robust.env_kwargs == {**get_plan("paper-simultaneous-robust").stages[0].env_kwargs, "objective": "progress"}
    assert "paper-simultaneous-progress" in PLANS


def test_without_thresholds_runs_every_stage_to_its_budget():
    plan = get_plan("paper-staged").without_thresholds()
    assert plan.name == "paper-staged-full-budget"
    assert all(s.cost_threshold is None for s in plan.stages)
    assert [s.max_evaluations for s in plan.stages] == [s.max_evaluations for s in get_plan("paper-staged").stages]
    assert plan.without_thresholds() == plan


# ------------------------------------------------------------------ --full-budget
THRESHOLDED = ('name = "p"\n[[stages]]\nname = "yaw"\nenv = "UUVStep-yaw"\nenv_kwargs = { duration_s = 5.0 }\n'
               'max_evaluations = 6\ncost_threshold = 1000.0\n')


def test_uuv_tune_full_budget_runs_past_the_threshold_in_a_folder_of_its_own(tmp_path, no_figures):
    import tuners.cli as cli
    from tuners import PlanResult

    plan = tmp_path / "p.toml"
    plan.write_text(THRESHOLDED)  # every yaw gain set is below IAE 1000: the first evaluation stops it
    base = ["--plan", str(plan), "--optimizer", "random", "--out", str(tmp_path / "o"), "--no-progress",
            "--closing-cap", "20"]
    assert cli.main(base) == 0 and cli.main([*base, "--full-budget"]) == 0
    results = {r.plan: r for r in (PlanResult.load(p / "result.json") for p in (tmp_path / "o").iterdir())}
    assert set(results) == {"p", "p-full-budget"}
    stopped, full = results["p"].stages[0], results["p-full-budget"].stages[0]
    assert (stopped.n_evaluations, stopped.stop_reason) == (1, "threshold")
    assert (full.n_evaluations, full.stop_reason, full.cost_threshold) == (6, "budget", None)
    assert full.evaluations[0].gains == stopped.evaluations[0].gains  # the same run, only not stopped


def test_uuv_bench_full_budget_specs_have_keys_of_their_own_and_paper_keys_stay():
    from benchmarks.grid import RunSpec, make_grid, run_one

    (plain,) = make_grid(["random"], ["paper-staged"], 1, budget_scale=0.05)
    (full,) = make_grid(["random"], ["paper-staged"], 1, budget_scale=0.05, full_budget=True)
    assert "full_budget" not in plain.to_dict() and full.to_dict()["full_budget"] is True
    assert plain.key == RunSpec(optimizer="random", plan="paper-staged", seed=0, budget_scale=0.05).key != full.key
    with pytest.raises(TypeError, match="full_budget"):
        RunSpec(optimizer="random", plan="paper-staged", seed=0, full_budget="yes")
    rec = run_one(RunSpec(optimizer="random", plan="paper-staged", seed=0, budget_scale=0.02, full_budget=True,
                          closing_cap_s=20.0))
    assert rec["status"] == "ok" and rec["result"]["plan"] == "paper-staged-full-budget"
    assert all(s["cost_threshold"] is None and s["stop_reason"] == "budget" for s in rec["result"]["stages"])
