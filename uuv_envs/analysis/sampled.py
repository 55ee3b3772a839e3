"""The linear model closed by the kernel's own sampled controller: exact discretisation.

The continuous model of :func:`~uuv_envs.analysis.linearize` approximates the 400 Hz hold and the
command delay by a Pade term and the PID in continuous time. That misses one effect that matters
for the original's derivative on the error: the sampled derivative filter delivers a kick impulse
``N T / (1 - exp(-N T)) = 1.13`` times the continuous one (``N T = 0.25``). Here the linear plant
(vehicle Jacobians and thruster lag) is discretised exactly with a zero-order hold at the control
period, and the loop is closed sample by sample as :mod:`uuv_envs.kernel.episode` does: the PID
states advanced with the kernel's Hermite weights (:func:`uuv_envs.kernel.control.pid_weights`),
the command formed at each sample from the attitude (``v = G_u u + G_x x``), allocated, and held
one extra sample when the plant has the command delay. Saturation is not modelled (linear);
:func:`saturation_free_amplitude` gives the largest step for which the linear loop's thruster
commands stay inside the limits.

Measured against the compiled simulation (manual gains, step at 60 s once the integrators hold the
trim, IAE of the stepped loop; ``tests/uuv_envs/analysis/test_sampled.py``): the saturation-free
steps are 0.288 %, 0.267 %, 0.470 % of the paper's 3 m for x, y, z (the derivative kick
``(kp + N kd) a`` binds) and 73 %, 38 %, 30 % of its 5 deg for roll, pitch, yaw. At 90 % of them
(positions) and at 1 % (attitude) the linear IAE is within -0.11, +0.61, +0.16, +0.04, +0.04,
+0.02 % of the compiled one; at 1 % the positions saturate and differ by -5.2, +19.4,
+12.6 %. With the step at 1 s the vehicle is not yet at the trim (yaw -5.5 % at 1 %).
"""

from __future__ import annotations

import numpy as np

from uuv_envs.analysis.linearize import Linearization
from uuv_envs.analysis.lti import zoh
from uuv_envs.gains import DOFS, GAIN_LABELS
from uuv_envs.kernel.control import pid_weights
from uuv_envs.params import PlantConfig
from uuv_envs.validation import as_gain_array, check_choice, check_real

__all__ = ["sampled_step_response", "saturation_free_amplitude"]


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
    g, dof, amp = _check(gains, dof, amplitude, "sampled_step_response")
    t, ref, y, _ = _closed_loop(lin, g, dof, amp, plant, t_step_s, duration_s)
    return t, ref, y


def _check(gains: object, dof: object, amplitude: object, owner: str) -> tuple[np.ndarray, str, float]:
    g = as_gain_array(gains, GAIN_LABELS, owner, name="gains")
    return g, check_choice(dof, "dof", owner, DOFS), check_real(amplitude, "amplitude", owner)


def saturation_free_amplitude(
    lin: Linearization,
    gains: object,
    dof: str,
    *,
    plant: PlantConfig | None = None,
    t_step_s: float = 1.0,
    duration_s: float = 20.0,
) -> float:
    """Largest step of ``dof`` (m or deg) for which no thruster command of the linear closed loop
    leaves the saturation limits.

    The sampled closed loop is linear, so the held thruster commands are ``f_trim + a c_k`` for a
    step of size ``a`` with ``c_k`` those of a unit step: the largest ``a`` keeps every
    ``f_trim + a c_k`` (either sign of ``a``) within ``[min_thrust_n, max_thrust_n]``. The
    derivative kick of the step (``(kp + N kd) a`` on the sample after the step, the original's
    derivative on the error) is what usually binds. Below this size the plant is linear in the
    step up to its smooth nonlinearities (the quadratic damping, the rotations), so the linear
    model should predict the compiled simulation there; above it, no linear model can.

    Parameters
    ----------
    lin, gains, dof, plant, t_step_s, duration_s
        As :func:`sampled_step_response`.

    Returns
    -------
    float
        The step size, m (x, y, z) or deg (roll, pitch, yaw); ``inf`` if the step moves no command.
    """
    plant = PlantConfig() if plant is None else plant
    g, dof, _ = _check(gains, dof, 1.0, "saturation_free_amplitude")
    _, _, _, cmd = _closed_loop(lin, g, dof, 1.0, plant, t_step_s, duration_s)
    th = plant.thrusters
    f0 = np.asarray(lin.trim.thrust_n, float)
    room_up = th.max_thrust_n - f0  # both signs of the step: |c| against the smaller headroom
    room_dn = f0 - th.min_thrust_n
    room = np.minimum(room_up, room_dn)
    c = np.abs(cmd).max(axis=0)
    with np.errstate(divide="ignore"):
        return float(np.min(np.where(c > 0.0, room / np.where(c > 0.0, c, 1.0), np.inf)))


def _closed_loop(
    lin: Linearization,
    gains: np.ndarray,
    dof: str,
    amplitude: float,
    plant: PlantConfig,
    t_step_s: float,
    duration_s: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The sampled closed loop: times, references, output deviations and held thruster commands
    (deviations from the trim thrusts, N, shape (n, n_thrusters))."""
    g = gains.reshape(6, 3)
    i_dof = DOFS.index(dof)
    amp = amplitude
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
    phi, gam = zoh(a, b, dt)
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
    ts, refs, ys, cmds = [], [], [], []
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
        cmds.append(held)
        x = phi @ x + gam @ held
    cmds.append(stored if plant.command_delay else cmd)
    return np.array(ts), np.array(refs), np.array(ys), np.array(cmds)
