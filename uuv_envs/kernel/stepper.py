"""The plant advanced by an outside controller: held thrust commands over one frame, and what an IMU reads.

The episode driver (:mod:`~uuv_envs.kernel.episode`) closes its own loops; an outside flight
controller (ArduSub's SITL through the JSON bridge, :mod:`uuv_envs.ardusub.json_bridge`) instead
sends thrust commands frame by frame. :func:`advance` integrates the same plant
(:func:`~uuv_envs.kernel.integration.plant_step`, the one copy of the physics) over one frame with
the commands held, and returns the body-axes specific force an accelerometer at the origin reads
(docs/ardusub.md section 5).

:func:`advance` is an entry point from Python like the episode kernels, and cached on disk like
them: a closure over the kernel's source hash (:data:`~uuv_envs.kernel.episode.SOURCE_KEY`, so any
edit in the package compiles afresh) with a qualified name, hence cache files, of its own. Uncached,
every process that ran the bridge compiled it (about 30 s).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uuv_envs.kernel.episode import SOURCE_KEY
from uuv_envs.kernel.integration import generalised_force, plant_step
from uuv_envs.kernel.kinematics import rotation
from uuv_envs.kernel.kinetics import vehicle_derivatives
from uuv_envs.kernel.layout import JIT, N_VEHICLE, P_INV_TAU, P_NTHR, X_THRUST

__all__ = ["advance"]


def _make_advance(source_key: int):
    """The compiled :func:`advance`, cached under the kernel's source hash ``source_key`` (module docstring)."""

    def advance(x, p, held, frame_s, dt, gravity, out):
        """Advance the plant ``x`` in place over ``frame_s`` s in RK4 steps of at most ``dt`` s, thrusts held.

        Parameters
        ----------
        x : ndarray, shape (13 + n,)
            Plant state (:mod:`~uuv_envs.kernel.layout`): eta, nu and the thrusters' forces.
        p : ndarray
            Packed plant (:func:`~uuv_envs.kernel.packing.pack_plant`).
        held : ndarray, shape (n,)
            The thrusters' commands over the frame, N.
        frame_s : float
            Length of the frame, s (> 0).
        dt : float
            Largest integration step, s; the frame is cut into ``ceil(frame_s / dt)`` equal steps.
        gravity : float
            The accelerometer's gravity, m/s^2.
        out : ndarray, shape (6,)
            Receives the specific force in body axes at the frame's end, m/s^2 (at rest, level:
            ``[0, 0, -gravity]``), then the body rates p, q, r, rad/s.

        Returns False if the state is no longer finite.
        """
        if source_key < 0:  # never: the key only has to be part of the closure
            return False
        n = int(p[P_NTHR])
        steps = max(1, int(math.ceil(frame_s / dt - 1e-9)))
        h = frame_s / steps
        lag = np.empty(2)
        lag[0] = math.exp(-0.5 * h * p[P_INV_TAU])  # the thrusters' first-order lag over a step
        lag[1] = math.exp(-h * p[P_INV_TAU])
        m = x.shape[0]
        k1 = np.empty(m)
        k2 = np.empty(m)
        k3 = np.empty(m)
        k4 = np.empty(m)
        xt = np.empty(m)
        tau_s = np.empty(6)
        tau_f = np.empty(6)
        tau_h = np.empty(6)
        generalised_force(p, x[X_THRUST : X_THRUST + n], tau_f)
        generalised_force(p, held, tau_h)
        for _ in range(steps):
            plant_step(x, p, held, tau_h, tau_f, h, lag, k1, k2, k3, k4, xt, tau_s)
        generalised_force(p, x[X_THRUST : X_THRUST + n], tau_f)
        vehicle_derivatives(x, p, tau_f, k1)
        q0, q1, q2, q3 = x[3], x[4], x[5], x[6]
        u, v, w, pr, qr, rr = x[7], x[8], x[9], x[10], x[11], x[12]
        # gravity in body axes: R^T [0, 0, g], the last row of R times g
        r = rotation(q0, q1, q2, q3, 1.0)
        gx = r[6] * gravity
        gy = r[7] * gravity
        gz = r[8] * gravity
        out[0] = k1[7] + qr * w - rr * v - gx
        out[1] = k1[8] + rr * u - pr * w - gy
        out[2] = k1[9] + pr * v - qr * u - gz
        out[3] = pr
        out[4] = qr
        out[5] = rr
        ok = True
        for i in range(N_VEHICLE):
            if not math.isfinite(x[i]):
                ok = False
        return ok

    advance.__qualname__ = f"advance_{source_key:015x}"  # cache files of its own, per source hash
    return nb.njit(**JIT)(advance)


advance = _make_advance(SOURCE_KEY)
