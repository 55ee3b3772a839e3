"""The ask/tell contract, checked on every registered backend.

Synthetic part: a quadratic f(u) = sum((u - 0.3)^2) in d = 3, driven through ``ask``/``tell``
directly. Stage part: the same backends through :func:`tuners.run_stage` on a short step stage,
for the exact budget and the exact threshold stop.
"""

from __future__ import annotations

import numpy as np
import pytest

import tuners
from tests.tuners.conftest import (
    BACKENDS,
    FAST_OPTIONS,
    QUAD_MEDIAN,
    drive,
    need_backend,
    quadratic,
    short_step,
    synthetic_context,
)

# --------------------------------------------------------------------------- synthetic contract


def _expected_k(name: str, n: int, done: int, opt) -> int:
    """How many points each backend is documented to return for ask(n)."""
    if name == "random":
        return n
    if name == "cmaes":
        return min(n, opt.population_size - done % opt.population_size)
    return 1  # gp-bo, rl, tpe (batch_size=1)


def test_registry_lists_every_backend():
    assert set(BACKENDS) <= set(tuners.optimizer_names())


def test_ask_returns_points_in_the_unit_cube_with_the_contracted_shape(backend):
    d, budget = 3, 30
    sizes = [1, 3, 10, 2, 100]
    opt = tuners.make_optimizer(backend, context=synthetic_context(d, budget), seed=3, **FAST_OPTIONS.get(backend, {}))
    done, asks, lows, highs = 0, 0, [], []
    try:
        while done < budget:
            n = min(sizes[asks % len(sizes)], budget - done)
            u = np.asarray(opt.ask(n))
            asks += 1
            assert u.ndim == 2 and u.shape[1] == d, u.shape
            assert 1 <= u.shape[0] <= n
            assert u.shape[0] == _expected_k(backend, n, done, opt)
            assert np.all(np.isfinite(u))
            assert u.min() >= 0.0 and u.max() <= 1.0
            lows.append(u.min())
            highs.append(u.max())
            c = quadratic(u)
            opt.tell(u, c, np.log(c))
            done += len(u)
    finally:
        opt.close()
    assert done == budget
    # the points really spread over the cube (not a constant answer)
    assert min(lows) < 0.25 and max(highs) > 0.6


def test_tpe_batches_up_to_batch_size():
    opt = tuners.make_optimizer("tpe", context=synthetic_context(3, 20), seed=0, batch_size=3)
    for n, k in [(5, 3), (2, 2), (1, 1), (3, 3)]:
        u = opt.ask(n)
        assert u.shape == (k, 3)
        c = quadratic(u)
        opt.tell(u, c, np.log(c))
    opt.close()


def test_tpe_records_observed_points_and_fails_unanswered_trials():
    from optuna.trial import TrialState

    opt = tuners.make_optimizer("tpe", context=synthetic_context(3, 20), seed=0, batch_size=3)
    u = np.random.default_rng(0).random((2, 3))
    opt.observe(u, quadratic(u), np.log(quadratic(u)))  # a stage's initial points
    done = opt.study.get_trials(states=(TrialState.COMPLETE,))
    assert len(done) == 2 and done[0].value == pytest.approx(np.log(quadratic(u[:1]))[0])
    v = opt.ask(3)
    opt.tell(v[:1], quadratic(v[:1]), np.log(quadratic(v[:1])))  # the threshold cut the batch after one
    opt.close()
    states = [t.state for t in opt.study.trials]
    assert states.count(TrialState.COMPLETE) == 3 and states.count(TrialState.FAIL) == 2
    assert TrialState.RUNNING not in states


def test_cmaes_partial_asks_complete_one_generation():
    opt = tuners.make_optimizer("cmaes", context=synthetic_context(3, 50), seed=0)
    lam = opt.population_size
    assert lam == 7  # 4 + floor(3 ln 3)
    seen = []
    for n in (3, 100):  # 3 points, then the 4 left in this generation
        u = opt.ask(n)
        seen.append(len(u))
        c = quadratic(u)
        opt.tell(u, c, np.log(c))
    assert seen == [3, lam - 3]
    assert len(opt.ask(100)) == lam  # a whole new generation


