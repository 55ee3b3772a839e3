"""VehicleParams, ThrusterParams and PlantConfig: matrices, allocation, defaults and variants."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from uuv_envs import MANUAL_GAINS, PlantConfig, SquareTask, StepTask, ThrusterParams, VehicleParams, simulate
from uuv_envs import kernel as K
from uuv_envs.kernel import layout as L


# ------------------------------------------------------------------ vehicle
def test_hydrostatics_of_the_spec():
    v = VehicleParams()
    assert v.weight_n == pytest.approx(25.0 * 9.81)
    assert v.buoyancy_n == pytest.approx(-0.02432 * 9.81 * 1028.0)
    assert v.buoyancy_n < 0 < v.weight_n
    assert v.weight_n + v.buoyancy_n == pytest.approx(-0.0094176, abs=1e-6)  # slightly buoyant


def test_mass_matrix_symmetric_positive_definite():
    v = VehicleParams()
    for m in (v.m_rb, v.mass_matrix):
        assert m.shape == (6, 6)
        assert np.array_equal(m, m.T)
        assert np.all(np.linalg.eigvalsh(m) > 0)
    assert np.array_equal(v.mass_matrix, v.m_rb + v.m_a)
    assert np.array_equal(v.m_a, np.diag(v.added_mass))


def test_rigid_body_mass_matrix_structure():
    """Fossen 3.44: [[m I, -m S(r_g)], [m S(r_g), I_b]] with S(a) b = a x b."""
    v = VehicleParams(r_g_m=(0.01, -0.02, 0.03))
    m = v.m_rb
    assert np.array_equal(m[:3, :3], 25.0 * np.eye(3))
    assert np.array_equal(m[3:, 3:], np.diag(v.inertia_kgm2))
    b = np.array([0.3, -0.5, 0.7])
    assert np.allclose(m[3:, :3] @ b, 25.0 * np.cross(v.r_g_m, b))
    assert np.allclose(m[:3, 3:], -m[3:, :3])
    # the default centre of gravity is below the origin only
    d = VehicleParams().m_rb
    assert d[0, 4] == pytest.approx(25.0 * 0.02) and d[1, 3] == pytest.approx(-25.0 * 0.02)


# ------------------------------------------------------------------ thrusters
def test_thruster_directions_and_effectiveness():
    t = ThrusterParams()
    b = t.effectiveness_matrix
    assert b.shape == (6, 8) and t.n_thrusters == 8
    d = b[:3]
    assert np.allclose(np.linalg.norm(d, axis=0), 1.0)
    # horizontal thrusters in the x-y plane at +-45 / +-135 deg; vertical ones push up (-z NED)
    assert np.allclose(d[2, :4], 0.0) and np.allclose(np.abs(d[:2, :4]), math.sqrt(0.5))
    assert np.allclose(d[:, 4:], np.array([[0.0], [0.0], [-1.0]]))
    for j, (pos, (_, p, y)) in enumerate(zip(t.positions_m, t.orientations_deg)):
        p, y = math.radians(p), math.radians(y)
        dj = [math.cos(p) * math.cos(y), -math.cos(p) * math.sin(y), math.sin(p)]
        assert np.allclose(d[:, j], dj)
        assert np.allclose(b[3:, j], np.cross(pos, dj))
    assert np.linalg.matrix_rank(b) == 6


def test_allocation_is_a_right_inverse():
    t = ThrusterParams()
    a = t.allocation_matrix
    assert a.shape == (8, 6)
    assert np.allclose(t.effectiveness_matrix @ a, np.eye(6), atol=1e-12)
    assert np.allclose(a, np.linalg.pinv(t.effectiveness_matrix), atol=1e-12)


def test_faults_and_reallocation():
    eff = (1.0, 0.5, 1.0, 1.0, 1.0, 1.0, 0.2, 1.0)
    t = ThrusterParams(effectiveness=eff)
    assert np.allclose(t.plant_matrix, t.effectiveness_matrix * np.array(eff))
    # the original keeps allocating with the healthy matrix ...
    assert np.allclose(t.allocation_matrix, ThrusterParams().allocation_matrix)
    assert not np.allclose(t.plant_matrix @ t.allocation_matrix, np.eye(6), atol=1e-3)
    # ... a reallocating controller inverts the degraded one
    r = ThrusterParams(effectiveness=eff, reallocate=True)
    assert np.allclose(r.plant_matrix @ r.allocation_matrix, np.eye(6), atol=1e-12)


def test_thruster_fault_changes_the_episode():
    g = MANUAL_GAINS
    task = StepTask(dof="yaw")
    healthy = simulate(g, task).cost
    faulty = PlantConfig(thrusters=ThrusterParams(effectiveness=(1.0, 0.3) + (1.0,) * 6))
    assert simulate(g, task, faulty).cost != healthy


# ------------------------------------------------------------------ plant configuration
def test_plant_defaults_are_the_original_model():
    p = PlantConfig()
    assert p.current_mps == (0.7, 0.0, 0.0) and p.current_frame == "body"
    assert p.current_derivative == "original" and p.restoring_rotation == "original"
    assert p.derivative_on == "error" and p.integrator_limit == math.inf
    assert p.angle_sequence == "xyz" and p.control_period_s == 0.0025 and p.command_delay is True
    assert p.derivative_filter_rate == 100.0
    assert p.thrusters.max_thrust_n == 51.48 and p.thrusters.min_thrust_n == -39.91
    assert p.thrusters.time_constant_s == 0.1754


def test_sound_variant():
    s = PlantConfig.sound()
    assert s != PlantConfig()
    assert s.current_mps == (0.0, 0.0, 0.0) and s.current_frame == "ned"
    assert s.current_derivative == "exact" and s.restoring_rotation == "exact"
    assert s.derivative_on == "measurement" and s.integrator_limit == 50.0
    assert PlantConfig.sound(integrator_limit=10.0).integrator_limit == 10.0
    assert PlantConfig.sound(current_mps=(0.2, 0.0, 0.0)).current_mps == (0.2, 0.0, 0.0)
    g, task = MANUAL_GAINS, StepTask(dof="x")
    assert simulate(g, task, s).cost != simulate(g, task).cost


def test_plant_is_frozen_and_hashable():
    p = PlantConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.current_mps = (0.0, 0.0, 0.0)
    assert hash(p) == hash(PlantConfig()) and p == PlantConfig()


def test_packed_vector_layout():
    p = PlantConfig()
    v = p.vehicle
    packed = K.pack_plant(p)
    assert not packed.flags.writeable
    assert packed.shape == (K.layout.plant_size(p.thrusters.n_thrusters),)
    assert packed[L.P_MASS] == v.mass_kg
    assert packed[L.P_WB] == pytest.approx(v.weight_n + v.buoyancy_n)
    assert np.allclose(packed[L.P_MINV : L.P_MINV + 36].reshape(6, 6) @ v.mass_matrix, np.eye(6))
    n = p.thrusters.n_thrusters
    assert np.array_equal(packed[L.P_BMAT : L.P_BMAT + 6 * n].reshape(6, n), p.thrusters.plant_matrix)
    assert np.array_equal(packed[L.P_BMAT + 6 * n : L.P_BMAT + 12 * n].reshape(n, 6), p.thrusters.allocation_matrix)
    assert np.array_equal(packed[L.P_CUR : L.P_CUR + 3], p.current_mps)


FIELD_CHANGES = {
    "current_mps": (0.3, 0.1, 0.0),
    "current_frame": "ned",
    "current_derivative": "exact",
    "restoring_rotation": "exact",
    "derivative_filter_rate": 50.0,
    "derivative_on": "measurement",
    "integrator_limit": 0.5,
    "angle_sequence": "zyx",
    "command_delay": False,
    "vehicle": VehicleParams(mass_kg=26.0),
    "thrusters": ThrusterParams(time_constant_s=0.1),
}


@pytest.mark.parametrize("name", sorted(FIELD_CHANGES))
def test_replacing_one_field_changes_the_results(name):
    base = PlantConfig()
    changed = dataclasses.replace(base, **{name: FIELD_CHANGES[name]})
    assert getattr(changed, name) == FIELD_CHANGES[name]
    assert not np.array_equal(K.pack_plant(changed), K.pack_plant(base)) or name == "command_delay"
    g = MANUAL_GAINS
    # a 3-D yawing square leg exercises every term (attitude, current, hydrostatics, integrators)
    task = SquareTask(waypoints=((2.0, 1.0, 0.5, 3.0, -3.0, 20.0),), max_duration_s=10.0)
    a, b = simulate(g, task), simulate(g, task, changed)
    assert a.log_cost != b.log_cost, name
    if name != "restoring_rotation":
        assert abs(a.log_cost - b.log_cost) > 1e-9


def test_restoring_rotation_effect_is_small():
    """The original rotation error is below 0.02 N, so episodes barely change (docs/model.md section 7.3)."""
    g = MANUAL_GAINS
    task = StepTask(dof="roll")
    a = simulate(g, task).cost
    b = simulate(g, task, PlantConfig(restoring_rotation="exact")).cost
    assert a != b and abs(a - b) / a < 1e-3


def test_control_period_can_change():
    p = PlantConfig(control_period_s=0.005)
    ep = simulate(MANUAL_GAINS, StepTask(dof="yaw"), p, record_trail=True)
    assert np.allclose(np.diff(ep.trail.t_s), 0.005)
    assert ep.cost == pytest.approx(simulate(MANUAL_GAINS, StepTask(dof="yaw")).cost, rel=0.2)
    assert ep.cost != simulate(MANUAL_GAINS, StepTask(dof="yaw")).cost
