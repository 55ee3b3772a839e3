"""The shared loop: bad input, crashed episodes, initial points, the stop reasons, user backends."""

from __future__ import annotations

import math

import numpy as np
import pytest

import tuners
from tests.tuners.conftest import SHORT_SQUARE, SHORT_STEP, short_step
from tuners import SearchSpace, Stage, StageContext, run_stage, stage_seed
from tuners.optimizer import _REGISTRY
from uuv_envs import PlantConfig, StepTask, simulate
from uuv_envs.kernel.packing import crash_penalty

# --------------------------------------------------------------------------- bad input


def test_unknown_optimizer_suggests_the_closest():
    with pytest.raises(ValueError, match=r"'optimizer'.*'cma-es'.*Did you mean 'cmaes'\?"):
        run_stage(short_step(), "cma-es")


@pytest.mark.parametrize("seed", [-1, 1.5, True, "0", None])
def test_bad_seed_is_refused(seed):
    with pytest.raises(ValueError, match="'seed'"):
        run_stage(short_step(), "random", seed=seed)


def test_numpy_integer_seed_is_accepted():
    a = run_stage(short_step(max_evaluations=3), "random", seed=np.int64(3))
    b = run_stage(short_step(max_evaluations=3), "random", seed=3)
    assert a.evaluations[0].gains == b.evaluations[0].gains and a.seed == 3


def test_bad_backend_option_is_reported():
    with pytest.raises(ValueError, match="'transform'"):
        run_stage(short_step(), "gp-bo", options={"transform": "cube-root"})
    with pytest.raises(ValueError, match="'population'.*Did you mean 'population_size'"):
        run_stage(short_step(), "cmaes", options={"population": 4})


# --------------------------------------------------------------------------- seeds


def test_stage_seeds_are_independent_of_the_other_stages():
    assert stage_seed(0, "roll") == stage_seed(0, "roll")
    seeds = {stage_seed(s, n) for s in range(3) for n in ("roll", "pitch", "yaw", "x", "y", "z")}
    assert len(seeds) == 18
    assert all(0 <= s < 2**32 for s in seeds)
    # a stage's evaluations do not depend on the plan around it
    alone = run_stage(short_step("pitch", max_evaluations=4), "random", seed=2)
    plan = tuners.run_plan(
        tuners.Plan("two", (short_step("roll", max_evaluations=3), short_step("pitch", max_evaluations=4))),
        "random",
        seed=2,
        closing_cap_s=None,
    )
    assert plan.stages[1].evaluations[0].gains == alone.evaluations[0].gains


# --------------------------------------------------------------------------- crashes

# A plant whose runaway speed limit is 3 (m/s, rad/s) instead of 100: aggressive x gains crash it,
# gentle ones do not (the set-up of tests/uuv_envs/test_properties.py). About half of the random
# gains of this box crash.
CRASH_PLANT = PlantConfig(runaway_speed=3.0)
CRASH_BOX = ((150.0, 600.0), (0.0, 10.0), (75.0, 150.0))


def _crash_stage(budget=20, **kw):
    return Stage(
        name="x",
        env_id="UUVStep-x",
        env_kwargs={**SHORT_STEP, "plant": CRASH_PLANT},
        box=CRASH_BOX,
        max_evaluations=budget,
        **kw,
    )


@pytest.mark.parametrize("name", ["gp-bo", "cmaes", "tpe", "random"])
def test_crashed_evaluations_get_the_finite_penalty_and_the_run_goes_on(name):
    r = run_stage(_crash_stage(20), name, seed=0)
    penalty, log_penalty = crash_penalty(StepTask(dof="x", duration_s=5.0), CRASH_PLANT)
    assert math.isfinite(penalty) and penalty > 1000
    crashed = [e for e in r.evaluations if e.crashed]
    fine = [e for e in r.evaluations if not e.crashed]
    assert r.n_evaluations == 20 and r.stop_reason == "budget"
    assert len(crashed) >= 2 and len(fine) >= 1  # both outcomes occur
    for e in crashed:
        assert (e.cost, e.log_cost) == (penalty, log_penalty) and not e.completed
    for e in r.evaluations:
        assert math.isfinite(e.cost) and math.isfinite(e.log_cost)
    assert all(e.cost < penalty for e in fine)
    assert not r.evaluations[r.best_index].crashed  # the best is never a crash
    assert math.isfinite(r.best_cost)