@pytest.mark.parametrize("seed", [0, 11])
def test_same_seed_same_points_and_other_seed_other_points(backend, seed):
    budget = 20
    a, _ = drive(backend, seed, budget)
    b, _ = drive(backend, seed, budget)
    c, _ = drive(backend, seed + 1, budget)
    assert a.shape == b.shape == c.shape == (budget, 3)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_improves_clearly_on_the_quadratic(backend, seed):
    """Every backend, even random search and RL, beats a quarter of the median random cost in 60."""
    x, _ = drive(backend, seed, 60)
    best = quadratic(x).min()
    assert best < 0.25 * QUAD_MEDIAN, best


@pytest.mark.parametrize(
    "name, budget",
    [("tpe", 40), ("cmaes", 75)],  # measured over seeds 0-9: < 0.01 by evaluation 24 (tpe) and 65 (cmaes)
)
def test_model_based_backends_reach_1e_2_on_the_quadratic(name, budget):
    for seed in range(4):
        x, _ = drive(name, seed, budget)
        assert quadratic(x).min() < 0.01, (name, seed)


# Which value each backend learns from: the asked sequence must depend on the documented signal
# (``cost`` or ``log_cost``) and on nothing else. The two signals are made to disagree.
def _other(u):
    return 1.0 + quadratic(u, centre=0.8)


@pytest.mark.parametrize(
    "name, options, signal",
    [
        ("gp-bo", {"transform": "none"}, "cost"),
        ("gp-bo", {"transform": "log"}, "log_cost"),
        ("tpe", {}, "log_cost"),
        ("cmaes", {}, "log_cost"),
        ("random", {}, None),
        ("rl", {}, "log_cost"),
        ("rl", {"reward": "env"}, "cost"),  # the step stages' own reward is -cost
    ],
)
def test_backend_learns_from_the_documented_signal(name, options, signal):
    need_backend(name)
    budget = 15
    base, _ = drive(name, 0, budget, cost_fn=quadratic, log_fn=lambda u: np.log(quadratic(u)), **options)
    new_cost, _ = drive(name, 0, budget, cost_fn=_other, log_fn=lambda u: np.log(quadratic(u)), **options)
    new_log, _ = drive(name, 0, budget, cost_fn=quadratic, log_fn=lambda u: np.log(_other(u)), **options)
    same_cost = np.array_equal(base, new_cost)
    same_log = np.array_equal(base, new_log)
    if signal == "cost":
        assert not same_cost and same_log
    elif signal == "log_cost":
        assert same_cost and not same_log
    else:
        assert same_cost and same_log


# --------------------------------------------------------------------------- through run_stage


@pytest.mark.parametrize("budget", [23])
def test_run_stage_meets_the_budget_exactly(backend, budget):
    st = short_step("roll", max_evaluations=budget, cost_threshold=1e-9)
    r = tuners.run_stage(st, backend, seed=0, options=FAST_OPTIONS.get(backend))
    assert r.n_evaluations == budget == r.max_evaluations
    assert r.stop_reason == "budget" and not r.threshold_reached
    assert [e.index for e in r.evaluations] == list(range(budget))
    costs = np.array([e.cost for e in r.evaluations])
    assert np.all(np.isfinite(costs)) and np.all(costs > 0)
    assert r.best_cost == costs.min() and r.best_index == int(np.argmin(costs))
    assert r.best_gains == r.evaluations[r.best_index].gains
    np.testing.assert_array_equal(r.best_so_far(), np.minimum.accumulate(costs))
    np.testing.assert_allclose(r.best_so_far(log=True), np.minimum.accumulate([e.log_cost for e in r.evaluations]))
    g = np.array([e.gains for e in r.evaluations])
    box = st.search_box
    assert np.all(g >= box[:, 0]) and np.all(g <= box[:, 1])
    full = np.asarray(r.full_gains)
    np.testing.assert_array_equal(full[st.slots], r.best_gains)
    np.testing.assert_array_equal(np.delete(full, st.slots), 0.0)
    # timing bookkeeping: per-evaluation shares add up to the stage totals
    assert sum(e.sim_time_s for e in r.evaluations) == pytest.approx(r.sim_time_s, rel=1e-9)
    assert sum(e.opt_time_s for e in r.evaluations) <= r.opt_time_s + 1e-9
    assert 0 < r.sim_time_s + r.opt_time_s <= r.wall_time_s
    assert r.optimizer == backend and r.env_id == "UUVStep-roll" and r.loops == ("roll",)


