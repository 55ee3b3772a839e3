"""The ``optuna:<Sampler>`` family: every member through the ask/tell contract, on a problem with a known optimum.

The problem: a shifted sphere f(u) = |u - c|^2 on the unit cube [0, 1]^3 with c = (0.3, 0.6, 0.45)
(minimum 0 at c). The reference is random search at the same budget, estimated here with numpy
from 20,000 independent runs (not through any backend), so a sampler that does no better than
random fails.
"""

from __future__ import annotations

import numpy as np
import pytest

import tuners
from tests.tuners.conftest import drive, short_step, synthetic_context, within
from tuners.backends.optuna_sampler import EXCLUDED, MEMBERS
from tuners.optimizer import check_options

CENTRE = np.array([0.3, 0.6, 0.45])

#: Options that keep each member quick here (GPSampler costs about 0.3 s per trial on this machine).
QUICK = {
    "GPSampler": {"sampler_options": {"n_startup_trials": 4}},
    "NSGAIISampler": {"sampler_options": {"population_size": 8}},
    "NSGAIIISampler": {"sampler_options": {"population_size": 8}},
}

#: Members that learn from the values (the others are space-filling designs).
MODEL_BASED = ("TPESampler", "GPSampler", "CmaEsSampler", "NSGAIISampler", "NSGAIIISampler")


def sphere(u: np.ndarray) -> np.ndarray:
    u = np.atleast_2d(np.asarray(u, dtype=float))
    return ((u - CENTRE) ** 2).sum(axis=1)


def random_search_mean_best(budget: int, runs: int = 20_000) -> float:
    """E[min of ``budget`` uniform points] of the sphere, by independent Monte Carlo."""
    u = np.random.default_rng(12345).random((runs, budget, 3))
    return float(((u - CENTRE) ** 2).sum(axis=2).min(axis=1).mean())


def _drive(member: str, seed: int, budget: int, **options):
    return drive(f"optuna:{member}", seed, budget, cost_fn=sphere, **{**QUICK.get(member, {}), **options})


@pytest.fixture(params=MEMBERS)
def member(request) -> str:
    return request.param


def test_every_member_asks_unit_cube_points_one_at_a_time_by_default(member):
    def check(u, n):
        assert u.shape == (1, 3) and np.all(np.isfinite(u)) and u.min() >= 0 and u.max() <= 1

    x, opt = within(60, _drive, member, 0, 8, check=check)
    assert x.shape == (8, 3) and len(np.unique(x, axis=0)) == 8
    assert len(opt.study.trials) == 8 and opt.study.best_value == pytest.approx(np.log(sphere(x).min()))


def test_every_member_is_seeded(member):
    a, _ = within(60, _drive, member, 3, 6)
    b, _ = within(60, _drive, member, 3, 6)
    c, _ = within(60, _drive, member, 4, 6)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-3


def test_every_member_batches_up_to_batch_size(member):
    name = f"optuna:{member}"
    opt = tuners.make_optimizer(name, context=synthetic_context(3, 20), seed=0, batch_size=3, **QUICK.get(member, {}))
    try:
        for n, k in [(5, 3), (2, 2), (1, 1)]:
            u = within(60, opt.ask, n)
            assert u.shape == (k, 3)
            opt.tell(u, sphere(u), np.log(sphere(u)))
        pending = opt.ask(3)
        opt.tell(pending[:1], sphere(pending[:1]), np.log(sphere(pending[:1])))  # the rest cut off
    finally:
        opt.close()
    from optuna.trial import TrialState

    states = [t.state for t in opt.study.trials]
    assert states.count(TrialState.COMPLETE) == 7 and states.count(TrialState.FAIL) == 2


def test_every_member_meets_a_stage_budget_and_its_threshold_stop(member):
    st = short_step("roll", max_evaluations=8, cost_threshold=1e-9)
    r = within(120, tuners.run_stage, st, f"optuna:{member}", seed=0, options=QUICK.get(member))
    assert r.n_evaluations == 8 and r.stop_reason == "budget" and r.optimizer == f"optuna:{member}"
    # 9.0 is near the median IAE of random roll gains on a 5 s step (see test_contract.py)
    st = short_step("roll", max_evaluations=40, cost_threshold=9.0)
    r = within(120, tuners.run_stage, st, f"optuna:{member}", seed=0, options=QUICK.get(member))
    costs = [e.cost for e in r.evaluations]
    assert r.stop_reason == "threshold" and costs[-1] < 9.0 and all(c >= 9.0 for c in costs[:-1])


