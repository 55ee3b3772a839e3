"""A huge stage budget: every backend asks a bounded batch, and a stage ends without allocating the budget."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from tuners.backends.random_search import MAX_BATCH, RandomSearch
from tuners.loop import run_stage
from tuners.plans import Stage

HUGE = 1_000_000_000


def test_random_search_asks_at_most_a_bounded_batch():
    opt = RandomSearch(context=SimpleNamespace(dim=18, budget=HUGE), seed=0)
    u = opt.ask(HUGE)  # the loop passes the remaining budget: 1e9 x 18 doubles would be 134 GB
    assert 1 <= len(u) <= MAX_BATCH and u.shape[1] == 18
    assert MAX_BATCH >= 1000  # the paper's largest stage (1000 evaluations) stays one batch


def test_random_search_points_do_not_depend_on_how_they_are_batched():
    one = RandomSearch(context=SimpleNamespace(dim=3), seed=7).ask(3 * MAX_BATCH)
    ref = np.random.default_rng(7).random((len(one), 3))
    assert np.array_equal(one, ref)
    parts = RandomSearch(context=SimpleNamespace(dim=3), seed=7)
    rows = np.concatenate([parts.ask(3 * MAX_BATCH) for _ in range(3)])
    assert np.array_equal(rows, np.random.default_rng(7).random((len(rows), 3)))


@pytest.mark.parametrize("optimizer", ["random", "gp-bo", "bo", "tpe", "cmaes", "nevergrad:OnePlusOne", "scipy:Nelder-Mead"])
def test_a_stage_with_a_huge_budget_stops_on_its_threshold_after_a_few_evaluations(optimizer):
    stage = Stage(name="yaw", env_id="UUVStep-yaw", max_evaluations=HUGE, cost_threshold=1e300, env_kwargs={"duration_s": 2.0})
    result = run_stage(stage, optimizer, seed=0)
    assert result.stop_reason == "threshold"
    assert 1 <= result.n_evaluations <= MAX_BATCH