# 9.0 is near the median IAE of random roll gains on a 5 s step (median 9.4, minimum of 30: 5.3),
# so every backend reaches it within a few evaluations but rarely at the first.
EASY_ROLL_THRESHOLD = 9.0


def test_run_stage_stops_exactly_at_the_threshold(backend):
    budget = 40
    st = short_step("roll", max_evaluations=budget, cost_threshold=EASY_ROLL_THRESHOLD)
    r = tuners.run_stage(st, backend, seed=0, options=FAST_OPTIONS.get(backend))
    costs = np.array([e.cost for e in r.evaluations])
    assert r.stop_reason == "threshold" and r.threshold_reached
    assert 1 <= r.n_evaluations < budget
    assert costs[-1] < EASY_ROLL_THRESHOLD
    assert np.all(costs[:-1] >= EASY_ROLL_THRESHOLD)  # the first one below stops the stage
    assert r.best_index == r.n_evaluations - 1 and r.best_cost == costs[-1]


@pytest.mark.parametrize("name", ["random", "cmaes"])
@pytest.mark.parametrize("budget", [1, 6, 8, 15])
def test_batch_backends_meet_budgets_that_end_mid_batch(name, budget):
    r = tuners.run_stage(short_step("pitch", max_evaluations=budget), name, seed=4)
    assert r.n_evaluations == budget and r.stop_reason == "budget"


def test_stage_runs_are_reproducible(backend):
    st = short_step("yaw", max_evaluations=12)
    a = tuners.run_stage(st, backend, seed=5, options=FAST_OPTIONS.get(backend))
    b = tuners.run_stage(st, backend, seed=5, options=FAST_OPTIONS.get(backend))
    c = tuners.run_stage(st, backend, seed=6, options=FAST_OPTIONS.get(backend))
    assert [(e.gains, e.cost) for e in a.evaluations] == [(e.gains, e.cost) for e in b.evaluations]
    assert [e.gains for e in a.evaluations] != [e.gains for e in c.evaluations]


def test_unknown_backend_is_refused_with_a_suggestion():
    with pytest.raises(ValueError, match=r"'optimizer'.*'gp_bo'.*Did you mean 'gp-bo'\?"):
        tuners.make_optimizer("gp_bo", context=synthetic_context(), seed=0)


@pytest.mark.parametrize("name", BACKENDS)
def test_unknown_backend_option_is_refused_by_name_with_the_valid_ones(name):
    need_backend(name)
    with pytest.raises(ValueError, match=r"'no_such_option' is not an option of .*its options are"):
        tuners.make_optimizer(name, context=synthetic_context(), seed=0, no_such_option=1)


# --------------------------------------------------------------------------- observe: a stage's initial points

#: Backends checked for ``observe`` beyond the fixture's (skipped when their library is missing).
OBSERVERS = (*BACKENDS, "nevergrad:TwoPointsDE", "scipy:Nelder-Mead", "optuna:RandomSampler")


def _build(name, dim=3, budget=20):
    if name.startswith("nevergrad:"):
        pytest.importorskip("nevergrad")
    need_backend(name)
    return tuners.make_optimizer(name, context=synthetic_context(dim, budget), seed=0, **FAST_OPTIONS.get(name, {}))


