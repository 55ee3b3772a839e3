"""The SITL check study's emulation in SITL's conditions: the position ArduSub reads there, and the loop itself."""

from __future__ import annotations

import math
import os
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import uuv_envs  # noqa: F401  (registers the environments)
from benchmarks.studies.ardusub_check import LATLON_TO_M, deviation, emulated_in_sitl_conditions, sitl_band, sitl_position
from uuv_envs.ardusub.parm import read_parm

EAST = LATLON_TO_M * math.cos(math.radians(-35.363262))  # a 1e-7 degree step of longitude at SITL's home


@pytest.mark.parametrize(("z", "depth_m", "read"), [
    # SITL keeps the altitude as int32 centimetres, truncated towards zero: at 10.005 m down the origin is mid-step
    (0.0, 10.005, 0.0), (0.0049, 10.005, 0.0), (0.0051, 10.005, 0.01), (-0.0049, 10.005, 0.0),
    (-0.0051, 10.005, -0.01), (0.0149, 10.005, 0.01), (0.0151, 10.005, 0.02),
    # at 10.000 m the origin sits on a step's edge: a hair deeper reads nothing, a hair shallower 1 cm
    (0.0099, 10.0, 0.0), (0.0101, 10.0, 0.01), (-0.0001, 10.0, -0.01),
])
def test_sitl_reads_the_depth_in_whole_centimetres(z, depth_m, read):
    assert sitl_position(0.0, 0.0, z, depth_m)[2] == pytest.approx(read, abs=1e-12)


@pytest.mark.parametrize(("x", "steps"), [
    (0.0, 0), (0.011, 0), (0.0112, 1), (-0.0112, -1), (0.0300, 2), (-0.0300, -2), (0.0334, 3),
])
def test_sitl_reads_north_and_east_in_whole_steps_truncated_towards_zero(x, steps):
    north, east, _ = sitl_position(x, x * EAST / LATLON_TO_M, 0.0, 10.005)
    assert north == pytest.approx(steps * LATLON_TO_M, abs=1e-12)
    assert east == pytest.approx(steps * EAST, abs=1e-9)


@pytest.mark.slow  # compiles the controller sample and the plant step on their own (about a minute)
def test_the_loop_with_the_exact_position_is_the_environments_episode():
    """With the exact position the loop is the environment's episode: the same cost to 1e-9 (the step's IAE
    of the env, which SITL flights are scored by as well); SITL's position changes the depth hold's throttle."""
    for dof, amp in (("pitch", 5.0), ("z", 3.0)):
        env = gym.make(f"UUVStep-{dof}", vehicle="bluerov2-heavy", controller="ardusub").unwrapped
        cost = float(env.cost_function(np.asarray(env.base_gains)[None, :]).cost[0])
        exact, y = emulated_in_sitl_conditions(dof, amp, {}, depth_m=None)
        assert exact == pytest.approx(cost, rel=1e-9)
        assert y.shape == (8001, 6)
        recorded = gym.make(f"UUVStep-{dof}", vehicle="bluerov2-heavy", controller="ardusub", record_trail=True).unwrapped
        recorded.reset()
        recorded.step(np.asarray(recorded.base_gains)[recorded.slots])
        np.testing.assert_allclose(y, recorded.last_episode.trail.measurement, rtol=0, atol=1e-9)
        quantised, yq = emulated_in_sitl_conditions(dof, amp, {}, depth_m=10.005)
        assert not np.array_equal(yq, y)


def test_a_bad_setpoint_delay_is_refused():
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="'setpoint_delay_frames' parameter must be an int >= 0"):
            emulated_in_sitl_conditions("pitch", 5.0, {}, setpoint_delay_frames=bad)


