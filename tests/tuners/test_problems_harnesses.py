"""The instances in the harnesses optimiser researchers use: OptunaHub, IOHprofiler and Nevergrad."""

from __future__ import annotations

import importlib.util
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tuners.loop import run_stage, stage_seed
from tuners.problems import get

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def hub():
    optunahub = pytest.importorskip("optunahub")
    return optunahub.load_local_module("benchmarks/uuv_pid_tuning", registry_root=str(ROOT / "optunahub"))


def test_the_optunahub_package_has_the_registry_layout():
    pkg = ROOT / "optunahub" / "benchmarks" / "uuv_pid_tuning"
    assert {p.name for p in pkg.iterdir()} >= {"__init__.py", "README.md", "LICENSE", "example.py", "requirements.txt"}
    front = (pkg / "README.md").read_text(encoding="utf-8").split("---")[1]
    for key in ("author:", "title:", "description:", "tags:", "optuna_versions:", "license:"):
        assert key in front


def test_the_problem_has_the_instances_space_and_evaluates_its_function(hub):
    import optuna

    p = hub.Problem("vita1/paper-staged-spec/roll")
    inst = get("vita1/paper-staged-spec/roll")
    assert list(p.search_space) == list(inst.names)
    assert [(d.low, d.high) for d in p.search_space.values()] == [tuple(r) for r in inst.bounds]
    assert p.directions == [optuna.study.StudyDirection.MINIMIZE]
    params = {"kp_roll": 1.0, "ki_roll": 0.1, "kd_roll": 0.5}
    assert p.evaluate(params) == inst.function()([1.0, 0.1, 0.5])
    assert p.evaluate_constraints(params) == inst.function().evaluate([1.0, 0.1, 0.5]).constraints
    assert hub.Problem("vita1/paper-staged/roll").evaluate_constraints(params) == {}
    with pytest.raises(ValueError, match="missing"):
        p.evaluate({"kp_roll": 1.0})
    with pytest.raises(TypeError, match="dict"):
        p.evaluate([1.0, 0.1, 0.5])


def test_a_study_sets_the_constraints_on_each_trial_and_flies_each_point_once(hub):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    p = hub.Problem("vita1/paper-staged-spec/roll")
    study = optuna.create_study(directions=p.directions, sampler=optuna.samplers.TPESampler(seed=0))
    study.optimize(p, n_trials=6)
    assert p.function.evaluations == 6
    for t in study.trials:
        e = get("vita1/paper-staged-spec/roll").function().evaluate([t.params[n] for n in p.search_space])
        assert t.value == e.value
        assert dict(t.constraints) == pytest.approx(e.constraints)


@pytest.mark.slow
@pytest.mark.parametrize("sampler", ["TPESampler", "CmaEsSampler"])
def test_a_sampler_on_the_problem_asks_what_it_asks_through_uuv_tune(hub, sampler):
    """Same seed, same sampler: the same trials, evaluation for evaluation (the box in other units: to 1e-12)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    inst = get("vita1/paper-staged/roll")
    res = run_stage(replace(inst.stage, cost_threshold=None, max_evaluations=30), f"optuna:{sampler}", seed=1)
    study = optuna.create_study(sampler=getattr(optuna.samplers, sampler)(seed=stage_seed(1, "roll")))
    study.optimize(hub.Problem("vita1/paper-staged/roll"), n_trials=30)
    for e, t in zip(res.evaluations, study.trials, strict=True):
        np.testing.assert_allclose([t.params[n] for n in inst.names], e.gains, rtol=1e-12, atol=1e-12)
        assert t.value == pytest.approx(e.log_cost, rel=1e-9)


def test_ioh_wraps_an_instance_with_its_box_target_and_hidden_constraints():
    ioh = pytest.importorskip("ioh")
    from tuners.problems import to_ioh
    from tuners.problems.ioh_suite import ioh_name, ioh_problem_ids

    iid = "vita1/paper-staged-spec/roll"
    p = to_ioh(iid)
    inst = get(iid)
    assert p.meta_data.name == ioh_name(iid) == "uuv.vita1.paper-staged-spec.roll"
    assert p.meta_data.problem_id == ioh_problem_ids()[iid] and p.meta_data.n_variables == 3
    np.testing.assert_array_equal(p.bounds.lb, inst.bounds[:, 0])
    np.testing.assert_array_equal(p.bounds.ub, inst.bounds[:, 1])
    assert p.optimum.y == pytest.approx(math.log(2.68))
    x = np.array([1.0, 0.1, 0.5])
    e = inst.function().evaluate(x)
    assert p(x) == e.value  # the objective is not penalised (HIDDEN)
    assert len(set(ioh_problem_ids().values())) == 64
    assert isinstance(p, ioh.iohcpp.problem.RealSingleObjective)
    with pytest.raises(ValueError, match="not of"):
        to_ioh("vita1/paper-staged/yaw", function=inst.function())


@pytest.mark.slow
def test_ioh_analyzer_files_are_what_iohanalyzer_reads(tmp_path):
    pytest.importorskip("ioh")
    from benchmarks.studies.ioh_run import read_back, run

    run(tmp_path, ["vita1/paper-staged/roll", "bluerov2-heavy/bluerov2-staged-spec/z"], budget=12, runs=2)
    counts = read_back(tmp_path, budget=12)
    assert counts["meta_files"] == 4 and counts["runs"] == 8 and counts["rows"] >= 8
    with pytest.raises(AssertionError, match="evaluations, not 13"):
        read_back(tmp_path, budget=13)


def test_nevergrad_function_is_the_instance_and_copies_for_the_benchmark():
    ng = pytest.importorskip("nevergrad")
    from tuners.problems.nevergrad_functions import UUVFunction

    f = UUVFunction("vita1/paper-staged/x")
    assert f.descriptors["instance_id"] == "vita1/paper-staged/x" and f.dimension == 3
    g = f.copy()
    assert g is not f and g.descriptors == f.descriptors
    opt = ng.optimizers.OnePlusOne(parametrization=f.parametrization, budget=8)
    rec = opt.minimize(f)
    assert f.instance_function.evaluations == 8
    assert f(rec.value) == get("vita1/paper-staged/x").function()(rec.value)
    with pytest.raises(ValueError, match="outside"):
        f(np.array([1.0, 1.0, 1.0]))  # kp_x below its box


def test_nevergrad_benchmark_experiments_when_its_dependencies_are_installed():
    if importlib.util.find_spec("cv2") is None or importlib.util.find_spec("torchvision") is None:
        pytest.skip("nevergrad.benchmark needs opencv and torchvision, which `make test` does not install (docs/problems.md)")
    from tuners.problems.nevergrad_functions import experiments

    xps = list(experiments(["vita1/paper-staged/roll"], ["OnePlusOne", "RandomSearch"], budget=5, seed=0))
    assert len(xps) == 2
    for xp in xps:
        xp.run()
        assert xp.result["loss"] > 0
    with pytest.raises(ValueError, match="NoSuchOptimizer"):
        list(experiments(["vita1/paper-staged/roll"], ["NoSuchOptimizer"]))
