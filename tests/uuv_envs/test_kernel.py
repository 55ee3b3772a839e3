"""Physics of the compiled plant (uuv_envs._kernel), checked against Fossen's model and the SPEC figures.

``vehicle_derivatives`` returns M^-1 f; multiplying by the mass matrix recovers the generalised
force f = tau + M_A nu_c' - C(nu) nu - D nu_r - g(eta), which is what the checks look at.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from uuv_envs import MANUAL_GAINS, PlantConfig, StepTask, VehicleParams, simulate
from uuv_envs import _kernel as K

DEFAULT = VehicleParams()
NEUTRAL_VOLUME = DEFAULT.mass_kg / DEFAULT.water_density_kgpm3  # weight == buoyancy


def state(q=(1.0, 0.0, 0.0, 0.0), nu=(0.0,) * 6, pos=(0.0, 0.0, 0.0)) -> np.ndarray:
    x = np.zeros(33)
    x[0:3] = pos
    x[3:7] = q
    x[7:13] = nu
    return x


def force(x, plant: PlantConfig, tau=np.zeros(6)) -> np.ndarray:
    """The generalised force f (body axes) at state x."""
    dx = np.zeros(33)
    K.vehicle_derivatives(x, plant.packed, np.asarray(tau, dtype=float), dx)
    return plant.vehicle.mass_matrix @ dx[7:13]


def derivative(x, plant: PlantConfig, tau=np.zeros(6)) -> np.ndarray:
    dx = np.zeros(33)
    K.vehicle_derivatives(x, plant.packed, np.asarray(tau, dtype=float), dx)
    return dx


def random_unit_quaternions(n: int, seed: int) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def rot(q) -> np.ndarray:
    """Body-to-NED rotation of a scalar-first unit quaternion, from scipy (independent of the kernel)."""
    return Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()


# ------------------------------------------------------------------ forces at rest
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
    """K = -(W z_g + |B| |z_b|) phi for a small roll (SPEC: -24.53 N m/rad); the same in pitch."""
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
    """SPEC 7.3: the original's scalar (q0 - |qv|) only changes the (tiny) net vertical force."""
    orig = PlantConfig(current_mps=(0.0, 0.0, 0.0))
    exact = PlantConfig(current_mps=(0.0, 0.0, 0.0), restoring_rotation="exact")
    worst = 0.0
    for q in random_unit_quaternions(200, seed=4):
        d = force(state(q), orig) - force(state(q), exact)
        assert np.all(d[[0, 1, 3, 4, 5]] == 0.0) or np.abs(d[[0, 1, 3, 4, 5]]).max() < 1e-12
        worst = max(worst, abs(d[2]))
    assert 0.0 < worst < 0.02


def test_original_current_derivative_term():
    """SPEC 7.2: M_A [S~ nu_c; 0] with S~ = [[0, -r, q], [r, 0, -w], [-q, w, 0]] and nu_c = (0.7, 0, 0)."""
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


def _integrate(plant: PlantConfig, held: np.ndarray, seconds: float, dt: float = 2.5e-3) -> tuple[np.ndarray, float, float]:
    p = plant.packed
    x = state()
    tau_h = np.zeros(6)
    K.generalised_force(p, held, tau_h)
    tau_f = np.zeros(6)
    tc = plant.thrusters.time_constant_s
    lag = np.array([math.exp(-0.5 * dt / tc), math.exp(-dt / tc)])
    scratch = [np.empty(33) for _ in range(5)]
    tau_s = np.empty(6)
    worst = 0.0
    fastest = 0.0
    for _ in range(int(round(seconds / dt))):
        K.plant_step(x, p, held, tau_h, tau_f, dt, lag, *scratch, tau_s)
        worst = max(worst, abs(x[3:7] @ x[3:7] - 1.0))
        fastest = max(fastest, np.abs(x[10:13]).max())
    return x, worst, fastest


def test_quaternion_stays_unit_under_aggressive_tumbling():
    held = np.array([51.48, 20.0, 20.0, -39.91, -10.0, -10.0, -10.0, -10.0])
    x, worst, fastest = _integrate(PlantConfig(), held, 20.0)
    assert fastest > 1.0  # it really tumbles (rad/s)
    assert np.all(np.isfinite(x[:13]))
    assert worst < 1e-6
    # and the thrusters converge to the held command with their first-order lag
    assert np.allclose(x[25:33], held, rtol=1e-12)