GA = {"sampler_options": {"population_size": 16}}


@pytest.mark.parametrize(
    "member, budget, seeds, options",
    [
        # measured mean best / random search's at these settings (PYTHONPATH=. python on this
        # file's _drive, seeds as here): TPE 0.11, CmaEs 0.11, NSGA-II 0.21, NSGA-III 0.20, GP 0.07
        ("TPESampler", 60, 5, {}),
        ("CmaEsSampler", 60, 5, {}),
        ("NSGAIISampler", 160, 8, GA),
        ("NSGAIIISampler", 160, 8, GA),
        ("GPSampler", 16, 3, {}),
    ],
)
@pytest.mark.slow
def test_model_based_members_beat_random_search_at_an_equal_budget(member, budget, seeds, options):
    """The mean best over the seeds is under half of random search's at the same budget."""
    assert member in MODEL_BASED
    bests = [sphere(within(120, _drive, member, s, budget, **options)[0]).min() for s in range(seeds)]
    reference = random_search_mean_best(budget)
    assert np.mean(bests) < 0.5 * reference, (bests, reference)


@pytest.mark.parametrize("member", ["RandomSampler", "QMCSampler"])
def test_space_filling_members_match_random_search(member):
    """Random and (scrambled) QMC points do as well as random search, no better than chance allows."""
    budget = 60
    bests = [sphere(within(60, _drive, member, s, budget)[0]).min() for s in range(8)]
    ratio = np.mean(bests) / random_search_mean_best(budget)
    assert 0.5 < ratio < 1.6, (bests, ratio)


@pytest.mark.upstream
def test_members_are_the_continuous_samplers_of_optuna():
    """Every public sampler class of optuna.samplers is either offered or excluded with a reason."""
    import inspect

    import optuna

    classes = {n for n in optuna.samplers.__all__ if inspect.isclass(getattr(optuna.samplers, n))}
    assert classes == set(MEMBERS) | set(EXCLUDED)
    assert not set(MEMBERS) & set(EXCLUDED)


def test_tpe_is_the_short_name_of_optuna_tpesampler():
    a, _ = drive("tpe", 2, 15)
    b, _ = drive("optuna:TPESampler", 2, 15)
    np.testing.assert_array_equal(a, b)


def test_sampler_options_reach_the_sampler():
    opt = tuners.make_optimizer(
        "optuna:CmaEsSampler", context=synthetic_context(), seed=0, sampler_options={"popsize": 5, "use_separable_cma": True}
    )
    assert opt.study.sampler._popsize == 5
    opt.close()
    qmc = tuners.make_optimizer(
        "optuna:QMCSampler", context=synthetic_context(), seed=0, sampler_options={"qmc_type": "halton"}
    )
    assert qmc.study.sampler._qmc_type == "halton" and qmc.study.sampler._scramble  # our default: scrambled
    with pytest.raises(ValueError, match="refused by QMCSampler"):
        check_options("optuna:QMCSampler", {"sampler_options": {"qmc_type": "latin"}})


def _other(u):
    return 1.0 + ((np.atleast_2d(u) - 0.8) ** 2).sum(axis=1)


@pytest.mark.parametrize(
    "member, budget, options, learns",
    [
        ("TPESampler", 12, {}, True),  # 10 start-up trials, then the model
        ("GPSampler", 5, QUICK["GPSampler"], True),  # 4 start-up trials, then one GP proposal
        ("CmaEsSampler", 12, {}, True),  # 1 start-up trial and a generation of 7
        ("NSGAIISampler", 10, {"sampler_options": {"population_size": 4}}, True),
        ("NSGAIIISampler", 10, {"sampler_options": {"population_size": 4}}, True),
        ("QMCSampler", 10, {}, False),
        ("RandomSampler", 10, {}, False),
    ],
)
def test_members_learn_from_log_cost_only(member, budget, options, learns):
    """The asked points depend on ``log_cost`` (made to disagree with ``cost``) and never on ``cost``."""
    log_sphere = lambda u: np.log(sphere(u))  # noqa: E731
    name = f"optuna:{member}"
    base, _ = within(60, drive, name, 0, budget, cost_fn=sphere, log_fn=log_sphere, **options)
    new_cost, _ = within(60, drive, name, 0, budget, cost_fn=_other, log_fn=log_sphere, **options)
    new_log, _ = within(60, drive, name, 0, budget, cost_fn=sphere, log_fn=lambda u: np.log(_other(u)), **options)
    assert np.array_equal(base, new_cost)
    assert np.array_equal(base, new_log) != learns
