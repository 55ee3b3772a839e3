"""Objective design: named and weighted objectives against analytic values."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from uuv_envs import MANUAL_GAINS, PlantConfig, SquareTask, StepTask, simulate_batch
from uuv_envs.objectives import as_objective

STILL = PlantConfig(current_mps=(0.0, 0.0, 0.0))  # a neutral vehicle at rest in still water
A = 2.0
STEP = StepTask(dof="x", amplitude=A)  # step at 1 s, 20 s long: the error is A for 19 s


@pytest.fixture(scope="module")
def unanswered():
    """No control at all: the reference steps by A and the vehicle never moves."""
    return simulate_batch(np.zeros((1, 18)), STEP, STILL)


def _value(obj, batch, task=STEP, plant=STILL):
    cost, log_cost = as_objective(obj, task).evaluate(batch, task, plant)
    return float(cost[0]), float(log_cost[0])


def test_unanswered_step_iae_ise_itae_are_the_analytic_integrals(unanswered):
    # IAE = int_1^20 A dt = 19 A; ISE = 19 A^2; ITAE = int_1^20 t A dt = (400 - 1) / 2 A = 199.5 A
    assert _value("iae", unanswered)[0] == pytest.approx(19 * A, rel=1e-9)
    assert _value("ise", unanswered)[0] == pytest.approx(19 * A**2, rel=1e-9)
    assert _value("itae", unanswered)[0] == pytest.approx(199.5 * A, rel=1e-9)
    assert _value("effort", unanswered)[0] == 0.0  # no thrust
    assert _value("overshoot", unanswered)[0] == 0.0
    assert _value("settling-time", unanswered)[0] == 20.0  # never settles: the episode length
    c, lc = _value({"iae": 1.0, "itae": 0.5, "ise": 0.25}, unanswered)
    assert c == pytest.approx(19 * A + 0.5 * 199.5 * A + 0.25 * 19 * A**2, rel=1e-9)
    assert lc == pytest.approx(math.log(c))


def test_the_papers_objective_passes_the_kernel_cost_through(unanswered):
    c, lc = _value(None, unanswered)
    assert c == unanswered.cost[0] and lc == unanswered.log_cost[0]


def test_square_objectives():
    task = SquareTask()
    b = simulate_batch(np.asarray(MANUAL_GAINS)[None, :], task)  # does not complete in 100 s
    assert not b.completed[0]
    assert _value("completion-time", b, task, PlantConfig())[0] == task.max_duration_s
    assert _value("energy", b, task, PlantConfig())[0] == b.thrust_effort_ns[0]
    c, _ = _value("path-iae+time", b, task, PlantConfig())
    assert c == pytest.approx(b.path_iae[0] + task.max_duration_s)
    # etxiae mixed with a linear term: log-space sum
    c, lc = _value({"etxiae": 2.0, "energy": 1.0}, b, task, PlantConfig())
    assert lc == pytest.approx(np.logaddexp(math.log(2.0) + b.log_cost[0], math.log(b.thrust_effort_ns[0])))


def test_a_crashed_episode_scores_worse_than_any_that_does_not():
    g = np.zeros((2, 18))
    g[1, 0:3] = (-1e3, 0.0, 0.0)  # positive feedback on x: runs away and crashes
    g[0, 0:3] = (50.0, 0.0, 20.0)  # a working x loop
    plant = PlantConfig(current_mps=(0.0, 0.0, 0.0), runaway_position_m=4.0)
    b = simulate_batch(g, StepTask(dof="x"), plant)
    assert b.crashed[1] and not b.crashed[0]
    for term in ("iae", "ise", "itae", "effort", "overshoot", "settling-time"):
        c, lc = as_objective(term, StepTask(dof="x")).evaluate(b, StepTask(dof="x"), plant)
        assert np.all(np.isfinite(c)) and c[1] > c[0], term


@pytest.mark.parametrize(
    ("value", "task", "exc", "match"),
    [
        ("itea", STEP, ValueError, "Did you mean 'itae'"),
        ("etxiae", STEP, ValueError, "square task"),
        ("ise", SquareTask(), ValueError, "step task"),
        ({"iae": -1.0}, STEP, ValueError, "objective\\['iae'\\]"),
        ({"iae": "1"}, STEP, TypeError, "objective\\['iae'\\]"),
        ({"iae": 0.0}, STEP, ValueError, "positive weight"),
        ({"overshot": 1.0}, STEP, ValueError, "Did you mean 'overshoot'"),
        (3, STEP, TypeError, "objective"),
    ],
)
def test_bad_objectives(value, task, exc, match):
    with pytest.raises(exc, match=match):
        as_objective(value, task)


def test_env_objective_by_name_and_weighted_sum():
    env = gym.make("UUVStep-yaw", objective="itae")
    env.reset(seed=0)
    a = np.asarray(MANUAL_GAINS)[15:18]
    _, r, *_, info = env.step(a)
    assert r == -info["itae"] and info["cost"] == info["itae"]
    assert info["objective"] == "itae"
    env2 = gym.make("UUVStep-yaw", objective={"iae": 1.0, "overshoot": 0.1})
    env2.reset()
    _, r2, *_, info2 = env2.step(a)
    assert info2["task_cost"] == info["task_cost"]  # the paper's IAE is kept
    assert r2 == pytest.approx(-(info2["task_cost"] + 0.1 * info2["overshoot"]))
    with pytest.raises(ValueError, match="objective"):
        gym.make("UUVSquare", objective="itae")