@pytest.mark.parametrize(
    "name",
    [
        "tpe",
        "cmaes",
        "gp-bo",
    ],
)
@pytest.mark.slow
def test_model_based_backends_learn_to_avoid_the_crash_region(name):
    """Measured, seeds 0-3, 40 evaluations: crashes in the first 10 vs the last 10 of each run."""
    first = last = 0
    for seed in range(4):
        c = [e.crashed for e in run_stage(_crash_stage(40), name, seed=seed).evaluations]
        first += sum(c[:10])
        last += sum(c[-10:])
    assert first >= 10  # random-like start: about half crash
    assert last <= 6 and last < first / 2, (first, last)


def test_square_stage_crashes_are_finite_too():
    # the square's crash penalty is exp(cap + log(2 sum w b)): finite for a 10 s cap
    st = Stage(
        name="sq",
        env_id="UUVSquare",
        env_kwargs={**SHORT_SQUARE, "plant": PlantConfig(runaway_speed=0.3)},
        max_evaluations=12,
    )
    r = run_stage(st, "random", seed=0)
    assert any(e.crashed for e in r.evaluations)
    assert all(math.isfinite(e.cost) and math.isfinite(e.log_cost) for e in r.evaluations)
    assert all(e.log_cost == pytest.approx(math.log(e.cost)) for e in r.evaluations)


# --------------------------------------------------------------------------- initial points


@pytest.mark.parametrize("name", ["gp-bo", "tpe", "cmaes", "random"])
def test_initial_points_are_evaluated_first_and_counted(name):
    pts = ((1.0, 0.5, 2.0), (4.0, 4.0, 4.0), (0.1, 0.0, 0.3), (2.5, 2.5, 2.5))
    st = short_step("roll", max_evaluations=9, initial_points=pts)
    r = run_stage(st, name, seed=0)
    assert r.n_evaluations == 9
    for p, e in zip(pts, r.evaluations[:4]):
        np.testing.assert_allclose(e.gains, p, rtol=1e-12, atol=1e-15)
    # and evaluated as the gains they are
    ctx = StageContext.build(st)
    full = np.zeros(18)
    full[st.slots] = pts[1]
    ep = simulate(full, StepTask(dof="roll", duration_s=5.0))
    assert r.evaluations[1].cost == pytest.approx(ep.cost, rel=1e-9)
    assert ctx.dim == 3 and ctx.budget == 9
    # the optimiser's own points follow and differ from the initial ones
    assert all(e.gains not in pts for e in r.evaluations[4:])


def test_initial_points_beyond_the_budget_are_refused_before_any_run():
    pts = tuple((float(i), 1.0, 1.0) for i in range(5))
    with pytest.raises(ValueError, match=r"holds 5 points, more than its budget 'max_evaluations' = 3"):
        short_step("roll", max_evaluations=3, initial_points=pts)


def test_an_initial_point_below_the_threshold_stops_the_stage():
    good = (0.5, 0.5, 0.5)
    ep = simulate(np.r_[np.zeros(9), good, np.zeros(6)], StepTask(dof="roll", duration_s=5.0))
    bad = (0.0, 0.0, 0.0)
    st = short_step("roll", max_evaluations=10, initial_points=(bad, good, bad), cost_threshold=ep.cost * 1.0001)
    r = run_stage(st, "tpe", seed=0)
    assert r.stop_reason == "threshold" and r.n_evaluations == 2
    assert r.best_index == 1 and r.best_cost == pytest.approx(ep.cost, rel=1e-9)


def test_initial_points_outside_the_box_are_evaluated_as_given():
    pts = ((6.0, 7.0, 8.0),)  # the roll box is [0, 5]^3
    r = run_stage(short_step("roll", max_evaluations=5, initial_points=pts), "gp-bo", seed=0)
    np.testing.assert_allclose(r.evaluations[0].gains, pts[0])
    box = np.array(short_step().search_box)
    for e in r.evaluations[1:]:
        assert np.all(np.asarray(e.gains) >= box[:, 0]) and np.all(np.asarray(e.gains) <= box[:, 1])


# --------------------------------------------------------------------------- user backends and the stop reasons


