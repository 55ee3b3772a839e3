"""Bad input: every error is a ValueError / TypeError that names the parameter and what was expected."""

from __future__ import annotations

import math
import re

import gymnasium as gym
import numpy as np
import pytest

from uuv_envs import (
    MANUAL_GAINS,
    PlantConfig,
    SquareTask,
    StepTask,
    ThrusterParams,
    VehicleParams,
    simulate,
    simulate_batch,
)
from uuv_envs.envs import UUVSquareEnv, UUVStepEnv

YAW = StepTask(dof="yaw")


# ------------------------------------------------------------------ gains
@pytest.mark.parametrize("bad", [np.zeros(17), np.zeros(19), np.zeros((1, 18)), np.zeros((18, 1)), 1.0, []])
def test_simulate_rejects_wrong_shapes(bad):
    with pytest.raises(ValueError, match=re.escape("shape (18,)")) as exc:
        simulate(bad, YAW)
    assert "'gains'" in str(exc.value) and "kp_x" in str(exc.value)
    assert f"Got an array of shape {np.shape(bad)}" in str(exc.value)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("index", [0, 16, 17])
def test_simulate_rejects_non_finite_gains_by_label(value, index):
    g = np.array(MANUAL_GAINS)
    g[index] = value
    labels = {0: "kp_x", 16: "ki_yaw", 17: "kd_yaw"}
    with pytest.raises(ValueError, match=f"'{labels[index]}'") as exc:
        simulate(g, YAW)
    assert f"index {index}" in str(exc.value) and "finite" in str(exc.value)


@pytest.mark.parametrize("gains", [["a"] * 18, None, ["1.0"] * 18, [True] * 18, "1" * 18, [object()] * 18])
def test_simulate_rejects_non_numeric_gains_with_a_type_error(gains):
    # numpy would convert numeric strings and booleans silently; a gain is a real number
    with pytest.raises(TypeError, match="'gains'"):
        simulate(gains, YAW)


def test_simulate_batch_rejects_bad_gains():
    with pytest.raises(ValueError, match=re.escape("shape (m, 18)")):
        simulate_batch(np.zeros((3, 17)), YAW)
    with pytest.raises(ValueError, match=re.escape("shape (m, 18)")):
        simulate_batch(np.zeros((2, 3, 18)), YAW)
    g = np.tile(MANUAL_GAINS, (3, 1))
    g[2, 16] = np.nan
    with pytest.raises(ValueError, match="'ki_yaw' in row 2"):
        simulate_batch(g, YAW)


# ------------------------------------------------------------------ dt
@pytest.mark.parametrize("dt", [1e-3, 3e-3, 5e-3, 0.0, -2.5e-3, math.nan, math.inf])
def test_invalid_dt(dt):
    with pytest.raises(ValueError, match="'dt'"):
        simulate(MANUAL_GAINS, YAW, dt=dt)
    with pytest.raises(ValueError, match="'dt'"):
        simulate_batch(np.tile(MANUAL_GAINS, (2, 1)), YAW, dt=dt)


@pytest.mark.parametrize("dt", ["0.001", None, True])
def test_non_numeric_dt(dt):
    with pytest.raises(TypeError, match="'dt'"):
        simulate(MANUAL_GAINS, YAW, dt=dt)


def test_dt_must_divide_the_task_times():
    with pytest.raises(ValueError, match="t_step_s"):
        simulate(MANUAL_GAINS, StepTask(dof="x", t_step_s=1.001), dt=2.5e-3)
    with pytest.raises(ValueError, match="duration_s"):
        simulate(MANUAL_GAINS, StepTask(dof="x", duration_s=10.001), dt=2.5e-3)
    with pytest.raises(ValueError, match="duration_s"):
        simulate(MANUAL_GAINS, SquareTask(max_duration_s=10.001), dt=2.5e-3)
    simulate(MANUAL_GAINS, StepTask(dof="x", t_step_s=1.001, duration_s=2.0), dt=1e-4)  # fine on a finer step


# ------------------------------------------------------------------ task and plant arguments
def test_simulate_rejects_a_non_task():
    with pytest.raises(TypeError, match="'task'"):
        simulate(MANUAL_GAINS, "step")


def test_simulate_rejects_a_non_plant_and_batch_a_non_task():
    with pytest.raises(TypeError, match="'plant'"):
        simulate(MANUAL_GAINS, YAW, plant="sound")
    with pytest.raises(TypeError, match="'plant'"):
        simulate_batch(np.tile(MANUAL_GAINS, (2, 1)), YAW, plant="sound")
    with pytest.raises(TypeError, match="'task'"):
        simulate_batch(np.tile(MANUAL_GAINS, (2, 1)), "step")


def test_unknown_dof_suggests_the_closest():
    with pytest.raises(ValueError, match="Did you mean 'roll'") as exc:
        StepTask(dof="rol")
    assert "'dof'" in str(exc.value) and "'pitch'" in str(exc.value)
    with pytest.raises(ValueError, match="Did you mean 'yaw'"):
        StepTask(dof="Yaw")
    with pytest.raises(ValueError, match="'loops'"):
        gym.make("UUVStep-x", loops=("surge",))


