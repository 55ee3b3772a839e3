"""Kinetics of the compiled plant (uuv_envs.kernel.kinetics), checked against Fossen's model and the figures.

``vehicle_derivatives`` returns M^-1 f; multiplying by the mass matrix recovers the generalised
force f = tau + M_A nu_c' - C(nu) nu - D nu_r - g(eta), which is what the checks look at.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.uuv_envs.kernel.helpers import DEFAULT, NEUTRAL_VOLUME, derivative, force, random_unit_quaternions, rot, state
from uuv_envs import PlantConfig, VehicleParams


def test_surge_force_of_the_current_at_rest():
    """At rest in the 0.7 m/s body-x current: u_r = -0.7, so D(u_r) u_r pushes the vehicle along +x."""
    f = force(state(), PlantConfig())
    expected = (4.03 + 18.18 * 0.7) * 0.7
    assert f[0] == pytest.approx(expected, rel=1e-12) and expected == pytest.approx(11.7292, abs=1e-4)
    assert f[1] == 0.0 and f[3] == 0.0 and f[5] == 0.0
    # heave: W + B = m g - rho g V (slightly buoyant, so upward, negative in NED)
    assert f[2] == pytest.approx(DEFAULT.weight_n + DEFAULT.buoyancy_n, rel=1e-9)
    assert f[2] == pytest.approx(25 * 9.81 - 0.02432 * 9.81 * 1028, rel=1e-9) and f[2] < 0
    assert abs(f[4]) < 1e-12


def test_no_current_neutral_level_vehicle_feels_no_force():
    plant = PlantConfig(current_mps=(0.0, 0.0, 0.0), vehicle=VehicleParams(volume_m3=NEUTRAL_VOLUME))
    assert np.all(np.abs(force(state(), plant)) < 1e-12)
    assert np.all(derivative(state(), plant)[:13] == 0.0)


@pytest.mark.parametrize("restoring", ["original", "exact"])
@pytest.mark.parametrize("axis", [3, 4])
def test_restoring_stiffness_in_roll_and_pitch(axis, restoring):
    """K = -(W z_g + |B| |z_b|) phi for a small roll (docs/model.md section 2.4: -24.53 N m/rad); the same in pitch."""
    plant = PlantConfig(restoring_rotation=restoring)
    angle = 1e-4
    q = [math.cos(angle / 2), 0.0, 0.0, 0.0]
    q[axis - 2] = math.sin(angle / 2)
    stiffness = force(state(q), plant)[axis] / angle
    v = plant.vehicle
    expected = -(v.weight_n * v.r_g_m[2] + abs(v.buoyancy_n) * abs(v.r_b_m[2]))
    assert expected == pytest.approx(-24.53, abs=5e-3)
    assert stiffness == pytest.approx(expected, rel=1e-6)


def test_exact_restoring_force_is_the_rotated_weight_and_buoyancy():
    plant = PlantConfig(current_mps=(0.0, 0.0, 0.0), restoring_rotation="exact")
    v = plant.vehicle
    h = v.weight_n * np.asarray(v.r_g_m) + v.buoyancy_n * np.asarray(v.r_b_m)
    for q in random_unit_quaternions(20, seed=3):
        ez_body = rot(q).T @ np.array([0.0, 0.0, 1.0])
        f = force(state(q), plant)
        assert np.allclose(f[:3], (v.weight_n + v.buoyancy_n) * ez_body, atol=1e-12)
        assert np.allclose(f[3:], np.cross(h, ez_body), atol=1e-12)


def test_original_restoring_rotation_errs_below_0p02_newton():
    """The original's scalar (q0 - |qv|) only changes the (tiny) net vertical force (docs/model.md section 7.3)."""
    orig = PlantConfig(current_mps=(0.0, 0.0, 0.0))
    exact = PlantConfig(current_mps=(0.0, 0.0, 0.0), restoring_rotation="exact")
    worst = 0.0
    for q in random_unit_quaternions(200, seed=4):
        d = force(state(q), orig) - force(state(q), exact)
        assert np.all(d[[0, 1, 3, 4, 5]] == 0.0) or np.abs(d[[0, 1, 3, 4, 5]]).max() < 1e-12
        worst = max(worst, abs(d[2]))
    assert 0.0 < worst < 0.02


def test_original_current_derivative_term():
    """M_A [S~ nu_c; 0] with S~ = [[0, -r, q], [r, 0, -w], [-q, w, 0]] and nu_c = (0.7, 0, 0) (docs/model.md section 7.2)."""
    nu = np.array([0.1, -0.2, 0.15, 0.3, -0.4, 0.5])
    orig = PlantConfig()
    exact = PlantConfig(current_derivative="exact")  # body-fixed current: its true derivative is 0
    d = force(state(nu=nu), orig) - force(state(nu=nu), exact)
    w, qr, r = nu[2], nu[4], nu[5]
    s_tilde = np.array([[0.0, -r, qr], [r, 0.0, -w], [-qr, w, 0.0]])
    expected = np.diag(DEFAULT.added_mass[:3]) @ s_tilde @ np.array([0.7, 0.0, 0.0])
    assert np.allclose(d[:3], expected, rtol=1e-12, atol=1e-14)
    assert np.allclose(d[3:], 0.0, atol=1e-14)
    assert d[1] == pytest.approx(12.7 * 0.7 * r)


def test_ned_current_is_rotated_into_body_axes():
    """A world-fixed current seen from a vehicle yawed by 90 deg comes from its port side."""
    plant = PlantConfig(current_mps=(0.7, 0.0, 0.0), current_frame="ned", current_derivative="exact")
    body = PlantConfig(current_mps=(0.0, -0.7, 0.0), current_frame="body", current_derivative="exact")
    q = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]
    assert np.allclose(force(state(q), plant), force(state(q), body), atol=1e-12)


def test_thrust_enters_linearly():
    plant = PlantConfig()
    rng = np.random.default_rng(5)
    x = state(random_unit_quaternions(1, 6)[0], nu=rng.normal(scale=0.3, size=6))
    base = force(x, plant)
    for _ in range(5):
        tau = rng.normal(scale=20.0, size=6)
        assert np.allclose(force(x, plant, tau) - base, tau, rtol=1e-10, atol=1e-10)


def test_coriolis_does_no_work_and_damping_dissipates():
    """Without damping, current or hydrostatics, nu^T f = 0 (C(nu) is skew): kinetic energy is conserved."""
    free = VehicleParams(volume_m3=NEUTRAL_VOLUME, r_b_m=DEFAULT.r_g_m, linear_damping=(0.0,) * 6, quadratic_damping=(0.0,) * 6)
    plant = PlantConfig(vehicle=free, current_mps=(0.0, 0.0, 0.0))
    damped = PlantConfig(vehicle=VehicleParams(volume_m3=NEUTRAL_VOLUME, r_b_m=DEFAULT.r_g_m), current_mps=(0.0, 0.0, 0.0))
    rng = np.random.default_rng(7)
    for q in random_unit_quaternions(20, seed=8):
        nu = rng.normal(size=6)
        f = force(state(q, nu), plant)
        assert abs(nu @ f) < 1e-10 * max(1.0, np.abs(f).max())
        assert np.abs(f).max() > 1e-3  # the Coriolis force itself is not zero
        assert nu @ force(state(q, nu), damped) < 0.0
