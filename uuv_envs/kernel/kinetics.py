"""Kinetics of the vehicle: M nu' = tau + M_A nu_c' - C_RB(nu) nu - C_A(nu_r) nu_r - D(nu_r) nu_r - g(eta).

Fossen (2011) notation and equations: C_RB (3.57), C_A (6.43), diagonal linear plus quadratic
damping on the relative velocity nu_r = nu - nu_c, restoring forces g(eta) (4.6), as the
original model writes them (docs/model.md sections 2.4 and 9.3), quirks included where :class:`PlantConfig` asks
(docs/model.md sections 7.1, 7.2 and 7.3). Frames and units: :mod:`uuv_envs.params`.
"""

from __future__ import annotations

import math

import numba as nb

from uuv_envs.kernel.kinematics import quaternion_rate, rotation
from uuv_envs.kernel.layout import (
    INLINE,
    P_CUR,
    P_CUR_NED,
    P_CURDER_EXACT,
    P_DL,
    P_DQ,
    P_GAMMA,
    P_H,
    P_IB,
    P_MA,
    P_MASS,
    P_MINV,
    P_REST_EXACT,
    P_RG,
    P_WB,
)

__all__ = ["vehicle_derivatives"]


@nb.njit(**INLINE)
def vehicle_derivatives(x, p, tau, dx):
    """Time derivative of the vehicle states eta and nu (docs/model.md sections 2.4 and 9.3), into ``dx[0:13]``.

    Parameters
    ----------
    x : ndarray, shape (>= 13,)
        Plant state (:mod:`uuv_envs.kernel.layout`); only ``x[0:13]`` is read.
    p : ndarray
        Packed plant parameters.
    tau : ndarray, shape (6,)
        Generalised thruster force B f in body axes, N and N m.
    dx : ndarray, shape (>= 13,)
        Output; only ``dx[0:13]`` is written.
    """
    q0 = x[3]
    q1 = x[4]
    q2 = x[5]
    q3 = x[6]
    u = x[7]
    v = x[8]
    w = x[9]
    pr = x[10]
    qr = x[11]
    rr = x[12]
    nq = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3

    # --- kinematics (docs/model.md section 2.4): p' = R(q) nu_1, q' = T(q) nu_2 / 2 + gamma/2 (1 - q.q) q.
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation(q0, q1, q2, q3, 1.0)
    dx[0] = r00 * u + r01 * v + r02 * w
    dx[1] = r10 * u + r11 * v + r12 * w
    dx[2] = r20 * u + r21 * v + r22 * w
    dx[3], dx[4], dx[5], dx[6] = quaternion_rate(q0, q1, q2, q3, pr, qr, rr, p[P_GAMMA])

    # --- current in body axes and its "derivative" term (docs/model.md section 2.4 kinetics, 7.1, 7.2).
    c0 = p[P_CUR]
    c1 = p[P_CUR + 1]
    c2 = p[P_CUR + 2]
    if p[P_CUR_NED] != 0.0:  # world-fixed current: nu_c^b = R(q)^T v_c^n
        b0 = (r00 * c0 + r10 * c1 + r20 * c2) / nq
        b1 = (r01 * c0 + r11 * c1 + r21 * c2) / nq
        b2 = (r02 * c0 + r12 * c1 + r22 * c2) / nq
        c0 = b0
        c1 = b1
        c2 = b2
    if p[P_CURDER_EXACT] != 0.0:
        if p[P_CUR_NED] != 0.0:  # d/dt nu_c^b = -w x nu_c^b
            dc0 = -(qr * c2 - rr * c1)
            dc1 = -(rr * c0 - pr * c2)
            dc2 = -(pr * c1 - qr * c0)
        else:
            dc0 = 0.0
            dc1 = 0.0
            dc2 = 0.0
    else:  # the original: S~ = [[0, -r, q], [r, 0, -w], [-q, w, 0]] times nu_c
        dc0 = -rr * c1 + qr * c2
        dc1 = rr * c0 - w * c2
        dc2 = -qr * c0 + w * c1
    ur = u - c0
    vr = v - c1
    wr = w - c2

    # --- Coriolis (Fossen 3.57, 6.43): C_RB(nu) nu and C_A(nu_r) nu_r.
    m = p[P_MASS]
    xg = p[P_RG]
    yg = p[P_RG + 1]
    zg = p[P_RG + 2]
    # nu_2 x nu_1
    wv0 = qr * w - rr * v
    wv1 = rr * u - pr * w
    wv2 = pr * v - qr * u
    # r_g x nu_2, then nu_2 x (r_g x nu_2)
    rw0 = yg * rr - zg * qr
    rw1 = zg * pr - xg * rr
    rw2 = xg * qr - yg * pr
    wrw0 = qr * rw2 - rr * rw1
    wrw1 = rr * rw0 - pr * rw2
    wrw2 = pr * rw1 - qr * rw0
    # r_g x (nu_2 x nu_1)
    rwv0 = yg * wv2 - zg * wv1
    rwv1 = zg * wv0 - xg * wv2
    rwv2 = xg * wv1 - yg * wv0
    # (I_b nu_2) x nu_2
    ib0 = p[P_IB] * pr
    ib1 = p[P_IB + 1] * qr
    ib2 = p[P_IB + 2] * rr
    iw0 = ib1 * rr - ib2 * qr
    iw1 = ib2 * pr - ib0 * rr
    iw2 = ib0 * qr - ib1 * pr
    crb0 = m * (wv0 - wrw0)
    crb1 = m * (wv1 - wrw1)
    crb2 = m * (wv2 - wrw2)
    crb3 = m * rwv0 - iw0
    crb4 = m * rwv1 - iw1
    crb5 = m * rwv2 - iw2
    # [a1; a2] = M_A nu_r; C_A nu_r = [-a1 x nu_2; -a1 x nu_r1 - a2 x nu_2]
    a0 = p[P_MA] * ur
    a1 = p[P_MA + 1] * vr
    a2 = p[P_MA + 2] * wr
    a3 = p[P_MA + 3] * pr
    a4 = p[P_MA + 4] * qr
    a5 = p[P_MA + 5] * rr
    ca0 = -(a1 * rr - a2 * qr)
    ca1 = -(a2 * pr - a0 * rr)
    ca2 = -(a0 * qr - a1 * pr)
    ca3 = -(a1 * wr - a2 * vr) - (a4 * rr - a5 * qr)
    ca4 = -(a2 * ur - a0 * wr) - (a5 * pr - a3 * rr)
    ca5 = -(a0 * vr - a1 * ur) - (a3 * qr - a4 * pr)

    # --- damping D(nu_r) nu_r, diagonal linear + quadratic.
    e0 = (p[P_DL] + p[P_DQ] * abs(ur)) * ur
    e1 = (p[P_DL + 1] + p[P_DQ + 1] * abs(vr)) * vr
    e2 = (p[P_DL + 2] + p[P_DQ + 2] * abs(wr)) * wr
    e3 = (p[P_DL + 3] + p[P_DQ + 3] * abs(pr)) * pr
    e4 = (p[P_DL + 4] + p[P_DQ + 4] * abs(qr)) * qr
    e5 = (p[P_DL + 5] + p[P_DQ + 5] * abs(rr)) * rr

    # --- restoring forces -g(eta) (docs/model.md section 2.4): rotate NED z into body axes with conj(q)/|q|.
    # with s = conj(q)/|q|: s_i s_j = +-q_i q_j / |q|^2
    inv_nrm = 1.0 / math.sqrt(nq)
    inv_nq = inv_nrm * inv_nrm
    qv2 = q1 * q1 + q2 * q2 + q3 * q3
    if p[P_REST_EXACT] != 0.0:
        sc = (q0 * q0 - qv2) * inv_nq
    else:  # the original's (q0 - |qv|) in place of (q0^2 - |qv|^2), docs/model.md section 7.3
        sc = (q0 - math.sqrt(qv2)) * inv_nrm
    gb0 = 2.0 * (q1 * q3 - q0 * q2) * inv_nq
    gb1 = 2.0 * (q2 * q3 + q0 * q1) * inv_nq
    gb2 = sc + 2.0 * q3 * q3 * inv_nq
    wb = p[P_WB]
    hx = p[P_H]
    hy = p[P_H + 1]
    hz = p[P_H + 2]
    g0 = wb * gb0
    g1 = wb * gb1
    g2 = wb * gb2
    g3 = hy * gb2 - hz * gb1
    g4 = hz * gb0 - hx * gb2
    g5 = hx * gb1 - hy * gb0

    # --- nu' = M^-1 [tau + M_A nu_c' - C_RB nu - C_A nu_r - D nu_r - g]
    f0 = tau[0] + p[P_MA] * dc0 - crb0 - ca0 - e0 + g0
    f1 = tau[1] + p[P_MA + 1] * dc1 - crb1 - ca1 - e1 + g1
    f2 = tau[2] + p[P_MA + 2] * dc2 - crb2 - ca2 - e2 + g2
    f3 = tau[3] - crb3 - ca3 - e3 + g3
    f4 = tau[4] - crb4 - ca4 - e4 + g4
    f5 = tau[5] - crb5 - ca5 - e5 + g5
    for i in range(6):
        b = P_MINV + 6 * i
        dx[7 + i] = p[b] * f0 + p[b + 1] * f1 + p[b + 2] * f2 + p[b + 3] * f3 + p[b + 4] * f4 + p[b + 5] * f5