@pytest.mark.parametrize(
    "kwargs, name, exc",
    [
        (dict(amplitude=math.nan), "amplitude", ValueError),
        (dict(amplitude="3"), "amplitude", TypeError),
        (dict(duration_s=0.0), "duration_s", ValueError),
        (dict(duration_s=-1.0), "duration_s", ValueError),
        (dict(t_step_s=-0.5), "t_step_s", ValueError),
        (dict(t_step_s=25.0), "duration_s", ValueError),  # the step must come before the end
        (dict(t_step_s=math.inf), "t_step_s", ValueError),
    ],
)
def test_step_task_fields(kwargs, name, exc):
    with pytest.raises(exc, match=f"'{name}' parameter of StepTask"):
        StepTask(dof="x", **kwargs)


@pytest.mark.parametrize(
    "kwargs, name, exc",
    [
        (dict(waypoints=()), "waypoints", ValueError),
        (dict(waypoints=((1.0, 2.0, 3.0),)), "waypoints[0]", ValueError),
        (dict(waypoints=((0.0,) * 6, (0.0,) * 5 + (math.nan,))), "waypoints[1]", ValueError),
        (dict(switch_radius=-0.1), "switch_radius", ValueError),
        (dict(final_radius=math.nan), "final_radius", ValueError),
        (dict(distance_weights=(1.0,) * 5), "distance_weights", ValueError),
        (dict(distance_weights=(1.0,) * 5 + (-1.0,)), "distance_weights", ValueError),
        (dict(max_duration_s=0.0), "max_duration_s", ValueError),
        (dict(check_interval_s=0.0), "check_interval_s", ValueError),
        (dict(max_duration_s="100"), "max_duration_s", TypeError),
    ],
)
def test_square_task_fields(kwargs, name, exc):
    with pytest.raises(exc, match=re.escape(f"'{name}' parameter of SquareTask")):
        SquareTask(**kwargs)


@pytest.mark.parametrize(
    "kwargs, name, exc",
    [
        (dict(vehicle="vita"), "vehicle", TypeError),
        (dict(thrusters="vita"), "thrusters", TypeError),  # None is "not given": VITA-1's thrusters
        (dict(current_mps=(0.7, 0.0)), "current_mps", ValueError),
        (dict(current_mps=(math.nan, 0.0, 0.0)), "current_mps", ValueError),
        (dict(current_frame="world"), "current_frame", ValueError),
        (dict(current_derivative="exactly"), "current_derivative", ValueError),
        (dict(restoring_rotation="fixed"), "restoring_rotation", ValueError),
        (dict(derivative_on="output"), "derivative_on", ValueError),
        (dict(angle_sequence="xzy"), "angle_sequence", ValueError),
        (dict(derivative_filter_rate=0.0), "derivative_filter_rate", ValueError),
        (dict(integrator_limit=-1.0), "integrator_limit", ValueError),
        (dict(integrator_limit=math.nan), "integrator_limit", ValueError),
        (dict(control_period_s=0.0), "control_period_s", ValueError),
        (dict(runaway_position_m=-1.0), "runaway_position_m", ValueError),
        (dict(runaway_speed=0.0), "runaway_speed", ValueError),
        (dict(command_delay=1), "command_delay", TypeError),
    ],
)
def test_plant_fields(kwargs, name, exc):
    with pytest.raises(exc, match=f"'{name}' parameter of PlantConfig"):
        PlantConfig(**kwargs)


def test_choice_errors_suggest():
    with pytest.raises(ValueError, match="Did you mean 'measurement'"):
        PlantConfig(derivative_on="measurment")
    with pytest.raises(ValueError, match="Did you mean 'ned'"):
        PlantConfig.sound(current_frame="nedd")


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(mass_kg=0.0), "mass_kg"),
        (dict(volume_m3=-0.02), "volume_m3"),
        (dict(water_density_kgpm3=math.inf), "water_density_kgpm3"),
        (dict(inertia_kgm2=(0.3, 0.0, 0.5)), "inertia_kgm2"),
        (dict(added_mass=(1.0,) * 5), "added_mass"),
        (dict(linear_damping=(1.0,) * 5 + (-1.0,)), "linear_damping"),
        (dict(r_g_m=(0.0, 0.0)), "r_g_m"),
        (dict(quaternion_gain=-1.0), "quaternion_gain"),
    ],
)
def test_vehicle_fields(kwargs, name):
    with pytest.raises(ValueError, match=f"'{name}' parameter of VehicleParams"):
        VehicleParams(**kwargs)


def test_thruster_fields():
    with pytest.raises(ValueError, match="'min_thrust_n'"):
        ThrusterParams(min_thrust_n=60.0)
    with pytest.raises(ValueError, match="'time_constant_s'"):
        ThrusterParams(time_constant_s=0.0)
    with pytest.raises(ValueError, match="one entry per thruster"):
        ThrusterParams(effectiveness=(1.0,) * 7)
    with pytest.raises(ValueError, match="rank 6"):
        ThrusterParams(positions_m=((0.0, 0.0, 0.0),) * 8, orientations_deg=((0.0, 0.0, 0.0),) * 8)


