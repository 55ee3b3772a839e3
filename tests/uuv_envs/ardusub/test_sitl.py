"""The SITL flyer's scoring against the episodes' own cost, and (given an ArduSub SITL binary) flights in SITL.

The SITL tests run only where ``UUV_ARDUSUB_SITL`` names an ``ardusub`` SITL binary (README: how to build one);
they are marked ``sitl`` and ``slow``.
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import uuv_envs  # noqa: F401
from uuv_envs.ardusub.parm import read_parm
from uuv_envs.ardusub.sitl import INS_CONVERGED_S, SitlConfig, measured_outputs, path_log_cost, step_iae
from uuv_envs.ardusub.space import TUNED
from uuv_envs.kernel.packing import pack_plant

SITL_BINARY = os.environ.get("UUV_ARDUSUB_SITL")


@pytest.fixture(scope="module")
def flown():
    """Episodes of the step envs with their trails: (env, episode) per (dof, controller)."""
    out = {}
    for dof, controller in (("roll", "ardusub"), ("z", "ardusub"), ("yaw", "pid"), ("x", "pid")):
        env = gym.make(f"UUVStep-{dof}", vehicle="bluerov2-heavy", controller=controller, record_trail=True).unwrapped
        env.reset()
        g = env.base_gains[env.slots] if controller == "ardusub" else np.asarray(env.vehicle.manual_gains)[env.slots]
        env.step(g)
        out[dof, controller] = (env, env.last_episode)
    return out


@pytest.mark.parametrize("key", [("roll", "ardusub"), ("z", "ardusub"), ("yaw", "pid"), ("x", "pid")])
def test_step_iae_of_an_episodes_trail_is_its_cost(flown, key):
    # the trail samples the outputs at every 2.5 ms control instant, the grid the kernel integrates the cost on
    # (dt = the control period): the same trapezoids give the same sum, to rounding (1e-9 relative)
    env, ep = flown[key]
    dof = ("x", "y", "z", "roll", "pitch", "yaw").index(key[0])
    tr = ep.trail
    iae = step_iae(tr.t_s, tr.measurement[:, dof], env.task.amplitude, env.task.t_step_s)
    assert iae == pytest.approx(ep.cost, rel=1e-9)


# a set that completes the BlueROV2's square under ArduSub's controllers (a tuning's result: docs/results/ardusub-0.8.md)
COMPLETING = dict(zip(TUNED, (0.3, 0.2333, 0.02, 0.3, 0.4309, 0.02, 0.5, 0.00784, 0.02, 4.357, 5.358, 6.0,
                              1.0, 1.0, 0.2, 3.0, 0.0, 2.0, 6.0, 1.0, 0.5707)))


@pytest.mark.parametrize("controller", ["pid", "ardusub"])
def test_path_log_cost_of_a_square_trail_is_its_cost(controller):
    # unfinished (the PID's manual gains): the same trapezoids as the kernel, to rounding; completed (ArduSub):
    # the kernel ends at the switching event between two samples, the trail at the sample before, so ln eTxIAE
    # may differ by the last partial interval, at most one control period (d ln J / dT is about 1 at the end)
    env = gym.make("UUVSquare", vehicle="bluerov2-heavy", controller=controller, record_trail=True).unwrapped
    env.reset()
    if controller == "pid":
        g = np.asarray(env.vehicle.manual_gains)
    else:
        g = np.array([COMPLETING[n] for n in TUNED])
    env.step(g[env.slots])
    ep = env.last_episode
    tr = ep.trail
    end = ep.completion_time_s if ep.completed else ep.duration_s
    k = tr.t_s <= end + 1e-9
    got = path_log_cost(tr.t_s[k], tr.reference[k], tr.measurement[k], np.asarray(env.task.distance_weights))
    assert ep.completed == (controller == "ardusub")
    assert got == pytest.approx(ep.log_cost, abs=1e-9 if not ep.completed else 0.0025)


def test_step_iae_by_hand():
    # y = 0 throughout, reference 2 from t = 1: |r - y| = 2 on [1, 3], so the IAE is 4
    t = np.linspace(0.0, 3.0, 13)
    assert step_iae(t, np.zeros_like(t), 2.0, 1.0) == pytest.approx(4.0)
    # y jumps with the reference at t = 1: the interval [0.75, 1] still has the old reference 0 (one-sided limits),
    # so its right end counts |0 - 2|: 0.5 * 0.25 * 2 = 0.25, and every later interval counts nothing
    y = np.where(t >= 1.0, 2.0, 0.0)
    assert step_iae(t, y, 2.0, 1.0) == pytest.approx(0.25)


def test_step_iae_refuses_bad_samples():
    with pytest.raises(ValueError, match="increasing times"):
        step_iae(np.array([0.0, 0.0]), np.zeros(2), 1.0, 0.5)
    with pytest.raises(ValueError, match="one shape"):
        step_iae(np.arange(3.0), np.zeros(2), 1.0, 0.5)


def test_measured_outputs_are_the_kernels(flown):
    # the trail's measurement is the kernel's outputs of the plant state: the bridge's states scored the same way
    # agree with them; here the state of a short plant run from rest under the current
    from uuv_envs.kernel.stepper import advance

    env, _ = flown["roll", "ardusub"]
    p = pack_plant(env.plant)
    x = np.zeros(13 + env.plant.thrusters.n_thrusters)
    x[3] = 1.0
    out = np.zeros(6)
    states = [x.copy()]
    for _ in range(400):
        advance(x, p, np.zeros(x.size - 13), 0.0025, 0.0025, 9.80665, out)
        states.append(x.copy())
    y = measured_outputs(np.array(states), p)
    assert y.shape == (401, 6)
    assert y[0] == pytest.approx(np.zeros(6))
    # the 0.7 m/s body-frame current carries the vehicle forward: x grows, the others stay small
    assert y[-1, 0] > 0.1 and np.all(np.abs(y[-1, 1:3]) < 0.05)


def test_config_refuses_a_missing_binary(tmp_path):
    with pytest.raises(ValueError, match="executable ArduSub SITL binary"):
        SitlConfig(binary=tmp_path / "no-such-ardusub")


def _imu_rate_estimate(t_s: float, registered_hz: float = 1000.0, sampled_hz: float = 400.0) -> float:
    """ArduPilot's estimate of an IMU's sample rate ``t_s`` after boot, disarmed, while it converges.

    AP_InertialSensor_Backend::_update_sensor_rate (ArduPilot 90700977c5): once per window of just over a second,
    the observed rate, constrained to 0.5-2 times the estimate, is blended in with weight 0.2; the estimate starts at
    the registered rate, and the backend designs its gyro filter for it until HAL_INS_CONVERGANCE_MS (30 s).
    """
    rate = registered_hz
    for _ in range(int(min(t_s, 30.0))):
        rate = 0.8 * rate + 0.2 * min(max(sampled_hz, 0.5 * rate), 2.0 * rate)
    return rate


def test_the_first_arming_waits_for_the_imu_filters_to_be_designed_for_the_sample_rate():
    # SITL registers its IMU at 1000 Hz and samples it at 400 (once per physics frame); a 20 Hz filter designed for
    # the estimate acts at 20 * 400 / estimate Hz. Armed at 5 s (the old session) it acted at about 13 Hz.
    assert 20.0 * 400.0 / _imu_rate_estimate(5.0) == pytest.approx(13.1, abs=0.1)
    assert INS_CONVERGED_S > 30.0  # past the last window in which the filters are designed
    assert _imu_rate_estimate(INS_CONVERGED_S) == pytest.approx(400.0, rel=0.002)


class _UnreadLink:
    """A MAVLink connection with ``n`` messages nobody has read."""

    def __init__(self, n: int) -> None:
        self.unread = n

    def recv_match(self, **_: object) -> object | None:
        if self.unread == 0:
            return None
        self.unread -= 1
        return object()


def test_waiting_for_the_simulation_reads_sitls_mavlink_and_gives_up_past_its_limit():
    """SITL stops its clock while its MAVLink output queue is full, so a session reads it whenever it waits."""
    pytest.importorskip("pymavlink")
    from uuv_envs.ardusub.sitl import SitlSession

    session = SitlSession(SitlConfig(binary=shutil.which("true")))
    try:
        session.mav = _UnreadLink(5)
        session._keep_up(time.monotonic() + 10.0)
        assert session.mav.unread == 0
        with pytest.raises(RuntimeError, match="stopped advancing the simulation"):
            session._keep_up(time.monotonic() - 1.0)
    finally:
        session.close()


@pytest.mark.slow
@pytest.mark.sitl
@pytest.mark.skipif(SITL_BINARY is None, reason="set UUV_ARDUSUB_SITL to an ardusub SITL binary")
def test_depth_step_of_the_defaults_in_sitl_matches_the_emulation():
    # measured (docs/results/ardusub-0.8.3.md section 2): SITL 36.85 in three flights, the emulation 36.847, under
    # 0.03 % apart (0.8.2: 36.857-36.858); 1 % is the SITL check's least cost margin (ardusub_check.COST_FLOOR)
    pytest.importorskip("pymavlink")
    from uuv_envs.ardusub.sitl import SitlSession

    env = gym.make("UUVStep-z", vehicle="bluerov2-heavy", controller="ardusub").unwrapped
    env.reset()
    emulated = -env.step(env.base_gains[env.slots])[1]
    with SitlSession(SitlConfig(binary=SITL_BINARY, speedup=10.0)) as session:
        flight = session.fly_step("z", env.task.amplitude, {})
    assert flight.cost == pytest.approx(emulated, rel=0.01)


#: A tuned set of the 0.8.1 grid (ardusub-staged, TPE, seed 2: the best closing square), as exported, whose x step
#: settles (the defaults' pitch limit cycle makes their x step's tail differ from flight to flight).
TUNED_SET = read_parm(Path(__file__).parents[2] / "data" / "ardusub-tuned-0.8.1.parm")


@pytest.mark.slow
@pytest.mark.sitl
@pytest.mark.skipif(SITL_BINARY is None, reason="set UUV_ARDUSUB_SITL to an ardusub SITL binary")
def test_x_step_in_sitl_repeats_itself_and_matches_the_emulation():
    """GUIDED: the planner's S-curve emulated, and each SITL episode starting afresh.

    Measured (docs/results/ardusub-0.8.1.md section 3): this set's x step costs 10.60-10.66 in SITL
    over eight flights, in one session or in fresh ones, the emulation 10.74 (0.8-1.3 % apart).
    Before GUIDED was entered at release, a session's second flight cost 11 % more than its first
    (the depth integrator wound up against the hold), and without the planner the emulation put the
    0.8.0 grid's best x step at 8.00 against SITL's 11.8. The bounds: 2 % between two flights of one
    session, 4 % from the emulation.
    """
    pytest.importorskip("pymavlink")
    from uuv_envs.ardusub.sitl import SitlSession

    env = gym.make("UUVStep-x", vehicle="bluerov2-heavy", controller="ardusub").unwrapped
    env.reset()
    full = np.array([TUNED_SET.get(n, v) for n, v in zip(TUNED, env.base_gains)])
    emulated = float(env.cost_function(full[None, :]).cost[0])
    with SitlSession(SitlConfig(binary=SITL_BINARY, speedup=10.0)) as session:
        costs = [session.fly_step("x", env.task.amplitude, TUNED_SET).cost for _ in range(2)]
    assert costs[1] == pytest.approx(costs[0], rel=0.02)
    assert costs[0] == pytest.approx(emulated, rel=0.04)
