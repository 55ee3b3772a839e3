"""The controller: six parallel PIDs with a filtered derivative, and thrust allocation (docs/model.md sections 2.2, 2.3 and 9.2).

The PIDs act on the error ``e = r - y`` in m (x, y, z) and deg (roll, pitch, yaw):
``u = kp e + ki I + N (kd e - F)`` with ``I' = e`` and the filter ``F' = N (kd e - F)``. Their
states live in the controller state ``c`` (:mod:`uuv_envs.kernel.layout`), apart from the plant.
The force part of ``u`` is rotated into body axes with R(q)^T and allocated with pinv(B).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uuv_envs.kernel.kinematics import rotation
from uuv_envs.kernel.layout import C_FILTER, C_INTEG, INLINE, P_BMAT, P_DER_MEAS, P_FMAX, P_FMIN, P_ILIM, P_NFILT, P_NTHR

__all__ = ["pid_weights", "pid_step", "control_sample"]


def pid_weights(rate: float, dt: float) -> np.ndarray:
    """Hermite quadrature weights that advance the PID states over one step of ``dt`` s.

    With the error ``e`` and its rate known at both ends of the step, its cubic Hermite
    interpolant integrates exactly:

    * integrator ``I' = e``: ``dI = dt/2 (e0 + e1) + dt^2/12 (de0 - de1)``;
    * derivative filter ``F' = rate (v - F)``: ``F1 = E F0 + a0 v0 + a1 v1 + b0 dv0 + b1 dv1`` with
      ``E = exp(-rate dt)`` (exact for the fast filter pole, N dt = 0.25 at the default step).

    Parameters
    ----------
    rate : float
        Derivative-filter rate N, 1/s.
    dt : float
        Integration step, s.

    Returns
    -------
    ndarray, shape (5,)
        ``[E, a0, a1, b0, b1]``.
    """
    from scipy.integrate import quad

    basis = (
        lambda tau: 2 * tau**3 - 3 * tau**2 + 1,  # e0
        lambda tau: -2 * tau**3 + 3 * tau**2,  # e1
        lambda tau: dt * (tau**3 - 2 * tau**2 + tau),  # de0
        lambda tau: dt * (tau**3 - tau**2),  # de1
    )
    w = [
        quad(lambda s, b=b: rate * math.exp(-rate * (dt - s)) * b(s / dt), 0.0, dt, epsabs=0.0, epsrel=1e-13)[0]
        for b in basis
    ]
    return np.array([math.exp(-rate * dt), *w])


@nb.njit(**INLINE)
def pid_step(c, gains, p, fw, dt, e0, de0, e1, de1, y0, dy0, y1, dy1):
    """Advance the controller state ``c`` (integrators and filters) over one step (docs/model.md section 2.3).

    ``e0, de0`` are the error and its rate at the start of the step (with the reference in
    effect over the step), ``e1, de1`` at its end; ``y*`` and ``dy*`` the outputs for a
    derivative on the measurement. ``fw`` are the weights of :func:`pid_weights`. The
    integrators are clamped at ``integrator_limit`` (conditional integration).
    """
    ilim = p[P_ILIM]
    der_meas = p[P_DER_MEAS] != 0.0
    h2 = 0.5 * dt
    h12 = dt * dt / 12.0
    for i in range(6):
        integ = c[C_INTEG + i]
        if not ((integ >= ilim and e0[i] > 0.0) or (integ <= -ilim and e0[i] < 0.0)):
            integ += h2 * (e0[i] + e1[i]) + h12 * (de0[i] - de1[i])
            c[C_INTEG + i] = min(ilim, max(-ilim, integ))
        kd = gains[3 * i + 2]
        if der_meas:
            v0 = -y0[i]
            v1 = -y1[i]
            dv0 = -dy0[i]
            dv1 = -dy1[i]
        else:
            v0 = e0[i]
            v1 = e1[i]
            dv0 = de0[i]
            dv1 = de1[i]
        c[C_FILTER + i] = fw[0] * c[C_FILTER + i] + kd * (fw[1] * v0 + fw[2] * v1 + fw[3] * dv0 + fw[4] * dv1)


@nb.njit(**INLINE)
def control_sample(x, c, gains, p, e, y, cmd):
    """Thruster command of the controller at a sample instant (docs/model.md section 2.2 steps 2-4, 9.2).

    The six parallel PIDs ``u = kp e + ki I + N (kd e - F)`` (``-kd y`` for a derivative on the
    measurement) act on the error ``e``; the force part is rotated into body axes (R(q)^T of
    the plant state ``x``) and allocated with pinv(B). ``cmd`` receives the command already
    saturated to the thruster limits. Returns False if the command is not finite.
    """
    nf = p[P_NFILT]
    der_meas = p[P_DER_MEAS] != 0.0
    I = C_INTEG  # noqa: E741
    F = C_FILTER
    u0 = gains[0] * e[0] + gains[1] * c[I] + nf * (gains[2] * (-y[0] if der_meas else e[0]) - c[F])
    u1 = gains[3] * e[1] + gains[4] * c[I + 1] + nf * (gains[5] * (-y[1] if der_meas else e[1]) - c[F + 1])
    u2 = gains[6] * e[2] + gains[7] * c[I + 2] + nf * (gains[8] * (-y[2] if der_meas else e[2]) - c[F + 2])
    u3 = gains[9] * e[3] + gains[10] * c[I + 3] + nf * (gains[11] * (-y[3] if der_meas else e[3]) - c[F + 3])
    u4 = gains[12] * e[4] + gains[13] * c[I + 4] + nf * (gains[14] * (-y[4] if der_meas else e[4]) - c[F + 4])
    u5 = gains[15] * e[5] + gains[16] * c[I + 5] + nf * (gains[17] * (-y[5] if der_meas else e[5]) - c[F + 5])
    # tau_body[0:3] = R_nb u[0:3] with R_nb = R(q)^T of the unit quaternion (angle2dcm 'XYZ').
    q0 = x[3]
    q1 = x[4]
    q2 = x[5]
    q3 = x[6]
    nq = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation(q0, q1, q2, q3, nq)
    b0 = r00 * u0 + r10 * u1 + r20 * u2
    b1 = r01 * u0 + r11 * u1 + r21 * u2
    b2 = r02 * u0 + r12 * u1 + r22 * u2
    n = int(p[P_NTHR])
    a = P_BMAT + 6 * n
    fmax = p[P_FMAX]
    fmin = p[P_FMIN]
    ok = True
    for j in range(n):
        k = a + 6 * j
        cj = p[k] * b0 + p[k + 1] * b1 + p[k + 2] * b2 + p[k + 3] * u3 + p[k + 4] * u4 + p[k + 5] * u5
        if not math.isfinite(cj):
            ok = False
            cj = 0.0
        cmd[j] = min(fmax, max(fmin, cj))
    return ok
