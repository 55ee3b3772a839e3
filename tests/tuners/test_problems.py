"""The problem instances (tuners.problems): ids, stages, the objective against the recorded Simulink costs
and against the tuning loop, the box and input checks, targets and the shipped best known values."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tests.conftest import full_gains, recorded_costs
from tests.uuv_envs.test_fidelity import CHAOTIC, SQUARE_MEDIAN_DLOG, STEP_RTOL
from tuners.loop import run_stage
from tuners.plans.catalogue import PLANS
from tuners.problems import INSTANCES, Function, get, instance_ids
from uuv_envs.gains import loop_slice


def test_ids_are_unique_cover_both_vehicles_and_every_family_variant():
    # per vehicle, nominal and robust: 2 staged families of 6 stages and 4 square families of 1
    assert len(set(INSTANCES)) == len(INSTANCES) == 2 * 2 * (2 * 6 + 4)
    for iid in INSTANCES:
        vehicle, plan, stage = iid.split("/")
        assert get(iid).vehicle == vehicle and get(iid).plan == plan and get(iid).stage.name == stage


def test_a_shipped_plan_stage_is_its_instance_and_a_position_stage_flies_the_manual_attitude_gains():
    for name in ("paper-staged", "paper-staged-spec", "paper-simultaneous-progress", "paper-staged-robust",
                 "bluerov2-staged", "bluerov2-simultaneous-spec-progress"):
        plan = PLANS[name]
        prefix = "vita1" if name.startswith("paper") else "bluerov2-heavy"
        for st in plan.stages:
            inst = get(f"{prefix}/{name}/{st.name}")
            if not st.inherit:
                assert inst.stage == st
                continue
            assert inst.stage.inherit == () and inst.stage == replace(st, inherit=(), base_gains=inst.stage.base_gains)
            manual = inst.stage.vehicle.manual()
            base = np.array(inst.stage.base_gains)
            for loop in ("roll", "pitch", "yaw"):
                np.testing.assert_array_equal(base[loop_slice(loop)], manual[loop_slice(loop)])
            for loop in ("x", "y", "z"):
                np.testing.assert_array_equal(base[loop_slice(loop)], 0.0)


@pytest.mark.slow
def test_attitude_instances_give_the_recorded_simulink_iae(step_runs):
    """The paper's attitude stages fly every other gain at zero, as the recorded runs did: every evaluation
    within the fidelity tests' per-evaluation bound (a stated margin over the measured maximum)."""
    errs = []
    for run in step_runs:
        if run["dof"] not in ("roll", "pitch", "yaw"):
            continue
        f = get(f"vita1/paper-staged/{run['dof']}").function()
        g = full_gains(run)[:, loop_slice(run["dof"])]
        keep = [i for i in range(len(g)) if (run["dof"], run["run"], i) not in CHAOTIC]
        got = np.exp([e.value for e in f.evaluate_batch(g[keep])])
        errs.append(np.abs(got - recorded_costs(run)[keep]) / recorded_costs(run)[keep])
    err = np.concatenate(errs)
    assert len(err) == 827  # the recorded attitude evaluations, but the one chaotic episode
    assert err.max() <= STEP_RTOL


def test_the_square_instance_gives_the_recorded_simulink_cost(square_run):
    f = get("vita1/paper-simultaneous/square").function()
    g = full_gains(square_run)[:20]
    got = np.array([e.value for e in f.evaluate_batch(g)])
    dlog = np.abs(got - np.log(recorded_costs(square_run)[:20]))
    assert np.median(dlog) <= SQUARE_MEDIAN_DLOG


@pytest.mark.parametrize("iid", ["vita1/paper-staged-spec/x", "vita1/paper-simultaneous-spec-progress/square",
                                 "bluerov2-heavy/bluerov2-staged/yaw"])
def test_the_function_is_the_tuning_loops_cost_bit_for_bit(iid):
    inst = get(iid)
    res = run_stage(replace(inst.stage, max_evaluations=4, cost_threshold=None), "random", seed=3)
    evals = inst.function().evaluate_batch([e.gains for e in res.evaluations])
    for e, mine in zip(res.evaluations, evals):
        assert mine.value == (e.log_cost if e.objective_log_cost is None else e.objective_log_cost)
        assert mine.cost == e.cost
        assert mine.constraints == ({} if e.constraints is None else dict(e.constraints))
        assert mine.safe == e.safe