# ------------------------------------------------------------------ environments
@pytest.mark.parametrize("bad", ["abc", ["1", "2", "3"], [True, False, True], None])
def test_step_env_action_of_wrong_type_is_a_type_error(bad):
    env = gym.make("UUVStep-yaw")
    env.reset(seed=0)
    with pytest.raises(TypeError, match="kp_yaw, ki_yaw, kd_yaw") as exc:
        env.step(bad)
    assert "UUVStep-yaw" in str(exc.value)


@pytest.mark.parametrize("bad", [np.zeros(2), np.zeros(4), np.zeros((1, 3))])
def test_step_env_action_shape(bad):
    env = gym.make("UUVStep-yaw")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=re.escape("shape (3,)")) as exc:
        env.step(bad)
    assert "kp_yaw, ki_yaw, kd_yaw" in str(exc.value) and "UUVStep-yaw" in str(exc.value)


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_step_env_non_finite_action(value):
    env = gym.make("UUVStep-yaw")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="'ki_yaw'") as exc:
        env.step([0.1, value, 0.1])
    assert "index 1" in str(exc.value)


def test_square_env_action_shape_and_values():
    env = gym.make("UUVSquare", max_duration_s=1.0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=re.escape("shape (18,)")):
        env.step(np.zeros(3))
    a = np.array(MANUAL_GAINS)
    a[9] = np.nan
    with pytest.raises(ValueError, match="'kp_roll'"):
        env.step(a)


@pytest.mark.parametrize(
    "kwargs, match, exc",
    [
        (dict(base_gains=np.zeros(17)), "'base_gains'", ValueError),
        (dict(base_gains=[math.nan] + [0.0] * 17), "'base_gains'", ValueError),
        (dict(loops=("yaw", "yaw")), "'loops'", ValueError),
        (dict(loops=()), "'loops'", ValueError),
        (dict(plant="sound"), "'plant'", TypeError),
        (dict(dt=1e-3), "'dt'", ValueError),
        (dict(duration_s=-1.0), "'duration_s'", ValueError),
        (dict(render_mode="human"), "'render_mode'", ValueError),
    ],
)
def test_step_env_constructor_arguments(kwargs, match, exc):
    with pytest.raises(exc, match=match):
        UUVStepEnv(dof="yaw", **kwargs)


def test_square_env_constructor_arguments():
    with pytest.raises(ValueError, match="'max_duration_s'"):
        UUVSquareEnv(max_duration_s=0.0)
    with pytest.raises(ValueError, match=re.escape("'waypoints[0]'")):
        UUVSquareEnv(waypoints=((1.0, 2.0),))
    with pytest.raises(ValueError, match="'dof'"):
        UUVStepEnv(dof="heave")


# ------------------------------------------------------------------ check_vector
@pytest.mark.parametrize(
    "value, length, bounds, error, match",
    [
        ((0.1, 0.2), 3, {}, ValueError, r"must be a sequence of 3 real numbers"),
        ((), None, {}, ValueError, r"must be a non-empty sequence of real numbers"),
        (((0.1, 0.2),), None, {}, ValueError, r"must be a non-empty sequence of real numbers"),
        ("0.1", None, {}, TypeError, r"must be a non-empty sequence of real numbers"),
        ((0.1, True), None, {}, TypeError, r"which holds True"),
        ((0.5, 1.5), None, {"low": 0.0, "high": 1.0}, ValueError, r"in the range \[0, 1\]\. Got 1\.5 at index 1"),
        ((0.0, 0.5), None, {"low": 0.0, "high": 1.0, "low_open": True}, ValueError, r"in the range \(0, 1\]\. Got 0\.0 at index 0"),
        ((math.nan,), 1, {}, ValueError, r"finite floats"),
    ],
)
def test_check_vector_names_the_value_and_what_was_expected(value, length, bounds, error, match):
    from uuv_envs.validation import check_vector

    with pytest.raises(error, match=match):
        check_vector(value, "v", "Owner", length, **bounds)


def test_check_vector_returns_floats_of_any_length_when_no_length_is_asked():
    from uuv_envs.validation import check_vector

    assert check_vector(np.array([1, 2]), "v", "Owner", None, high=2.0) == (1.0, 2.0)
    assert check_vector([0.25], "v", "Owner", 1, low=0.0, low_open=True) == (0.25,)


@pytest.mark.parametrize("backend, owner", [("bo", "BO"), ("safe-bo", "SafeBO")])
@pytest.mark.parametrize("scales, error", [("0.1", TypeError), ((), ValueError), ((0.1, 0.0), ValueError), ((1.5,), ValueError)])
def test_local_scales_of_both_gp_backends_are_one_check(backend, owner, scales, error):
    import tuners

    with pytest.raises(error, match=rf"The 'local_scales' parameter of {owner}"):
        tuners.check_options(backend, {"local_scales": scales})
