"""Property-based tests: any finite action, inside the box or far beyond it, gives a sane episode."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uuv_envs import SEARCH_BOX, PlantConfig, SquareTask, StepTask, simulate, simulate_batch
from uuv_envs.kernel import crash_penalty

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

SETTINGS = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
STEP_DURATION = 4.0
SQUARE_CAP = 8.0


def actions(low: np.ndarray, high: np.ndarray):
    """Actions in the box, scaled beyond it (up to 1e3 times), or negated."""
    n = len(low)
    unit = st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n).map(np.array)
    scale = st.sampled_from([1.0, 1.0, 10.0, 1e3, -1.0, -10.0]) | st.floats(-1e3, 1e3)
    return st.tuples(unit, scale).map(lambda us: (low + us[0] * (high - low)) * us[1])


def _no_nan(info: dict) -> None:
    for k, v in info.items():
        if isinstance(v, (float, np.floating)):
            assert not math.isnan(v), k
        elif isinstance(v, np.ndarray) and v.dtype.kind == "f":
            assert not np.isnan(v).any(), k


def _check_cost_pair(cost: float, log_cost: float) -> None:
    assert not math.isnan(cost) and not math.isnan(log_cost)
    assert cost >= 0.0
    if math.isfinite(log_cost) and math.isfinite(cost) and cost > 0:
        assert cost == pytest.approx(math.exp(log_cost), rel=1e-12)


@pytest.fixture(scope="module")
def yaw_env():
    return gym.make("UUVStep-yaw", duration_s=STEP_DURATION)


@pytest.fixture(scope="module")
def x_env():
    return gym.make("UUVStep-x", duration_s=STEP_DURATION)


@pytest.fixture(scope="module")
def square_env():
    return gym.make("UUVSquare", max_duration_s=SQUARE_CAP)


def _check_step_info(reward: float, info: dict, task: StepTask) -> None:
    _no_nan(info)
    assert reward == -info["cost"] and math.isfinite(reward)
    _check_cost_pair(info["cost"], info["log_cost"])
    crash_cost, _ = crash_penalty(task, PlantConfig())
    if info["crashed"]:
        assert info["cost"] == crash_cost and not info["completed"]
    else:
        assert info["cost"] < crash_cost and info["completed"] and info["duration"] == task.duration_s
        assert info["overshoot"] >= 0.0
        assert info["rise_time"] >= 0.0  # inf when 90 % is never reached
        assert info["settling_time"] >= 0.0
        assert math.isfinite(info["peak"]) and math.isfinite(info["steady_state_error"])
        if info["overshoot"] > 0:
            assert info["peak"] == pytest.approx(task.step_size * (1 + info["overshoot"] / 100), rel=1e-9)
        if math.isfinite(info["settling_time"]):
            assert abs(info["steady_state_error"]) <= 0.02 * abs(task.step_size) + 1e-12
    assert info["thrust_effort"] >= 0.0 and info["path_iae"] >= 0.0


@SETTINGS
@given(action=actions(SEARCH_BOX[15:18, 0], SEARCH_BOX[15:18, 1]))
def test_yaw_step_env_any_action(yaw_env, action):
    yaw_env.reset()
    _, reward, terminated, truncated, info = yaw_env.step(action)
    assert terminated and not truncated
    _check_step_info(reward, info, yaw_env.unwrapped.task)


@SETTINGS
@given(action=actions(SEARCH_BOX[0:3, 0], SEARCH_BOX[0:3, 1]))
def test_x_step_env_any_action(x_env, action):
    x_env.reset()
    _, reward, _, _, info = x_env.step(action)
    _check_step_info(reward, info, x_env.unwrapped.task)


@SETTINGS
@given(action=actions(SEARCH_BOX[:, 0], SEARCH_BOX[:, 1]))
def test_square_env_any_action(square_env, action):
    square_env.reset()
    _, reward, terminated, truncated, info = square_env.step(action)
    assert terminated and not truncated
    _no_nan(info)
    assert reward == -info["log_cost"] and math.isfinite(reward)
    _check_cost_pair(info["cost"], info["log_cost"])
    _, crash_log = crash_penalty(square_env.unwrapped.task, PlantConfig())
    if info["crashed"]:
        assert info["log_cost"] == crash_log
    else:
        assert info["log_cost"] < crash_log
    n = info["waypoints_reached"]
    st_ = info["switch_times"]
    assert 0 <= n <= 8 and np.all(np.isfinite(st_[:n])) and np.all(st_[n:] == math.inf)
    assert np.all(np.diff(st_[:n]) > 0)
    assert info["completed"] == (n == 8)
    assert (info["completion_time"] == st_[-1]) if info["completed"] else info["completion_time"] == math.inf


@settings(max_examples=15, deadline=None, derandomize=True)
@given(
    g=st.lists(st.floats(-1e4, 1e4), min_size=18, max_size=18).map(np.array),
    dof=st.sampled_from(["x", "y", "z", "roll", "pitch", "yaw"]),
    amplitude=st.floats(-90.0, 90.0),
)
def test_simulate_any_gains_and_amplitude(g, dof, amplitude):
    task = StepTask(dof=dof, amplitude=amplitude, duration_s=STEP_DURATION)
    ep = simulate(g, task)
    _check_cost_pair(ep.cost, ep.log_cost)
    _no_nan(ep.info())
    m = ep.step_metrics
    assert m.overshoot_pct >= 0.0 and m.rise_time_s >= 0.0 and m.settling_time_s >= 0.0
    b = simulate_batch(g[None, :], task)
    assert b.crashed[0] == ep.crashed and b.cost[0] == pytest.approx(ep.cost, rel=1e-6)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(
    waypoint=st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6),
    radius=st.floats(0.05, 1.0),
    scale=st.floats(0.0, 2.0),
)
def test_square_task_any_waypoint(waypoint, radius, scale):
    from uuv_envs import MANUAL_GAINS

    task = SquareTask(waypoints=(tuple(waypoint),), final_radius=radius, max_duration_s=SQUARE_CAP)
    ep = simulate(MANUAL_GAINS * scale, task)
    _check_cost_pair(ep.cost, ep.log_cost)
    _no_nan(ep.info())
    if ep.completed:
        assert ep.completion_time_s <= SQUARE_CAP and ep.waypoints_reached == 1
    else:
        assert ep.completion_time_s == math.inf and ep.duration_s == SQUARE_CAP or ep.crashed


@settings(max_examples=20, deadline=None, derandomize=True)
@given(action=actions(SEARCH_BOX[0:3, 0], SEARCH_BOX[0:3, 1]))
def test_runaway_limit_crashes_are_worse_than_any_flight(action):
    """With a 3 m/s runaway limit the aggressive x steps crash; crashes always cost the penalty."""
    plant = PlantConfig(runaway_speed=3.0)
    task = StepTask(dof="x", duration_s=STEP_DURATION)
    env = gym.make("UUVStep-x", duration_s=STEP_DURATION, plant=plant)
    env.reset()
    _, reward, _, _, info = env.step(action)
    _check_step_info(reward, info, task)
    cost, log_cost = crash_penalty(task, plant)
    if info["crashed"]:
        assert (info["cost"], info["log_cost"]) == (cost, log_cost)
        assert info["duration"] < STEP_DURATION and info["completion_time"] == math.inf


def test_runaway_property_sees_both_outcomes():
    """The property above is not vacuous: its limit separates gentle from aggressive gains."""
    plant = PlantConfig(runaway_speed=3.0)
    task = StepTask(dof="x", duration_s=STEP_DURATION)
    gentle = simulate(np.r_[150.0, 0.0, 150.0, np.zeros(15)], task, plant)
    wild = simulate(np.r_[2500.0, 10.0, 75.0, np.zeros(15)], task, plant)
    assert not gentle.crashed and wild.crashed
