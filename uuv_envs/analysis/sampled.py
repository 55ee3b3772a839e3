"""The linear model closed by the kernel's own sampled controller: exact discretisation (issue 8.1).

The continuous model of :func:`~uuv_envs.analysis.linearize` approximates the 400 Hz hold and the
command delay by a Pade term and the PID in continuous time. That misses one effect that matters
for the original's derivative on the error: the sampled derivative filter delivers a kick impulse
``N T / (1 - exp(-N T)) = 1.13`` times the continuous one (``N T = 0.25``). Here the linear plant
(vehicle Jacobians and thruster lag) is discretised exactly with a zero-order hold at the control
period, and the loop is closed sample by sample as :mod:`uuv_envs.kernel.episode` does: the PID
states advanced with the kernel's Hermite weights (:func:`uuv_envs.kernel.control.pid_weights`),
the command formed at each sample from the attitude (``v = G_u u + G_x x``), allocated, and held
one extra sample when the plant has the command delay. Saturation is not modelled (linear).
"""

from __future__ import annotations

import numpy as np

from uuv_envs.analysis.linearize import Linearization
from uuv_envs.gains import DOFS, GAIN_LABELS
from uuv_envs.kernel.control import pid_weights
from uuv_envs.params import PlantConfig
from uuv_envs.validation import as_gain_array, check_choice, check_real

__all__ = ["sampled_step_response"]


def _zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    from scipy.linalg import expm

    n, m = a.shape[0], b.shape[1]
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = a * dt
    blk[:n, n:] = b * dt
    e = expm(blk)
    return e[:n, :n], e[:n, n:]


def sampled_step_response(
    lin: Linearization,
    gains: object,
    dof: str,
    amplitude: float,
    *,
    plant: PlantConfig | None = None,
    t_step_s: float = 1.0,
    duration_s: float = 20.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Deviation of the six outputs for a reference step of one loop, at the 400 Hz samples.

    Parameters
    ----------
    lin : Linearization
        From :func:`~uuv_envs.analysis.linearization` (its vehicle and command Jacobians are used).
    gains : array_like, shape (18,)
    dof : str
        The stepped loop.
    amplitude : float
        Step size, m or deg.
    plant : PlantConfig, optional
        The plant ``lin`` was built from (control period, delay, filter rate, thrusters).

    Returns
    -------
    t : ndarray, shape (n,)
        Sample times, s.
    reference : ndarray, shape (n, 6)
        The reference in effect from each sample on (as the kernel's trail records it).
    y : ndarray, shape (n, 6)
        Output deviations from the operating point, m and deg.
    """
    plant = PlantConfig() if plant is None else plant
    g = as_gain_array(gains, GAIN_LABELS, "sampled_step_response", name="gains").reshape(6, 3)
    i_dof = DOFS.index(check_choice(dof, "dof", "sampled_step_response", DOFS))
    amp = check_real(amplitude, "amplitude", "sampled_step_response")
    dt = plant.control_period_s
    a_v, b_v, c_v = lin.vehicle_jacobians
    g_u, g_x = lin.command_jacobians
    th = plant.thrusters
    n = th.n_thrusters
    inv_tau = 1.0 / th.time_constant_s
    # continuous plant: states [x_v (12), f (n)], input the held thruster command (n)
    a = np.zeros((12 + n, 12 + n))
    a[:12, :12] = a_v
    a[:12, 12:] = b_v @ th.plant_matrix
    a[12:, 12:] = -inv_tau * np.eye(n)
    b = np.zeros((12 + n, n))
    b[12:, :] = inv_tau * np.eye(n)
    c = np.zeros((6, 12 + n))
    c[:, :12] = c_v
    cdot = c @ a  # output rates (the outputs do not depend on the input directly)
    phi, gam = _zoh(a, b, dt)
    alloc = th.allocation_matrix
    fw = pid_weights(plant.derivative_filter_rate, dt)
    nf = plant.derivative_filter_rate
    kp, ki, kd = g[:, 0], g[:, 1], g[:, 2]
    steps = int(round(duration_s / dt))
    kstep = int(round(t_step_s / dt))
    x = np.zeros(12 + n)
    integ = np.zeros(6)
    filt = np.zeros(6)
    stored = np.zeros(n)
    ref = np.zeros(6)
    ts, refs, ys = [], [], []
    e0 = de0 = None
    for k in range(steps + 1):
        y = c @ x
        dy = cdot @ x
        if k > 0:  # close the PID states over the step just integrated (old reference)
            e1 = ref - y
            de1 = -dy
            integ += 0.5 * dt * (e0 + e1) + dt * dt / 12.0 * (de0 - de1)
            filt = fw[0] * filt + kd * (fw[1] * e0 + fw[2] * e1 + fw[3] * de0 + fw[4] * de1)
        if k == kstep:
            ref = ref.copy()
            ref[i_dof] = amp
        ts.append(k * dt)
        refs.append(ref.copy())
        ys.append(y)
        if k == steps:
            break
        e0 = ref - y
        de0 = -dy
        u = kp * e0 + ki * integ + nf * (kd * e0 - filt)
        cmd = alloc @ (g_u @ u + g_x @ x[:12])
        if plant.command_delay:
            held, stored = stored, cmd
        else:
            held = cmd
        x = phi @ x + gam @ held
    return np.array(ts), np.array(refs), np.array(ys)
