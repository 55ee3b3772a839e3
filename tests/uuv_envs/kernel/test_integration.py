"""One integration step (uuv_envs.kernel.integration): RK4 with the exact thruster lag.

``vehicle_derivatives`` returns M^-1 f; multiplying by the mass matrix recovers the generalised
force f = tau + M_A nu_c' - C(nu) nu - D nu_r - g(eta), which is what the checks look at.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from uuv_envs import PlantConfig, VehicleParams
from uuv_envs.kernel import integration, kinetics, pack_plant

DEFAULT = VehicleParams()
NEUTRAL_VOLUME = DEFAULT.mass_kg / DEFAULT.water_density_kgpm3  # weight == buoyancy


def state(q=(1.0, 0.0, 0.0, 0.0), nu=(0.0,) * 6, pos=(0.0, 0.0, 0.0)) -> np.ndarray:
    x = np.zeros(21)
    x[0:3] = pos
    x[3:7] = q
    x[7:13] = nu
    return x


def force(x, plant: PlantConfig, tau=np.zeros(6)) -> np.ndarray:
    """The generalised force f (body axes) at state x."""
    dx = np.zeros(21)
    kinetics.vehicle_derivatives(x, pack(plant), np.asarray(tau, dtype=float), dx)
    return plant.vehicle.mass_matrix @ dx[7:13]


def derivative(x, plant: PlantConfig, tau=np.zeros(6)) -> np.ndarray:
    dx = np.zeros(21)
    kinetics.vehicle_derivatives(x, pack(plant), np.asarray(tau, dtype=float), dx)
    return dx


def random_unit_quaternions(n: int, seed: int) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def rot(q) -> np.ndarray:
    """Body-to-NED rotation of a scalar-first unit quaternion, from scipy (independent of the kernel)."""
    return Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()


# ------------------------------------------------------------------ forces at rest


def pack(plant: PlantConfig) -> np.ndarray:
    """The packed plant vector the kernel reads."""
    return pack_plant(plant)


def _integrate(plant: PlantConfig, held: np.ndarray, seconds: float, dt: float = 2.5e-3) -> tuple[np.ndarray, float, float]:
    p = pack(plant)
    x = state()
    tau_h = np.zeros(6)
    integration.generalised_force(p, held, tau_h)
    tau_f = np.zeros(6)
    tc = plant.thrusters.time_constant_s
    lag = np.array([math.exp(-0.5 * dt / tc), math.exp(-dt / tc)])
    scratch = [np.empty(13) for _ in range(5)]
    tau_s = np.empty(6)
    worst = 0.0
    fastest = 0.0
    for _ in range(int(round(seconds / dt))):
        integration.plant_step(x, p, held, tau_h, tau_f, dt, lag, *scratch, tau_s)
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
    assert np.allclose(x[13:21], held, rtol=1e-12)


def test_thruster_lag_is_first_order():
    plant = PlantConfig()
    held = np.full(8, 10.0)
    tc = plant.thrusters.time_constant_s
    x, _, _ = _integrate(plant, held, 0.25)
    assert np.allclose(x[13:21], 10.0 * (1.0 - math.exp(-0.25 / tc)), rtol=1e-12)
