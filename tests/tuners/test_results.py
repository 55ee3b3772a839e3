"""Result records: JSON save/load round trips, non-finite numbers, derived totals."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import tuners
from tests.tuners.conftest import SHORT_STEP
from tuners import ClosingEvaluation, Plan, PlanResult, Stage, StageResult
from tuners.results import SCHEMA_VERSION


def _strict_json(text: str):
    """Standard JSON only: no NaN/Infinity tokens."""

    def reject(token):
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=reject)


@pytest.fixture(scope="module")
def small_result() -> PlanResult:
    """Two short stages (one with a threshold, one without) and a closing run too short to finish."""
    plan = Plan(
        "tiny",
        (
            Stage(name="roll", env_id="UUVStep-roll", env_kwargs=SHORT_STEP, max_evaluations=6, cost_threshold=2.0),
            Stage(name="x", env_id="UUVStep-x", env_kwargs=SHORT_STEP, max_evaluations=5, inherit=("roll",)),
        ),
    )
    return tuners.run_plan(plan, "cmaes", seed=2, options={"sigma0": 0.2}, closing_cap_s=20.0)


def test_closing_that_does_not_finish_has_an_infinite_completion_time(small_result):
    for c in small_result.closing:
        assert c.cap_s == 20.0 and not c.completed
        assert c.completion_time_s == math.inf
        assert math.isfinite(c.cost) and math.isfinite(c.log_cost)


def test_save_load_round_trip(small_result, tmp_path):
    path = small_result.save(tmp_path / "sub" / "result.json")
    assert path == tmp_path / "sub" / "result.json" and path.exists()
    assert not (tmp_path / "sub" / "result.json.tmp").exists()  # written atomically
    data = _strict_json(path.read_text())
    assert data["schema_version"] == SCHEMA_VERSION
    assert data["closing"][0]["completion_time_s"] == "inf"  # stored as a string...
    back = PlanResult.load(path)
    assert back.closing_of("tuned").completion_time_s == math.inf  # ...and restored as a float
    assert back == small_result
    assert back.to_dict() == small_result.to_dict()
    assert back.options == {"sigma0": 0.2}
    assert back.stages[1].cost_threshold is None and back.stages[0].cost_threshold == 2.0
    assert isinstance(back.stages[0].loops, tuple) and isinstance(back.stages[0].evaluations[0].gains, tuple)
    np.testing.assert_array_equal(back.stages[0].best_so_far(), small_result.stages[0].best_so_far())


def test_derived_totals_are_written(small_result):
    d = small_result.to_dict()
    assert d["n_evaluations"] == small_result.n_evaluations == sum(s.n_evaluations for s in small_result.stages)
    assert d["sim_time_s"] == pytest.approx(small_result.sim_time_s)
    assert d["opt_time_s"] == pytest.approx(small_result.opt_time_s)
    for sd, s in zip(d["stages"], small_result.stages):
        assert sd["n_evaluations"] == s.n_evaluations == len(sd["evaluations"])


def test_non_finite_costs_round_trip(small_result, tmp_path):
    """A square crash with a long cap has an infinite cost; JSON keeps it as a string."""
    st = small_result.stages[0]
    evs = list(st.evaluations)
    evs[0] = dataclasses.replace(evs[0], cost=math.inf, log_cost=1003.7, crashed=True, completed=False)
    weird = dataclasses.replace(st, evaluations=tuple(evs), best_cost=math.inf, best_log_cost=-math.inf)
    closing = dataclasses.replace(small_result.closing[0], cost=math.inf)
    res = dataclasses.replace(small_result, stages=(weird, small_result.stages[1]), closing=(closing,))
    path = res.save(tmp_path / "r.json")
    data = _strict_json(path.read_text())
    assert data["stages"][0]["evaluations"][0]["cost"] == "inf"
    assert data["stages"][0]["best_log_cost"] == "-inf"
    back = PlanResult.load(path)
    assert back == res
    assert back.stages[0].evaluations[0].cost == math.inf and back.closing[0].cost == math.inf


def test_stage_and_closing_dicts_round_trip(small_result):
    for s in small_result.stages:
        assert StageResult.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    for c in small_result.closing:
        assert ClosingEvaluation.from_dict(json.loads(json.dumps(c.to_dict()))) == c


def test_save_overwrites(small_result, tmp_path):
    path = tmp_path / "result.json"
    path.write_text("old")
    small_result.save(path)
    assert PlanResult.load(path) == small_result


def test_the_record_is_json_with_one_space_indent_and_no_temporary_file_left(small_result, tmp_path):
    path = small_result.save(tmp_path / "result.json")
    assert path.read_text() == json.dumps(small_result.to_dict(), indent=1)
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]


def test_save_replaces_a_symlink_instead_of_writing_through_it(small_result, tmp_path):
    elsewhere = tmp_path / "elsewhere.json"
    elsewhere.write_text("keep")
    (tmp_path / "run").mkdir()
    link = tmp_path / "run" / "result.json"
    link.symlink_to(elsewhere)
    small_result.save(link)
    assert elsewhere.read_text() == "keep" and not link.is_symlink()
    assert PlanResult.load(link) == small_result


def test_a_stage_checkpoint_is_written_atomically_in_the_same_form(small_result, tmp_path):
    from tuners.checkpoint import StageStore

    store = StageStore(tmp_path)
    st = small_result.stages[0]
    path = store.save(st, "abc")
    assert path.read_text() == json.dumps({"fingerprint": "abc", "result": st.to_dict()}, indent=1)
    assert [p.name for p in (tmp_path / "stages").iterdir()] == [path.name]
    assert store.load(st.stage, "abc") == st
