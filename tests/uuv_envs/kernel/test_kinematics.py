"""Kinematics (uuv_envs.kernel.kinematics): R(q), the quaternion rate, the angles and the output rates.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.uuv_envs.kernel.helpers import derivative, pack, random_unit_quaternions, rot, state
from uuv_envs import PlantConfig
from uuv_envs.kernel import kinematics


def test_position_kinematics_rotate_body_velocity_to_ned():
    plant = PlantConfig()
    rng = np.random.default_rng(9)
    for q in random_unit_quaternions(10, seed=10):
        nu = rng.normal(size=6)
        dx = derivative(state(q, nu), plant)
        assert np.allclose(dx[0:3], rot(q) @ nu[:3], atol=1e-12)
    # yawed by 90 deg, surging forward moves the vehicle east (+y in NED)
    q = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]
    assert np.allclose(derivative(state(q, [1, 0, 0, 0, 0, 0]), plant)[0:3], [0.0, 1.0, 0.0], atol=1e-12)


def test_quaternion_kinematics_preserve_and_restore_the_norm():
    plant = PlantConfig()
    gamma = plant.vehicle.quaternion_gain
    rng = np.random.default_rng(11)
    for q in random_unit_quaternions(10, seed=12):
        nu = rng.normal(size=6)
        dq = derivative(state(q, nu), plant)[3:7]
        assert abs(q @ dq) < 1e-12  # tangent: the rotation part keeps |q| = 1
        # 0.5 * (0, w) (x) q, the quaternion product with the body rate
        w = nu[3:]
        expected = 0.5 * np.array(
            [-q[1:] @ w, q[0] * w[0] + q[2] * w[2] - q[3] * w[1], q[0] * w[1] + q[3] * w[0] - q[1] * w[2],
             q[0] * w[2] + q[1] * w[1] - q[2] * w[0]]
        )  # fmt: skip
        assert np.allclose(dq, expected, atol=1e-12)
        big = 1.01 * q
        dqb = derivative(state(big, nu), plant)[3:7]
        nq = big @ big
        assert big @ dqb == pytest.approx(0.5 * gamma * (1 - nq) * nq, rel=1e-9)  # pulled back towards 1


def test_attitude_angles_match_the_rotation_sequences():
    """XYZ angles = MATLAB quat2angle(q, 'XYZ') = intrinsic X-Y-Z; ZYX = the usual Euler angles."""
    for q in random_unit_quaternions(50, seed=13):
        r = Rotation.from_quat([q[1], q[2], q[3], q[0]])
        assert np.allclose(kinematics.attitude_angles(*q, False), r.as_euler("XYZ"), atol=1e-12)
        assert np.allclose(kinematics.attitude_angles(*q, True), r.as_euler("ZYX")[::-1], atol=1e-12)
        # the formulas are scale-invariant (the kernel quaternion is only nearly unit)
        for s in (0.9, 1.0 + 1e-6, 3.0):
            assert np.allclose(kinematics.attitude_angles(*(s * q), False), kinematics.attitude_angles(*q, False), atol=1e-12)
            assert np.allclose(kinematics.attitude_angles(*(s * q), True), kinematics.attitude_angles(*q, True), atol=1e-12)


def test_outputs_and_their_rates():
    """outputs() returns positions and XYZ angles in deg with rates equal to their time derivatives."""
    plant = PlantConfig()
    rng = np.random.default_rng(14)
    for q in random_unit_quaternions(10, seed=15):
        x = state(q, rng.normal(scale=0.5, size=6), pos=rng.normal(size=3))
        y, ydot = np.zeros(6), np.zeros(6)
        kinematics.outputs(x, pack(plant), y, ydot)
        dx = derivative(x, plant)
        assert np.array_equal(y[:3], x[:3])
        assert np.allclose(y[3:], np.degrees(kinematics.attitude_angles(*q, False)), atol=1e-10)
        assert np.allclose(ydot[:3], dx[:3], atol=1e-12)
        h = 1e-6
        yp, ym, scratch = np.zeros(6), np.zeros(6), np.zeros(6)
        xp, xm = x.copy(), x.copy()
        xp[:7] += h * dx[:7]
        xm[:7] -= h * dx[:7]
        kinematics.outputs(xp, pack(plant), yp, scratch)
        kinematics.outputs(xm, pack(plant), ym, scratch)
        assert np.allclose(ydot[3:], (yp[3:] - ym[3:]) / (2 * h), rtol=1e-5, atol=1e-5)


def test_rotation_is_the_scipy_rotation_and_orthonormal():
    """R(q) is written once (kinematics.rotation); it must be the body-to-NED rotation of q / |q|."""
    for q in random_unit_quaternions(30, seed=21):
        r = np.array(kinematics.rotation(*q, 1.0)).reshape(3, 3)
        assert np.allclose(r, rot(q), atol=1e-12)
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-12) and np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
        big = 1.3 * q  # the normalised form gives the same rotation for a scaled quaternion
        rn = np.array(kinematics.rotation(*big, big @ big)).reshape(3, 3)
        assert np.allclose(rn, rot(q), atol=1e-12)


def test_quaternion_rate_is_half_the_quaternion_product_with_the_body_rate():
    """q' = q (x) [0, w] / 2 for a unit quaternion (Fossen 2.87), written once in kinematics."""
    rng = np.random.default_rng(22)
    for q in random_unit_quaternions(20, seed=23):
        w = rng.normal(size=3)
        a0, a1, a2, a3 = q
        expected = 0.5 * np.array(
            [-a1 * w[0] - a2 * w[1] - a3 * w[2], a0 * w[0] - a3 * w[1] + a2 * w[2],
             a3 * w[0] + a0 * w[1] - a1 * w[2], -a2 * w[0] + a1 * w[1] + a0 * w[2]]
        )  # fmt: skip
        assert np.allclose(kinematics.quaternion_rate(*q, *w, 100.0), expected, atol=1e-12)