def test_thruster_lag_is_first_order():
    plant = PlantConfig()
    held = np.full(8, 10.0)
    tc = plant.thrusters.time_constant_s
    x, _, _ = _integrate(plant, held, 0.25)
    assert np.allclose(x[25:33], 10.0 * (1.0 - math.exp(-0.25 / tc)), rtol=1e-12)


def test_attitude_angles_match_the_rotation_sequences():
    """XYZ angles = MATLAB quat2angle(q, 'XYZ') = intrinsic X-Y-Z; ZYX = the usual Euler angles."""
    for q in random_unit_quaternions(50, seed=13):
        r = Rotation.from_quat([q[1], q[2], q[3], q[0]])
        assert np.allclose(K.attitude_angles(*q, False), r.as_euler("XYZ"), atol=1e-12)
        assert np.allclose(K.attitude_angles(*q, True), r.as_euler("ZYX")[::-1], atol=1e-12)
        # the formulas are scale-invariant (the kernel quaternion is only nearly unit)
        for s in (0.9, 1.0 + 1e-6, 3.0):
            assert np.allclose(K.attitude_angles(*(s * q), False), K.attitude_angles(*q, False), atol=1e-12)
            assert np.allclose(K.attitude_angles(*(s * q), True), K.attitude_angles(*q, True), atol=1e-12)


def test_outputs_and_their_rates():
    """outputs() returns positions and XYZ angles in deg with rates equal to their time derivatives."""
    plant = PlantConfig()
    rng = np.random.default_rng(14)
    for q in random_unit_quaternions(10, seed=15):
        x = state(q, rng.normal(scale=0.5, size=6), pos=rng.normal(size=3))
        y, ydot = np.zeros(6), np.zeros(6)
        K.outputs(x, plant.packed, y, ydot)
        dx = derivative(x, plant)
        assert np.array_equal(y[:3], x[:3])
        assert np.allclose(y[3:], np.degrees(K.attitude_angles(*q, False)), atol=1e-10)
        assert np.allclose(ydot[:3], dx[:3], atol=1e-12)
        h = 1e-6
        yp, ym, scratch = np.zeros(6), np.zeros(6), np.zeros(6)
        xp, xm = x.copy(), x.copy()
        xp[:7] += h * dx[:7]
        xm[:7] -= h * dx[:7]
        K.outputs(xp, plant.packed, yp, scratch)
        K.outputs(xm, plant.packed, ym, scratch)
        assert np.allclose(ydot[3:], (yp[3:] - ym[3:]) / (2 * h), rtol=1e-5, atol=1e-5)


# ------------------------------------------------------------------ whole episodes
@pytest.mark.parametrize("sound", [False, True], ids=["original", "sound"])
def test_neutral_vehicle_at_rest_stays_at_rest(sound):
    """Weight = buoyancy, no current, zero gains: nothing moves, whatever the reference does."""
    changes = dict(current_mps=(0.0, 0.0, 0.0), vehicle=VehicleParams(volume_m3=NEUTRAL_VOLUME))
    plant = PlantConfig.sound(**changes) if sound else PlantConfig(**changes)
    for dof in ("x", "yaw"):
        ep = simulate(np.zeros(18), StepTask(dof=dof), plant, record_trail=True)
        assert np.abs(ep.trail.measurement).max() < 1e-9
        assert np.abs(ep.trail.thrust_n).max() < 1e-9
        assert ep.thrust_effort_ns < 1e-9
        assert ep.cost == pytest.approx(19.0 * StepTask(dof=dof).step_size, rel=1e-12)  # the unanswered step


def test_neutral_vehicle_with_zero_reference_stays_at_rest_under_control():
    plant = PlantConfig(current_mps=(0.0, 0.0, 0.0), vehicle=VehicleParams(volume_m3=NEUTRAL_VOLUME))
    ep = simulate(MANUAL_GAINS, StepTask(dof="z", amplitude=0.0), plant, record_trail=True)
    assert np.abs(ep.trail.measurement).max() < 1e-9 and ep.cost < 1e-9


def test_attitude_stays_finite_in_a_long_aggressive_episode():
    g = np.full(18, 5.0)
    g[:9] = 1e4
    ep = simulate(g, StepTask(dof="roll", amplitude=170.0, duration_s=60.0), record_trail=True)
    assert np.all(np.isfinite(ep.trail.measurement))
    ang = ep.trail.measurement[:, 3:]
    assert np.abs(ang[:, [0, 2]]).max() <= 180.0 and np.abs(ang[:, 1]).max() <= 90.0