@pytest.mark.parametrize("name", OBSERVERS)
def test_every_backend_has_observe_and_is_an_optimizer(name):
    opt = _build(name)
    try:
        assert isinstance(opt, tuners.Optimizer)
        assert callable(getattr(opt, "observe", None))
        assert opt.observe.__doc__ or type(opt).observe is type(opt).tell  # says what it does, or it is tell
    finally:
        opt.close()


@pytest.mark.parametrize("name", OBSERVERS)
def test_after_observing_the_optimum_every_backend_runs_on_within_the_contract(name):
    """Synthetic: the optimum observed first (as the loop does with initial points), then ask/tell to the budget."""
    opt = _build(name, budget=12)
    best = np.full((1, 3), 0.3)  # the quadratic's minimum, cost 0
    done = 1
    try:
        opt.observe(best, quadratic(best), np.log(quadratic(best) + 1e-12))
        while done < 12:
            u = np.asarray(opt.ask(12 - done))
            assert u.ndim == 2 and u.shape[1] == 3 and 1 <= len(u) <= 12 - done
            assert u.min() >= 0.0 and u.max() <= 1.0
            c = quadratic(u)
            opt.tell(u, c, np.log(c + 1e-12))
            done += len(u)
    finally:
        opt.close()
    assert done == 12


@pytest.mark.parametrize("name", ["gp-bo", "bo", "tpe", "cmaes", "random", "scipy:Powell", "nevergrad:TwoPointsDE"])
def test_a_stage_starting_at_good_gains_never_ends_worse_than_them(name):
    if name.startswith("nevergrad:"):
        pytest.importorskip("nevergrad")
    good = (1.2, 0.05, 0.6)
    st = short_step("roll", max_evaluations=8, initial_points=(good,))
    r = tuners.run_stage(st, name, seed=0)
    assert r.evaluations[0].gains == good
    assert r.best_cost <= r.evaluations[0].cost and r.n_evaluations == 8


def test_cmaes_starts_its_search_at_the_best_observed_point():
    opt = _build("cmaes", budget=40)
    pts = np.array([[0.5, 0.5, 0.5], [0.9, 0.85, 0.9], [0.1, 0.2, 0.1]])
    c = np.array([3.0, 1.0, 2.0])
    opt.observe(pts, c, np.log(c))
    u = np.vstack([opt.ask(100) for _ in range(1)])
    far = np.vstack([_build("cmaes", budget=40).ask(100)])
    assert np.linalg.norm(u.mean(axis=0) - pts[1]) < np.linalg.norm(far.mean(axis=0) - pts[1])
    assert np.linalg.norm(u.mean(axis=0) - pts[1]) < 0.25
    c2 = quadratic(u)
    opt.tell(u, c2, np.log(c2))
    with pytest.raises(RuntimeError, match="before the first ask"):
        opt.observe(pts, c, np.log(c))


def test_nevergrad_is_told_the_observed_points():
    pytest.importorskip("nevergrad")
    opt = _build("nevergrad:TwoPointsDE")
    pts = np.array([[0.3, 0.3, 0.3], [0.6, 0.1, 0.9]])
    opt.observe(pts, quadratic(pts), np.log(quadratic(pts) + 1e-12))
    assert opt.optimizer.num_tell == 2
    np.testing.assert_allclose(opt.optimizer.provide_recommendation().value, pts[0])


def test_a_scipy_local_run_starts_at_the_best_observed_point():
    pytest.importorskip("greenlet")
    opt = _build("scipy:Nelder-Mead")
    pts = np.array([[0.5, 0.5, 0.5], [0.8, 0.7, 0.6], [0.1, 0.2, 0.1]])
    c = np.array([3.0, 1.0, 2.0])
    try:
        opt.observe(pts, c, np.log(c))
        u = opt.ask(1)[0]
    finally:
        opt.close()
    # Nelder-Mead's first vertex is x0 (already known, so not asked); the next moves one coordinate of
    # x0 by 5 % (scipy's nonzdelt): the point asked is the best observed one with one coordinate stepped
    moved = ~np.isclose(u, pts[1])
    assert moved.sum() == 1
    np.testing.assert_allclose(u[moved], 1.05 * pts[1][moved])