class _Scripted:
    """A user backend that answers each ask with the next scripted array."""

    def __init__(self, *, context, seed, script):
        self.script = list(script)
        self.told = []
        self.observed = []
        self.closed = False
        _Scripted.last = self

    def ask(self, n):
        return self.script.pop(0) if self.script else np.zeros((0, 3))

    def tell(self, x, cost, log_cost):
        self.told.append((np.array(x), np.array(cost), np.array(log_cost)))

    def observe(self, x, cost, log_cost):
        self.observed.append((np.array(x), np.array(cost), np.array(log_cost)))

    def close(self):
        self.closed = True


@pytest.fixture
def scripted(register_backend):
    return register_backend("test-scripted-backend", _Scripted)


def test_register_optimizer_refuses_duplicates(scripted):
    with pytest.raises(ValueError, match="already registered"):
        tuners.register_optimizer(scripted, _Scripted)
    tuners.register_optimizer(scripted, _Scripted, overwrite=True)
    with pytest.raises(ValueError, match="'name'"):
        tuners.register_optimizer("", _Scripted)
    assert scripted in tuners.optimizer_names()


def test_an_exhausted_backend_stops_the_stage(scripted):
    script = [np.full((1, 3), 0.5), np.full((2, 3), 0.25)]
    r = run_stage(short_step(max_evaluations=10), scripted, options={"script": script})
    assert r.stop_reason == "optimizer" and r.n_evaluations == 3
    assert _Scripted.last.closed
    assert [len(t[0]) for t in _Scripted.last.told] == [1, 2]


def test_more_points_than_asked_are_cut_to_the_budget(scripted):
    script = [np.random.default_rng(0).random((10, 3))] * 3
    r = run_stage(short_step(max_evaluations=7), scripted, options={"script": script})
    assert r.n_evaluations == 7 and r.stop_reason == "budget"
    assert sum(len(t[0]) for t in _Scripted.last.told) == 7


def test_points_are_told_with_their_costs_in_order(scripted):
    u = np.random.default_rng(1).random((4, 3))
    r = run_stage(short_step(max_evaluations=4), scripted, options={"script": [u]})
    x, cost, log_cost = _Scripted.last.told[0]
    np.testing.assert_array_equal(x, u)
    np.testing.assert_array_equal(cost, [e.cost for e in r.evaluations])
    np.testing.assert_allclose(log_cost, np.log(cost))
    np.testing.assert_allclose([e.gains for e in r.evaluations], 5.0 * u)  # box [0, 5]^3


@pytest.mark.parametrize(
    "bad, pattern",
    [
        (np.full((1, 3), 1.5), "outside the unit cube"),
        (np.full((1, 3), -0.1), "outside the unit cube"),
        (np.full((1, 3), np.nan), "outside the unit cube"),
        (np.full((1, 2), 0.5), r"shape \(1, 2\)"),
        (np.full(3, 0.5), r"shape \(3,\)"),
    ],
)
def test_contract_violations_are_reported_and_the_backend_closed(scripted, bad, pattern):
    with pytest.raises(RuntimeError, match=f"'{scripted}'.*{pattern}"):
        run_stage(short_step(max_evaluations=4), scripted, options={"script": [bad]})
    assert _Scripted.last.closed


def test_the_threshold_cut_tells_only_the_evaluated_points(scripted):
    """A batch is cut at its first point below the threshold: the rest is neither recorded nor told."""
    pts = np.array([[0.0, 0.0, 0.0], [0.1, 0.1, 0.1], [0.0, 0.0, 0.0], [0.1, 0.1, 0.1]])
    costs = [simulate(np.r_[np.zeros(9), 5 * p, np.zeros(6)], StepTask(dof="roll", duration_s=5.0)).cost for p in pts]
    assert costs[1] < costs[0]
    st = short_step(max_evaluations=10, cost_threshold=(costs[0] + costs[1]) / 2)
    r = run_stage(st, scripted, options={"script": [pts]})
    assert r.n_evaluations == 2 and r.stop_reason == "threshold"
    assert len(_Scripted.last.told[0][0]) == 2


