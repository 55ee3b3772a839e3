"""uuv-bench keys a TOML plan's records by its content: an edited plan file is a new run, never an old record."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks.cli import main
from benchmarks.grid import RunSpec, make_grid, run_one
from benchmarks.store import RecordStore

PLAN = 'name = "mine"\n[[stages]]\nname = "yaw"\nenv = "UUVStep-yaw"\nenv_kwargs = { duration_s = 5.0 }\nmax_evaluations = %d\n'


def _plan(path: Path, budget: int) -> Path:
    path.write_text(PLAN % budget)
    return path


def test_editing_a_plan_file_changes_its_runs_keys_and_the_same_content_keeps_them(tmp_path):
    plan = _plan(tmp_path / "p.toml", 3)
    (before,) = make_grid(["random"], [str(plan)], 1)
    assert make_grid(["random"], [str(plan)], 1)[0].key == before.key  # read again: the same key
    _plan(plan, 4)
    (after,) = make_grid(["random"], [str(plan)], 1)
    assert after.plan == before.plan and after.key != before.key
    assert after.plan_digest != before.plan_digest


def test_built_in_plans_have_no_digest_and_their_keys_stay():
    (spec,) = make_grid(["random"], ["paper-staged"], 1, budget_scale=0.05)
    assert spec.plan_digest is None and "plan_digest" not in spec.to_dict()
    assert spec.key == RunSpec(optimizer="random", plan="paper-staged", seed=0, budget_scale=0.05).key


def test_a_run_whose_plan_file_changed_after_the_grid_was_made_fails_instead_of_running_the_new_content(tmp_path):
    plan = _plan(tmp_path / "p.toml", 3)
    (spec,) = make_grid(["random"], [str(plan)], 1)
    _plan(plan, 4)
    rec = run_one(spec)
    assert rec["status"] == "failed" and "changed after the grid was made" in rec["error"]


@pytest.mark.slow
def test_uuv_bench_reruns_an_edited_plan_file_with_its_new_budget(tmp_path, capsys):
    plan = _plan(tmp_path / "p.toml", 3)
    argv = ["--optimizers", "random", "--plans", str(plan), "--seeds", "1", "--workers", "1", "--out",
            str(tmp_path / "out"), "--no-progress"]
    assert main(argv) == 0
    assert "0 already finished, 1 to run" in capsys.readouterr().out
    _plan(plan, 4)
    assert main(argv) == 0
    assert "0 already finished, 1 to run" in capsys.readouterr().out
    records = RecordStore(tmp_path / "out").records()
    budgets = sorted(r["result"]["stages"][0]["max_evaluations"] for r in records)
    assert budgets == [3, 4]
    assert main(argv) == 0  # unchanged now: the record of the new content is reused
    assert "1 already finished, 0 to run" in capsys.readouterr().out
    assert all(json.dumps(r["spec"]).count("plan_digest") == 1 for r in records)
