"""Whole plans: the attitude-to-position hand-off, the final gains, the closing test, workers."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import tuners
from tests.tuners.conftest import SHORT_STEP
from tuners import Plan, Stage, get_plan, run_plan
from tuners.runner import assemble_gains
from uuv_envs import MANUAL_GAINS, SquareTask, StepTask, simulate
from uuv_envs.gains import loop_slice

ATT = ("roll", "pitch", "yaw")
POS = ("x", "y", "z")


@pytest.fixture(scope="module")
def staged() -> tuners.PlanResult:
    """paper-staged at 5 % of its budgets (10 attitude, 5 position evaluations), GP-BO, one process."""
    return run_plan(get_plan("paper-staged").with_budget_scale(0.05), "gp-bo", seed=0)


@pytest.fixture(scope="module")
def staged_2_workers() -> tuners.PlanResult:
    return run_plan(get_plan("paper-staged").with_budget_scale(0.05), "gp-bo", seed=0, workers=2)


def _stage(result, name):
    (s,) = [s for s in result.stages if s.stage == name]
    return s


def test_plan_result_header(staged):
    assert staged.plan == "paper-staged" and staged.optimizer == "gp-bo" and staged.seed == 0
    assert [s.stage for s in staged.stages] == list(ATT + POS)
    assert [s.max_evaluations for s in staged.stages] == [10, 10, 10, 5, 5, 5]
    for s in staged.stages:
        assert s.n_evaluations == s.max_evaluations or s.stop_reason == "threshold"
    assert staged.n_evaluations == sum(s.n_evaluations for s in staged.stages)
    assert staged.sim_time_s == pytest.approx(sum(s.sim_time_s for s in staged.stages))
    assert staged.opt_time_s == pytest.approx(sum(s.opt_time_s for s in staged.stages))
    assert staged.wall_time_s >= staged.sim_time_s + staged.opt_time_s


def test_attitude_stages_run_with_every_other_gain_at_zero(staged):
    for name in ATT:
        s = _stage(staged, name)
        full = np.asarray(s.full_gains)
        np.testing.assert_array_equal(full[loop_slice(name)], s.best_gains)
        rest = np.ones(18, bool)
        rest[loop_slice(name)] = False
        np.testing.assert_array_equal(full[rest], 0.0)


def test_position_stages_inherit_exactly_the_best_attitude_gains(staged):
    for name in POS:
        s = _stage(staged, name)
        full = np.asarray(s.full_gains)
        for att in ATT:
            np.testing.assert_array_equal(full[loop_slice(att)], _stage(staged, att).best_gains)
        np.testing.assert_array_equal(full[loop_slice(name)], s.best_gains)
        for other in POS:
            if other != name:
                np.testing.assert_array_equal(full[loop_slice(other)], 0.0)
        # the recorded cost is the cost of these 18 gains on the stage's step
        ep = simulate(full, StepTask(dof=name))
        assert s.best_cost == pytest.approx(ep.cost, rel=1e-9)


def test_final_gains_assemble_every_stages_best_loop_gains(staged):
    final = np.asarray(staged.final_gains)
    assert final.shape == (18,)
    for name in ATT + POS:
        np.testing.assert_array_equal(final[loop_slice(name)], _stage(staged, name).best_gains)


def test_closing_evaluation_of_tuned_and_manual_gains(staged):
    tuned, manual = staged.closing_of("tuned"), staged.closing_of("manual")
    assert [c.label for c in staged.closing] == ["tuned", "manual"]
    assert tuned.gains == staged.final_gains and manual.gains == tuple(float(v) for v in MANUAL_GAINS)
    assert tuned.cap_s == manual.cap_s == 300.0
    ep = simulate(np.asarray(staged.final_gains), SquareTask(max_duration_s=300.0))
    assert tuned.cost == pytest.approx(ep.cost, rel=1e-9) and tuned.completed == ep.completed
    # the manual gains finish the square at about 158.9 s (the paper's figure)
    assert manual.completed and not manual.crashed
    assert manual.completion_time_s == pytest.approx(158.9, abs=0.5)
    assert manual.log_cost == pytest.approx(math.log(manual.cost))
    with pytest.raises(KeyError):
        staged.closing_of("nominal")


def _same_runs(a, b):
    assert [s.stage for s in a.stages] == [s.stage for s in b.stages]
    for sa, sb in zip(a.stages, b.stages):
        assert [(e.gains, e.cost, e.log_cost, e.crashed) for e in sa.evaluations] == [
            (e.gains, e.cost, e.log_cost, e.crashed) for e in sb.evaluations
        ], sa.stage
        assert (sa.best_index, sa.best_gains, sa.full_gains, sa.stop_reason) == (
            sb.best_index,
            sb.best_gains,
            sb.full_gains,
            sb.stop_reason,
        )
    assert a.final_gains == b.final_gains
    assert [(c.cost, c.completion_time_s) for c in a.closing] == [(c.cost, c.completion_time_s) for c in b.closing]


@pytest.mark.slow
def test_two_workers_give_the_same_gp_bo_result(staged, staged_2_workers):
    """About 10 s: the stages run in two spawned worker processes."""
    _same_runs(staged, staged_2_workers)


@pytest.mark.slow
def test_two_workers_give_the_same_random_search_result(tmp_path):
    """The process plumbing (seeds, hand-off across waves, order of results, stages stored by
    the parent as the workers finish them) without BLAS."""
    plan = get_plan("paper-staged").with_budget_scale(0.05)
    a = run_plan(plan, "random", seed=4, closing_cap_s=None)
    b = run_plan(plan, "random", seed=4, workers=2, closing_cap_s=None, checkpoint=tmp_path)
    _same_runs(a, b)
    assert sorted(p.stem for p in (tmp_path / "stages").iterdir()) == sorted(ATT + POS)
    seen = []
    c = run_plan(plan, "random", seed=4, workers=2, closing_cap_s=None, checkpoint=tmp_path,
                 on_stage=lambda r, resumed: seen.append(resumed))  # fmt: skip
    assert seen == [True] * 6 and c.stages == b.stages
    for name in POS:  # the hand-off also holds across processes
        full = np.asarray(_stage(b, name).full_gains)
        for att in ATT:
            np.testing.assert_array_equal(full[loop_slice(att)], _stage(b, att).best_gains)


def test_first_gp_bo_stage_of_a_process_is_reproducible():
    """Two identical GP-BO stages in a fresh interpreter (no BLAS thread variables) agree bit for bit."""
    script = textwrap.dedent(
        """
        from tuners import get_plan, run_stage
        st = get_plan("paper-staged").with_budget_scale(0.05).stage("roll")
        a, b = (run_stage(st, "gp-bo", seed=0) for _ in range(2))
        print([e.gains for e in a.evaluations] == [e.gains for e in b.evaluations])
        """
    )
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "True"


def test_custom_inheritance_keeps_the_other_base_gains():
    """A stage inherits only the loops its dependencies tuned; its other base gains stay."""
    base = tuple(float(v) for v in MANUAL_GAINS)
    plan = Plan(
        "custom",
        (
            Stage(name="r", env_id="UUVStep-roll", env_kwargs=SHORT_STEP, max_evaluations=6),
            Stage(name="y", env_id="UUVStep-yaw", env_kwargs=SHORT_STEP, max_evaluations=6, base_gains=base),
            Stage(name="d", env_id="UUVStep-z", env_kwargs=SHORT_STEP, max_evaluations=6, base_gains=base, inherit=("r",)),
        ),
    )
    res = run_plan(plan, "random", seed=1, closing_cap_s=None)
    r, y, d = res.stages
    full = np.asarray(d.full_gains)
    np.testing.assert_array_equal(full[loop_slice("roll")], r.best_gains)  # inherited
    np.testing.assert_array_equal(full[loop_slice("z")], d.best_gains)  # tuned
    for loop in ("x", "y", "pitch", "yaw"):  # not inherited: the stage's own base
        np.testing.assert_array_equal(full[loop_slice(loop)], MANUAL_GAINS[loop_slice(loop)])
    # final gains: first stage's base (zeros) except the loops the stages tuned
    final = np.asarray(res.final_gains)
    np.testing.assert_array_equal(final, assemble_gains(plan, {s.stage: s for s in res.stages}))
    for loop, s in (("roll", r), ("yaw", y), ("z", d)):
        np.testing.assert_array_equal(final[loop_slice(loop)], s.best_gains)
    for loop in ("x", "y", "pitch"):
        np.testing.assert_array_equal(final[loop_slice(loop)], 0.0)
    assert res.closing == ()


def test_later_stages_overwrite_earlier_loops_in_the_final_gains():
    plan = Plan(
        "twice",
        (
            Stage(name="a", env_id="UUVStep-roll", env_kwargs=SHORT_STEP, max_evaluations=5),
            Stage(name="b", env_id="UUVStep-roll", env_kwargs=SHORT_STEP, max_evaluations=5, inherit=("a",)),
        ),
    )
    res = run_plan(plan, "random", seed=0, closing_cap_s=None)
    np.testing.assert_array_equal(np.asarray(res.final_gains)[loop_slice("roll")], res.stages[1].best_gains)


def test_run_plan_accepts_names_and_scaled_plans():
    res = run_plan(
        get_plan("paper-simultaneous").with_budget_scale(0.005, minimum=6), "cmaes", seed=3, closing_cap_s=None
    )
    (s,) = res.stages
    assert s.env_id == "UUVSquare" and s.n_evaluations == 6 and len(s.best_gains) == 18
    assert res.final_gains == s.full_gains == s.best_gains


@pytest.mark.parametrize(
    "kwargs, exc, pattern",
    [
        ({"optimizer": "gpbo"}, ValueError, "Did you mean 'gp-bo'"),
        ({"workers": 0}, ValueError, "'workers'"),
        ({"workers": 1.5}, ValueError, "'workers'"),
        ({"closing_cap_s": 0.0}, ValueError, "'closing_cap_s'"),
        ({"closing_cap_s": math.nan}, ValueError, "'closing_cap_s'"),
        ({"plan": "paper"}, ValueError, "'plan'"),
        ({"plan": 3}, TypeError, "'plan'"),
    ],
)
def test_run_plan_refuses_bad_arguments(kwargs, exc, pattern):
    args = {"plan": "paper-staged", "optimizer": "random", **kwargs}
    with pytest.raises(exc, match=pattern):
        run_plan(args.pop("plan"), args.pop("optimizer"), **args)


# --------------------------------------------------------------------------- checkpoints


def _two_stage_plan(budget=6):
    return Plan(
        "ckpt",
        (
            Stage(name="a", env_id="UUVStep-roll", env_kwargs=SHORT_STEP, max_evaluations=budget),
            Stage(name="b", env_id="UUVStep-x", env_kwargs=SHORT_STEP, max_evaluations=budget, inherit=("a",)),
        ),
    )


def test_checkpoint_stores_each_stage_and_a_second_call_loads_them(tmp_path):
    seen = []
    first = run_plan(_two_stage_plan(), "cmaes", seed=2, closing_cap_s=None, checkpoint=tmp_path,
                     on_stage=lambda r, resumed: seen.append((r.stage, resumed)))  # fmt: skip
    assert seen == [("a", False), ("b", False)]
    assert sorted(p.name for p in (tmp_path / "stages").iterdir()) == ["a.json", "b.json"]
    seen.clear()
    again = run_plan(_two_stage_plan(), "cmaes", seed=2, closing_cap_s=None, checkpoint=tmp_path,
                     on_stage=lambda r, resumed: seen.append((r.stage, resumed)))  # fmt: skip
    assert seen == [("a", True), ("b", True)]
    assert again.stages == first.stages and again.final_gains == first.final_gains


@pytest.mark.parametrize(
    "change",
    [
        {"seed": 3},
        {"options": {"population_size": 5}},
        {"plan": _two_stage_plan(budget=7)},
    ],
)
def test_a_stored_stage_made_otherwise_is_rerun(tmp_path, change):
    run_plan(_two_stage_plan(), "cmaes", seed=2, closing_cap_s=None, checkpoint=tmp_path)
    kw = {"seed": 2, "options": None, "plan": _two_stage_plan(), **change}
    seen = []
    res = run_plan(kw.pop("plan"), "cmaes", closing_cap_s=None, checkpoint=tmp_path,
                   on_stage=lambda r, resumed: seen.append(resumed), **kw)  # fmt: skip
    assert seen == [False, False]
    plain = run_plan(_two_stage_plan(budget=7) if "plan" in change else _two_stage_plan(), "cmaes", closing_cap_s=None,
                     **{k: v for k, v in {"seed": 2, "options": None, **change}.items() if k != "plan"})  # fmt: skip
    assert [(e.gains, e.cost) for e in res.stages[1].evaluations] == [(e.gains, e.cost) for e in plain.stages[1].evaluations]


def test_a_damaged_stage_file_is_rerun_and_the_result_unchanged(tmp_path):
    first = run_plan(_two_stage_plan(), "random", seed=1, closing_cap_s=None, checkpoint=tmp_path)
    (tmp_path / "stages" / "b.json").write_text('{"fingerprint": ')  # truncated
    seen = []
    again = run_plan(_two_stage_plan(), "random", seed=1, closing_cap_s=None, checkpoint=tmp_path,
                     on_stage=lambda r, resumed: seen.append(resumed))  # fmt: skip
    assert seen == [True, False]
    assert [e.gains for e in again.stages[1].evaluations] == [e.gains for e in first.stages[1].evaluations]


def test_run_plan_checks_options_and_environments_before_any_stage(tmp_path):
    bad_env = Plan("p", (Stage(name="a", env_id="UUVStep-roll", env_kwargs={"dt": -1.0}, max_evaluations=3),))
    with pytest.raises(ValueError, match="Stage 'a' of plan 'p'"):
        run_plan(bad_env, "random", checkpoint=tmp_path)
    with pytest.raises(ValueError, match="population_size"):
        run_plan(_two_stage_plan(), "cmaes", options={"population_size": 1}, checkpoint=tmp_path)
    assert list(tmp_path.iterdir()) == []
