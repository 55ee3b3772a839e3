"""One integration step of the plant: RK4 for the vehicle, the exact solution for the thruster lag.

The model: docs/model.md sections 2.4 and 9.3.
"""

from __future__ import annotations

import numba as nb

from uuv_envs.kernel.kinetics import vehicle_derivatives
from uuv_envs.kernel.layout import INLINE, N_VEHICLE, P_BMAT, P_NTHR, X_THRUST

__all__ = ["generalised_force", "plant_step"]


@nb.njit(**INLINE)
def generalised_force(p, f, tau):
    """``tau = B f``: thruster forces (n,) to body forces and moments (6,), docs/model.md section 2.4."""
    n = int(p[P_NTHR])
    for r in range(6):
        acc = 0.0
        for j in range(n):
            acc += p[P_BMAT + r * n + j] * f[j]
        tau[r] = acc


@nb.njit(**INLINE)
def plant_step(x, p, held, tau_h, tau_f, dt, lag, k1, k2, k3, k4, xt, tau_s):
    """Advance the plant state ``x`` (vehicle and thrusters) in place over one step of ``dt`` s.

    The thrusters are linear with a held command, so they are advanced exactly:
    ``f(t + s) = held + (f(t) - held) exp(-s / tau)``, and so is their generalised force
    ``tau_f = B f`` towards ``tau_h = B held``; the vehicle sees the exact force at the stages
    of one classical Runge-Kutta step. ``lag = [exp(-dt / 2 tau), exp(-dt / tau)]``. The
    controller's states are not part of ``x``: they do not act on the plant within a step.
    ``k1 .. k4``, ``xt`` (length >= 13) and ``tau_s`` (6) are work buffers.
    """
    n = int(p[P_NTHR])
    e_half = lag[0]
    e_full = lag[1]
    for r in range(6):
        tau_s[r] = tau_f[r]
    vehicle_derivatives(x, p, tau_s, k1)
    for i in range(N_VEHICLE):
        xt[i] = x[i] + 0.5 * dt * k1[i]
    for r in range(6):
        tau_s[r] = tau_h[r] + (tau_f[r] - tau_h[r]) * e_half
    vehicle_derivatives(xt, p, tau_s, k2)
    for i in range(N_VEHICLE):
        xt[i] = x[i] + 0.5 * dt * k2[i]
    vehicle_derivatives(xt, p, tau_s, k3)
    for i in range(N_VEHICLE):
        xt[i] = x[i] + dt * k3[i]
    for r in range(6):
        tau_f[r] = tau_h[r] + (tau_f[r] - tau_h[r]) * e_full
    vehicle_derivatives(xt, p, tau_f, k4)
    h6 = dt / 6.0
    for i in range(N_VEHICLE):
        x[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    for j in range(n):
        x[X_THRUST + j] = held[j] + (x[X_THRUST + j] - held[j]) * e_full
