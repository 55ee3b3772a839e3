"""Kinematics of the vehicle: R(q), the quaternion rate and the measured outputs (docs/model.md sections 2.4 and 2.6).

Fossen's notation: ``eta = [p; q]`` with the NED position ``p`` and the body-to-NED quaternion
``q = [q0, q1, q2, q3]`` (scalar first); ``nu = [nu_1; nu_2]`` with body linear velocity
``[u, v, w]`` (m/s) and angular velocity ``[p, q, r]`` (rad/s). R(q) and the quaternion rate are
written once here and used by the kinetics, the outputs and the controller.
"""

from __future__ import annotations

import math

import numba as nb

from uuv_envs.kernel.layout import INLINE, P_GAMMA, P_ZYX

__all__ = ["RAD2DEG", "rotation", "quaternion_rate", "attitude_angles", "outputs"]

RAD2DEG = 180.0 / math.pi


@nb.njit(**INLINE)
def rotation(q0, q1, q2, q3, nq):
    """The entries ``r00 ... r22`` of R(q), body to NED (Fossen 2.72), for a quaternion of norm^2 ``nq``.

    With ``nq = 1`` this is the polynomial form the kinematics integrate (exact for a unit
    quaternion, and the normalisation feedback keeps ``q`` close to one); with ``nq = q.q`` it is
    the rotation of ``q / |q|``. Division by 1.0 is exact, so both uses share one formula.
    """
    r00 = 1.0 - 2.0 * (q2 * q2 + q3 * q3) / nq
    r01 = 2.0 * (q1 * q2 - q3 * q0) / nq
    r02 = 2.0 * (q1 * q3 + q2 * q0) / nq
    r10 = 2.0 * (q1 * q2 + q3 * q0) / nq
    r11 = 1.0 - 2.0 * (q1 * q1 + q3 * q3) / nq
    r12 = 2.0 * (q2 * q3 - q1 * q0) / nq
    r20 = 2.0 * (q1 * q3 - q2 * q0) / nq
    r21 = 2.0 * (q2 * q3 + q1 * q0) / nq
    r22 = 1.0 - 2.0 * (q1 * q1 + q2 * q2) / nq
    return r00, r01, r02, r10, r11, r12, r20, r21, r22


@nb.njit(**INLINE)
def quaternion_rate(q0, q1, q2, q3, pr, qr, rr, gamma):
    """``q' = T(q) nu_2 / 2 + gamma / 2 (1 - q.q) q`` (Fossen 2.87 with normalisation feedback, docs/model.md section 2.4)."""
    kq = 0.5 * gamma * (1.0 - (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3))
    d0 = 0.5 * (-q1 * pr - q2 * qr - q3 * rr) + kq * q0
    d1 = 0.5 * (q0 * pr - q3 * qr + q2 * rr) + kq * q1
    d2 = 0.5 * (q3 * pr + q0 * qr - q1 * rr) + kq * q2
    d3 = 0.5 * (-q2 * pr + q1 * qr + q0 * rr) + kq * q3
    return d0, d1, d2, d3


@nb.njit(**INLINE)
def attitude_angles(q0, q1, q2, q3, zyx):
    """Roll, pitch, yaw in rad from a (not necessarily unit) quaternion (docs/model.md section 2.6).

    ``zyx = False`` gives the XYZ-sequence angles of MATLAB ``quat2angle(q, 'XYZ')`` that the
    original uses; ``zyx = True`` the usual ZYX Euler angles.
    """
    nq = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3
    if zyx:
        phi = math.atan2(2.0 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3)
        s = -2.0 * (q1 * q3 - q0 * q2) / nq
        psi = math.atan2(2.0 * (q1 * q2 + q0 * q3), q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3)
    else:
        phi = math.atan2(-2.0 * (q2 * q3 - q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3)
        s = 2.0 * (q1 * q3 + q0 * q2) / nq
        psi = math.atan2(-2.0 * (q1 * q2 - q0 * q3), q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3)
    s = min(1.0, max(-1.0, s))
    return phi, math.asin(s), psi


@nb.njit(**INLINE)
def _atan2_rate(a, b, da, db):
    """d/dt atan2(a, b) given da/dt and db/dt."""
    r2 = a * a + b * b
    return (b * da - a * db) / r2 if r2 > 0.0 else 0.0


@nb.njit(**INLINE)
def outputs(x, p, y, ydot):
    """Controlled outputs and their rates at plant state ``x``.

    Writes ``y = [x, y, z (m), roll, pitch, yaw (deg)]`` and ``ydot`` (m/s, deg/s). The angle
    rates are the exact time derivatives of the angle formulas along the quaternion rate of the
    kinematics; the position rate is ``R(q) nu_1``, as the kinematics integrate it.
    """
    q0 = x[3]
    q1 = x[4]
    q2 = x[5]
    q3 = x[6]
    u = x[7]
    v = x[8]
    w = x[9]
    zyx = p[P_ZYX] != 0.0
    nq = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3
    y[0] = x[0]
    y[1] = x[1]
    y[2] = x[2]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation(q0, q1, q2, q3, 1.0)
    ydot[0] = r00 * u + r01 * v + r02 * w
    ydot[1] = r10 * u + r11 * v + r12 * w
    ydot[2] = r20 * u + r21 * v + r22 * w
    d0, d1, d2, d3 = quaternion_rate(q0, q1, q2, q3, x[10], x[11], x[12], p[P_GAMMA])
    dnq = 2.0 * (q0 * d0 + q1 * d1 + q2 * d2 + q3 * d3)
    bphi = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
    dbphi = 2.0 * (q0 * d0 - q1 * d1 - q2 * d2 + q3 * d3)
    bpsi = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    dbpsi = 2.0 * (q0 * d0 + q1 * d1 - q2 * d2 - q3 * d3)
    if zyx:
        aphi = 2.0 * (q2 * q3 + q0 * q1)
        daphi = 2.0 * (d2 * q3 + q2 * d3 + d0 * q1 + q0 * d1)
        num = -2.0 * (q1 * q3 - q0 * q2)
        dnum = -2.0 * (d1 * q3 + q1 * d3 - d0 * q2 - q0 * d2)
        apsi = 2.0 * (q1 * q2 + q0 * q3)
        dapsi = 2.0 * (d1 * q2 + q1 * d2 + d0 * q3 + q0 * d3)
    else:
        aphi = -2.0 * (q2 * q3 - q0 * q1)
        daphi = -2.0 * (d2 * q3 + q2 * d3 - d0 * q1 - q0 * d1)
        num = 2.0 * (q1 * q3 + q0 * q2)
        dnum = 2.0 * (d1 * q3 + q1 * d3 + d0 * q2 + q0 * d2)
        apsi = -2.0 * (q1 * q2 - q0 * q3)
        dapsi = -2.0 * (d1 * q2 + q1 * d2 - d0 * q3 - q0 * d3)
    sn = min(1.0, max(-1.0, num / nq))
    cth2 = 1.0 - sn * sn
    y[3] = math.atan2(aphi, bphi) * RAD2DEG
    y[4] = math.asin(sn) * RAD2DEG
    y[5] = math.atan2(apsi, bpsi) * RAD2DEG
    ydot[3] = _atan2_rate(aphi, bphi, daphi, dbphi) * RAD2DEG
    ydot[4] = ((dnum * nq - num * dnq) / (nq * nq)) / math.sqrt(cth2) * RAD2DEG if cth2 > 0.0 else 0.0
    ydot[5] = _atan2_rate(apsi, bpsi, dapsi, dbpsi) * RAD2DEG
