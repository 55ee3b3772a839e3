"""uuv-bench --optimizers: any name the tuners registry accepts, user factories, and the groups."""

from __future__ import annotations

import argparse

import pytest

from benchmarks.cli import _check_optimizers
from benchmarks.grid import DEFAULT_OPTIMIZERS, RunSpec, expand_optimizers, run_one
from tuners.optimizer import optimizer_names

TINY_PLAN = """
name = "tiny"

[[stages]]
name = "roll"
env = "UUVStep-roll"
max_evaluations = 4
"""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # noqa: D102 - raise instead of exiting
        raise SystemExit(message)


def test_groups_expand_without_duplicates():
    assert DEFAULT_OPTIMIZERS == ("gp-bo", "bo", "tpe", "cmaes", "random", "nevergrad:OnePlusOne",
                                  "nevergrad:TwoPointsDE", "rl")
    assert expand_optimizers(["default"]) == list(DEFAULT_OPTIMIZERS)
    assert expand_optimizers(["random", "default"])[0] == "random"
    assert expand_optimizers(["random", "default"]).count("random") == 1
    assert expand_optimizers(["all"]) == list(dict.fromkeys(optimizer_names()))


def test_family_member_and_user_factory_names_are_accepted():
    names = ["optuna:RandomSampler", "random", "tests.benchmarks.failing_optimizer:Flaky"]
    assert _check_optimizers(names, _Parser()) == names


def test_unknown_family_member_fails_naming_it():
    with pytest.raises(SystemExit, match="TPESampel"):
        _check_optimizers(["optuna:TPESampel"], _Parser())


def test_all_leaves_out_names_that_cannot_load_and_says_so(capsys, monkeypatch):
    import tuners.optimizer

    broken = "no_such_module_xyz:Factory"  # as a backend whose module or library is missing
    monkeypatch.setattr(tuners.optimizer, "optimizer_names", lambda: ("random", broken, "cmaes"))
    assert _check_optimizers(["all"], _Parser()) == ["random", "cmaes"]
    assert f"'all' leaves out {broken!r}: it cannot be loaded (ImportError" in capsys.readouterr().err
    with pytest.raises(SystemExit, match=f"{broken!r} cannot be loaded"):
        _check_optimizers([broken], _Parser())


def test_a_family_member_runs_through_the_grid(tmp_path):
    plan = tmp_path / "tiny.toml"
    plan.write_text(TINY_PLAN)
    rec = run_one(RunSpec(optimizer="optuna:RandomSampler", plan=str(plan), seed=0))
    assert rec["status"] == "ok", rec.get("traceback")
    assert rec["result"]["n_evaluations"] == 4
    assert "optuna-RandomSampler" in rec["key"]
