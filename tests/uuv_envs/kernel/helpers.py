"""Shared helpers of the kernel tests: states, forces from the compiled right-hand side, rotations.

``derivative`` calls the kernel's own ``vehicle_derivatives``, which returns M^-1 f; ``force``
multiplies by the mass matrix to recover the generalised force f = tau + M_A nu_c' - C(nu) nu -
D nu_r - g(eta). ``rot`` is scipy's rotation, independent of the kernel.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from uuv_envs import PlantConfig, VehicleParams
from uuv_envs.kernel import kinetics, pack_plant

__all__ = ["DEFAULT", "NEUTRAL_VOLUME", "state", "force", "derivative", "random_unit_quaternions", "rot", "pack"]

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