@pytest.mark.slow  # shares the compile of the test above it in its worker
def test_each_sitl_condition_changes_the_flight_and_the_noise_is_seeded():
    base, y0 = emulated_in_sitl_conditions("yaw", 5.0, {}, duration_s=3.0)
    late, y1 = emulated_in_sitl_conditions("yaw", 5.0, {}, setpoint_delay_frames=1, duration_s=3.0)
    noisy, y2 = emulated_in_sitl_conditions("yaw", 5.0, {}, imu_noise_seed=1, duration_s=3.0)
    again, y3 = emulated_in_sitl_conditions("yaw", 5.0, {}, imu_noise_seed=1, duration_s=3.0)
    assert not np.array_equal(y1, y0) and not np.array_equal(y2, y0)
    np.testing.assert_array_equal(y2, y3)
    # a setpoint one 2.5 ms loop late starts the response a frame later: the yaw at 0.1 s after the step is lower,
    # and before the step both rest at the origin
    assert y1[440, 5] < y0[440, 5]
    np.testing.assert_array_equal(y1[:401], y0[:401])


SITL_BINARY = os.environ.get("UUV_ARDUSUB_SITL")
TUNED_SET = read_parm(Path(__file__).parents[1] / "data" / "ardusub-tuned-0.8.1.parm")


@pytest.mark.slow
@pytest.mark.sitl
@pytest.mark.skipif(SITL_BINARY is None, reason="set UUV_ARDUSUB_SITL to an ardusub SITL binary")
@pytest.mark.parametrize("dof", ["roll", "pitch", "yaw"])
def test_a_tuned_attitude_step_in_sitl_costs_what_the_emulation_in_sitls_conditions_spans(dof):
    """The check's tolerance (docs/results/ardusub-0.8.4.md section 2): SITL's cost of a step lies within the costs
    of the emulation, exact and flown in SITL's conditions (its position, its setpoint a loop late, its sensor noise),
    widened by SITL's own spread. Measured on this set: three fresh flights each within 0.6 % of one another (roll
    5.816-5.830, pitch 2.943-2.961, yaw 15.943-15.977; the emulation 5.624-5.837, 2.911-3.021, 15.938-16.073); the
    margin here is 1.5 % of the cost."""
    pytest.importorskip("pymavlink")
    from uuv_envs.ardusub.sitl import SitlConfig, SitlSession

    config = SitlConfig(binary=SITL_BINARY, speedup=10.0)
    band = sitl_band(dof, 5.0, TUNED_SET, config.depth_m)
    with SitlSession(config) as session:
        cost = session.fly_step(dof, 5.0, TUNED_SET).cost
    margin = 0.015 * cost
    assert band["low"] - margin <= cost <= band["high"] + margin, (cost, band["costs"])


@pytest.mark.slow
@pytest.mark.sitl
@pytest.mark.skipif(SITL_BINARY is None, reason="set UUV_ARDUSUB_SITL to an ardusub SITL binary")
@pytest.mark.parametrize("dof", ["pitch", "yaw"])
def test_the_defaults_attitude_step_in_sitl_follows_the_emulation_within_the_derived_tolerance(dof):
    """The must-show of the SITL check (docs/results/ardusub-0.8.4.md section 2) on the defaults' settled steps.

    SITL's stepped output over the transient lies within the radius of the emulation's variants in SITL's
    conditions; a margin of 0.01 deg stands for SITL's spread between fresh flights (measured 0.004 deg on pitch,
    under 0.001 deg on yaw). Measured: yaw 0.024 deg from the emulation against a radius of 0.034 deg (with SITL's
    gyro drift on, 0.056 deg), pitch 1.999-2.000 deg against 2.023 deg. The defaults' roll limit-cycles (SITL
    against itself 0.37 deg) and is left to the check.
    """
    pytest.importorskip("pymavlink")
    from uuv_envs.ardusub.sitl import SitlConfig, SitlSession

    config = SitlConfig(binary=SITL_BINARY, speedup=10.0)
    band = sitl_band(dof, 5.0, {}, config.depth_m)
    with SitlSession(config) as session:
        flight = session.fly_step(dof, 5.0, {})
    distance = deviation(flight.outputs, band["exact"], dof)["transient_max"]
    assert distance <= band["radius"] + 0.01, (distance, band["radius"])
