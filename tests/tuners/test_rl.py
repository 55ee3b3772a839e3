"""The RL backend (stable-baselines3 in a background thread) on small budgets."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import tuners  # noqa: E402
from tests.tuners.conftest import SHORT_SQUARE, quadratic, sb3_threads, short_step, synthetic_context  # noqa: E402
from tuners import Stage, run_stage  # noqa: E402

EASY_ROLL_THRESHOLD = 9.0  # see test_contract.py


@pytest.fixture(autouse=True)
def no_leaked_threads():
    assert sb3_threads() == []
    yield
    assert sb3_threads() == []  # every run shut its learner thread down


def _inside_box(r, st):
    g = np.array([e.gains for e in r.evaluations])
    box = st.search_box
    return bool(np.all(g >= box[:, 0]) and np.all(g <= box[:, 1]))


@pytest.mark.parametrize("algorithm", ["td3", "ppo"])
def test_rl_meets_the_budget_exactly(algorithm):
    st = short_step("roll", max_evaluations=30, cost_threshold=1e-9)
    r = run_stage(st, "rl", seed=0, options={"algorithm": algorithm})
    assert r.n_evaluations == 30 and r.stop_reason == "budget"
    assert _inside_box(r, st)
    assert r.best_cost == min(e.cost for e in r.evaluations)
    assert len({e.gains for e in r.evaluations}) > 20  # it explores


@pytest.mark.parametrize("algorithm", ["sac", "ddpg"])
def test_other_algorithms_run(algorithm):
    st = short_step("pitch", max_evaluations=14)
    r = run_stage(st, "rl", seed=1, options={"algorithm": algorithm})
    assert r.n_evaluations == 14 and _inside_box(r, st)


@pytest.mark.parametrize("algorithm", ["td3", "ppo"])
def test_threshold_stop_shuts_the_learner_down(algorithm):
    st = short_step("roll", max_evaluations=30, cost_threshold=EASY_ROLL_THRESHOLD)
    r = run_stage(st, "rl", seed=0, options={"algorithm": algorithm})
    assert r.stop_reason == "threshold" and r.n_evaluations < 30
    assert r.evaluations[-1].cost < EASY_ROLL_THRESHOLD
    assert all(e.cost >= EASY_ROLL_THRESHOLD for e in r.evaluations[:-1])
    # the autouse fixture checks that no "sb3-learn" thread is left


def test_rl_on_the_square_uses_all_18_gains():
    st = Stage(name="sq", env_id="UUVSquare", env_kwargs=SHORT_SQUARE, max_evaluations=12)
    r = run_stage(st, "rl", seed=0, options={"algorithm": "td3"})
    assert r.n_evaluations == 12 and len(r.best_gains) == 18 and _inside_box(r, st)


def test_close_is_safe_before_any_ask_and_twice():
    opt = tuners.make_optimizer("rl", context=synthetic_context(3, 10), seed=0)
    opt.close()
    opt.close()
    opt = tuners.make_optimizer("rl", context=synthetic_context(3, 10), seed=0)
    u = opt.ask(5)
    assert u.shape == (1, 3)
    c = quadratic(u)
    opt.tell(u, c, np.log(c))
    opt.ask(1)  # asked but never told: close must still stop the thread
    opt.close()
    assert not opt._thread.is_alive()
    opt.close()


@pytest.mark.parametrize(
    "options, pattern",
    [({"algorithm": "a2c"}, "'algorithm'"), ({"algorithm": "TD3"}, "Did you mean 'td3'"), ({"reward": "cost"}, "'reward'")],
)
def test_bad_rl_options_are_refused_by_name(options, pattern):
    with pytest.raises(ValueError, match=pattern):
        tuners.make_optimizer("rl", context=synthetic_context(), seed=0, **options)


def test_algorithm_options_reach_the_sb3_constructor():
    opt = tuners.make_optimizer(
        "rl", context=synthetic_context(3, 20), seed=0, algorithm="sac", algorithm_options={"learning_rate": 0.01, "tau": 0.5}
    )
    try:
        assert opt.model.learning_rate == 0.01 and opt.model.tau == 0.5 and opt.model.gamma == 0.0
    finally:
        opt.close()
    with pytest.raises(ValueError, match=r"'policy'"):  # set by the backend itself
        tuners.make_optimizer("rl", context=synthetic_context(), seed=0, algorithm_options={"policy": "CnnPolicy"})