def test_targets_are_the_log_of_the_thresholds_where_the_objective_is_the_thresholds_cost():
    assert get("vita1/paper-staged/roll").target == pytest.approx(math.log(2.14), abs=0)
    assert get("vita1/paper-simultaneous/square").target == math.log(6e21)
    assert get("vita1/paper-simultaneous-progress/square").target is None  # the threshold is on eTxIAE
    assert get("vita1/paper-simultaneous-progress/square").threshold == 6e21
    assert get("vita1/paper-staged-spec/roll").target == math.log(2.68)
    assert get("vita1/paper-simultaneous-spec/square").target is None
    assert get("vita1/paper-staged/roll").objective == "ln IAE"
    assert get("vita1/paper-simultaneous-progress/square").objective == "ln progress"
    assert get("vita1/paper-staged-robust/roll").objective.startswith("ln IAE (cvar:0.9")


def test_names_bounds_and_constraints():
    inst = get("vita1/paper-staged-spec/x")
    assert inst.names == ("kp_x", "ki_x", "kd_x") and inst.dimension == 3
    np.testing.assert_array_equal(inst.bounds, inst.stage.search_box)
    assert inst.constraints == ("overshoot <= 10", "settling_time <= 8")
    e = inst.function().evaluate(inst.bounds.mean(axis=1))
    assert tuple(e.constraints) == inst.constraint_names
    assert e.feasible == all(v <= 0 for v in e.constraints.values())
    sq = get("vita1/paper-simultaneous/square")
    assert sq.dimension == 18 and sq.names[:3] == ("kp_x", "ki_x", "kd_x") and sq.names[-1] == "kd_yaw"
    assert get("vita1/paper-staged/roll").constraints == ()


def test_bad_input_is_refused_by_name():
    with pytest.raises(ValueError, match="vita1/paper-staged/roll"):
        get("vita1/paper-staged/rol")
    with pytest.raises(TypeError, match="instance_id"):
        get(3)
    with pytest.raises(ValueError, match="matches no instance"):
        instance_ids("nothing/*")
    f = get("vita1/paper-staged/roll").function()
    with pytest.raises(ValueError, match=r"'ki_roll' of row 0 is 7.0, outside \[0.0, 5.0\]"):
        f([1.0, 7.0, 1.0])
    with pytest.raises(ValueError, match="shape"):
        f([1.0, 1.0])
    with pytest.raises(ValueError, match="finite"):
        f([1.0, float("nan"), 1.0])
    with pytest.raises(ValueError, match="evaluate_batch"):
        f.evaluate([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    with pytest.raises(ValueError, match="seed"):
        Function(get("vita1/paper-staged/roll"), seed=-1)


def test_a_repeated_point_is_flown_once_and_a_robust_instance_is_seeded():
    f = get("vita1/paper-staged/roll").function()
    assert f([1.0, 0.1, 0.5]) == f([1.0, 0.1, 0.5]) and f.evaluations == 1
    robust = get("vita1/paper-staged-robust/roll")
    assert robust.noisy and not get("vita1/paper-staged/roll").noisy
    a = [robust.function(seed=s)([1.0, 0.1, 0.5]) for s in (0, 0, 1)]
    assert a[0] == a[1] and a[0] != a[2]


def test_every_shipped_best_known_value_flies_again_inside_its_box_and_feasible():
    known = [i for i in INSTANCES if get(i).best_known is not None]
    # the table covers every instance; only a constrained one may have no feasible value known
    assert all(get(i).constraints for i in INSTANCES if i not in known)
    assert all(get(i).ms_per_evaluation is not None for i in INSTANCES)
    assert len(known) >= 40
    for iid in known:
        inst = get(iid)
        best = inst.best_known
        g = np.array(best.gains)
        assert np.all(g >= inst.bounds[:, 0]) and np.all(g <= inst.bounds[:, 1]), iid
        if inst.noisy:
            continue  # its value is one noise draw of the run that found it
        if inst.dimension == 18:
            continue  # an unfinished square can tumble, and a tumbling flight amplifies another CPU's last bits
        # the same code on another machine differs in the last bits of a cost (1 to 6 ulps seen between two
        # CPUs, docs/results/report.md); a smooth step episode keeps that far below 1e-9
        e = inst.function().evaluate(g)
        assert e.feasible, iid
        assert e.value == pytest.approx(best.value, rel=1e-9, abs=1e-9), iid
