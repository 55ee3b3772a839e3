"""Environments with scenarios, robust aggregates and objectives."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from uuv_envs import MANUAL_GAINS, simulate_batch
from uuv_envs.scenarios import ScenarioSet

YAW = np.asarray(MANUAL_GAINS)[15:18]
NOISY = {"name": "all", "n": 6, "seed": 3}  # scenarios 0..5 of 'all' seed 3 include noisy ones


def test_noisy_set_is_noisy():
    assert ScenarioSet.sample("all", 6, 3).has_noise


@pytest.mark.parametrize("env_id", ["UUVStep-yaw", "UUVSquare"])
def test_nominal_scenario_reproduces_the_env_bit_for_bit(env_id):
    a = np.asarray(MANUAL_GAINS) if env_id == "UUVSquare" else YAW
    plain = gym.make(env_id, **({"max_duration_s": 30.0} if env_id == "UUVSquare" else {}))
    robust = gym.make(env_id, scenarios={"name": "nominal", "n": 2, "seed": 0}, aggregate="cvar:0.9",
                      **({"max_duration_s": 30.0} if env_id == "UUVSquare" else {}))
    plain.reset(seed=0)
    robust.reset(seed=0)
    _, r0, *_, i0 = plain.step(a)
    _, r1, *_, i1 = robust.step(a)
    assert r0 == r1
    for key in i0:
        np.testing.assert_array_equal(i0[key], i1[key], err_msg=key)
    assert i1["scenario_cost"].shape == (2,)


def test_info_holds_per_scenario_arrays_and_the_aggregate():
    env = gym.make("UUVStep-yaw", scenarios={"name": "uncertain-10", "n": 5, "seed": 0}, aggregate="worst")
    env.reset(seed=0)
    _, r, *_, info = env.step(YAW)
    for key in ("scenario_cost", "scenario_log_cost", "scenario_completed", "scenario_crashed",
                "scenario_completion_time", "scenario_overshoot", "noise_seeds"):
        assert np.shape(info[key]) == (5,), key
    assert len(info["scenario_names"]) == 5
    assert info["cost"] == info["scenario_cost"].max() == -r
    assert info["aggregate"] == "worst"
    assert info["crashed"] == bool(info["scenario_crashed"].any())
    assert info["completed"] == bool(info["scenario_completed"].all())


def test_mean_and_cvar_aggregates_of_the_env():
    kw = {"scenarios": {"name": "currents", "n": 10, "seed": 1}}
    e_mean = gym.make("UUVStep-yaw", aggregate="mean", **kw)
    e_cvar = gym.make("UUVStep-yaw", aggregate="cvar:0.8", **kw)
    for e in (e_mean, e_cvar):
        e.reset(seed=0)
    im = e_mean.step(YAW)[-1]
    ic = e_cvar.step(YAW)[-1]
    np.testing.assert_array_equal(im["scenario_cost"], ic["scenario_cost"])
    assert im["cost"] == pytest.approx(np.mean(im["scenario_cost"]))
    assert ic["cost"] == pytest.approx(np.mean(np.sort(ic["scenario_cost"])[-2:]))  # worst 20 % of 10


def test_reset_seed_reproduces_noisy_costs():
    env = gym.make("UUVStep-yaw", scenarios=NOISY)
    env.reset(seed=11)
    a = env.step(YAW)[-1]
    b = env.step(YAW)[-1]  # new noise seeds from np_random
    env.reset(seed=11)
    c = env.step(YAW)[-1]
    env.reset(seed=12)
    d = env.step(YAW)[-1]
    np.testing.assert_array_equal(a["scenario_cost"], c["scenario_cost"])
    np.testing.assert_array_equal(a["noise_seeds"], c["noise_seeds"])
    assert not np.array_equal(a["scenario_cost"], b["scenario_cost"])
    assert not np.array_equal(a["scenario_cost"], d["scenario_cost"])
    # two envs built alike and never reset agree too (noise_seed seeds np_random)
    e1, e2 = gym.make("UUVStep-yaw", scenarios=NOISY), gym.make("UUVStep-yaw", scenarios=NOISY)
    assert e1.unwrapped.evaluate_gains(np.tile(e1.unwrapped.gains(YAW), (2, 1))).cost.tolist() == \
        e2.unwrapped.evaluate_gains(np.tile(e2.unwrapped.gains(YAW), (2, 1))).cost.tolist()


def test_evaluate_gains_of_a_nominal_env_is_simulate_batch():
    env = gym.make("UUVStep-x").unwrapped
    rows = np.tile(env.gains(np.asarray(MANUAL_GAINS)[0:3]), (3, 1))
    rows[1, 0] *= 2
    a = env.evaluate_gains(rows)
    b = simulate_batch(rows, env.task, env.plant)
    np.testing.assert_array_equal(a.cost, b.cost)
    np.testing.assert_array_equal(a.log_cost, b.log_cost)


def test_vector_env_with_scenarios_matches_the_single_env():
    kw = {"scenarios": {"name": "thruster-faults", "n": 4, "seed": 2}, "aggregate": "cvar:0.5"}
    venv = gym.make_vec("UUVStep-yaw", num_envs=3, vectorization_mode="vector_entry_point", **kw)
    venv.reset(seed=0)
    acts = np.stack([YAW, YAW * 0.8, YAW * 1.2])
    _, rewards, *_, info = venv.step(acts)
    assert info["scenario_cost"].shape == (3, 4)
    single = gym.make("UUVStep-yaw", **kw)
    single.reset(seed=0)
    for i in range(3):
        _, r, *_, si = single.step(acts[i])
        assert rewards[i] == r
        np.testing.assert_array_equal(info["scenario_cost"][i], si["scenario_cost"])


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"scenarios": "currrents"}, ValueError, "Did you mean 'currents'"),
        ({"scenarios": "nominal", "aggregate": "cvar:1.5"}, ValueError, "\\(0, 1\\)"),
        ({"aggregate": "median"}, ValueError, "aggregate"),
        ({"scenarios": {"name": "all", "n": 0}}, ValueError, "'n'"),
        ({"scenarios": "nominal", "noise_seed": -1}, ValueError, "noise_seed"),
    ],
)
def test_bad_env_arguments(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        gym.make("UUVStep-yaw", **kwargs)
