"""One integration step (uuv_envs.kernel.integration): RK4 with the exact thruster lag.
"""

from __future__ import annotations

import math

import numpy as np

from tests.uuv_envs.kernel.helpers import pack, state
from uuv_envs import PlantConfig
from uuv_envs.kernel import integration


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