def test_initial_points_are_observed_not_told(scripted):
    pts = ((1.0, 0.5, 2.0), (4.0, 4.0, 4.0))
    r = run_stage(short_step(max_evaluations=4, initial_points=pts), scripted, options={"script": [np.full((2, 3), 0.5)]})
    (x, cost, _), = _Scripted.last.observed
    np.testing.assert_allclose(x, np.asarray(pts) / 5.0)  # the unit cube of the box [0, 5]^3
    np.testing.assert_array_equal(cost, [e.cost for e in r.evaluations[:2]])
    assert [len(t[0]) for t in _Scripted.last.told] == [2]


class _NoObserve:
    def __init__(self, *, context, seed):
        self.closed = False
        _NoObserve.last = self

    def ask(self, n):
        return np.full((1, 3), 0.5)

    def tell(self, x, cost, log_cost):
        pass

    def close(self):
        self.closed = True


def test_a_backend_without_observe_is_refused_with_a_type_error():
    name = "test-no-observe-backend"
    tuners.register_optimizer(name, _NoObserve)
    try:
        with pytest.raises(TypeError, match=r"'test-no-observe-backend'.*_NoObserve.*no observe method.*initial points"):
            run_stage(short_step(max_evaluations=3), name)
        assert _NoObserve.last.closed
    finally:
        _REGISTRY.pop(name, None)


def test_the_loop_costs_points_through_the_environment():
    st = Stage(name="sq", env_id="UUVSquare", env_kwargs=SHORT_SQUARE, loops=("z", "yaw"), max_evaluations=3)
    ctx = StageContext.build(st, inherited={"x": np.array([1.0, 0.1, 2.0])})
    x = np.random.default_rng(0).random((3, 6)) * 4.0
    a = ctx.evaluate(x)
    full = np.tile(ctx.base_gains, (3, 1))
    full[:, st.slots] = x
    b = tuners.loop.StageContext.build(st, inherited={"x": np.array([1.0, 0.1, 2.0])}).env.evaluate_gains(full)
    np.testing.assert_array_equal(a.cost, b.cost)
    np.testing.assert_array_equal(a.log_cost, b.log_cost)
    assert full[0, 0] == 1.0 and full[0, 2] == 2.0  # the inherited x loop is in the context
    with pytest.raises(ValueError, match="'actions'"):
        ctx.evaluate(np.full((2, 5), 1.0))


# --------------------------------------------------------------------------- context, space, progress


def test_stage_context_describes_the_stage():
    base = tuple(float(i) for i in range(18))
    ctx = StageContext.build(short_step("pitch", base_gains=base), inherited={"yaw": np.array([7.0, 8.0, 9.0])})
    assert ctx.dim == 3 and ctx.budget == 20 and not ctx.log_reward
    assert ctx.space.names == ("kp_pitch", "ki_pitch", "kd_pitch")
    np.testing.assert_array_equal(ctx.space.bounds, [[0, 5], [0, 5], [0, 5]])
    expect = np.array(base)
    expect[15:18] = [7, 8, 9]
    np.testing.assert_array_equal(ctx.observation, expect)  # the context gains, inherited loops filled in
    sq = StageContext.build(Stage(name="sq", env_id="UUVSquare", env_kwargs=SHORT_SQUARE, max_evaluations=3))
    assert sq.dim == 18 and sq.log_reward and sq.observation.shape == (18,)


def test_search_space_maps_the_unit_cube_to_the_box():
    sp = SearchSpace(names=("a", "b"), low=(1.0, -2.0), high=(3.0, 2.0))
    u = np.array([[0.0, 0.0], [1.0, 1.0], [0.25, 0.5]])
    np.testing.assert_allclose(sp.to_physical(u), [[1, -2], [3, 2], [1.5, 0]])
    np.testing.assert_allclose(sp.to_unit(sp.to_physical(u)), u)
    assert sp.dim == 2
    for bad in [
        dict(low=(1.0, 2.0), high=(1.0, 3.0)),
        dict(low=(0.0, 0.0), high=(1.0, np.inf)),
        dict(low=(0.0,), high=(1.0, 1.0)),
    ]:
        with pytest.raises(ValueError):
            SearchSpace(names=("a", "b"), **bad)


def test_progress_bar(capsys):
    r = run_stage(short_step("yaw", max_evaluations=3), "random", progress=True)
    assert r.n_evaluations == 3
    err = capsys.readouterr().err
    assert "yaw [random]" in err and "3/3" in err
