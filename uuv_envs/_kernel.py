"""The compiled physics and episode kernel: the only copy of the plant in the package.

Everything that simulates (the environments, the vector environment, the tuners, the
benchmarks) calls :func:`run_episode` or :func:`run_batch`. The plant is written in Fossen's
notation (eta, nu, tau, M_RB, M_A, C_RB, C_A, D, g) with the SPEC section it implements.

Frames and units are those of :mod:`uuv_envs.params`. The kernel reads three flat float64
vectors built in Python (``pack_plant``, ``pack_task``) so that numba compiles one function
for every configuration; the index constants below give their layout.

State vector ``x`` (SPEC 9.1), length ``25 + n_thrusters``:

====== ================================================================
0:3    eta_1 = [x, y, z], NED position, m
3:7    q = [q0, q1, q2, q3], body-to-NED unit quaternion (scalar first)
7:13   nu = [u, v, w, p, q, r], body velocity, m/s and rad/s
13:19  PID integrator states I, m s or deg s
19:25  PID derivative-filter states F (filter output), N or N m
25:    thrust states, N
====== ================================================================
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba as nb
import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from uuv_envs.params import PlantConfig
    from uuv_envs.tasks import Task

RAD2DEG = 180.0 / math.pi

# ---------------------------------------------------------------- packed plant layout
P_MASS = 0
P_IB = 1  # 3: principal inertia
P_RG = 4  # 3: centre of gravity
P_MA = 7  # 6: added-mass diagonal
P_DL = 13  # 6: linear damping
P_DQ = 19  # 6: quadratic damping
P_WB = 25  # W + B, N
P_H = 26  # 3: W r_g + B r_b, N m
P_GAMMA = 29
P_FMAX = 30
P_FMIN = 31
P_INV_TAU = 32
P_CUR = 33  # 3: current, m/s
P_CUR_NED = 36  # 1.0 if the current is fixed in NED
P_CURDER_EXACT = 37
P_REST_EXACT = 38
P_NFILT = 39
P_DER_MEAS = 40
P_ILIM = 41
P_ZYX = 42
P_RUN_POS = 43
P_RUN_SPEED = 44
P_NTHR = 45
P_MINV = 46  # 36: (M_RB + M_A)^-1, row-major
P_BMAT = 82  # 6 n: plant effectiveness B, row-major (6, n)
# allocation pinv(B), row-major (n, 6), follows at P_BMAT + 6 n

# ---------------------------------------------------------------- packed task layout
T_MODE = 0  # 0 = step, 1 = square
T_DOF = 1
T_AMP = 2
T_KSTEP = 3  # step time as an integration-step index
T_NSTEPS = 4
T_DT = 5
T_SUB = 6  # integration steps per control period
T_RADIUS = 7
T_FINAL = 8
T_W = 9  # 6: distance / cost weights
T_DELAY = 15
T_CRASH_COST = 16
T_CRASH_LOG = 17
T_FW = 18  # 5: Hermite weights of the PID states (pid_weights)
T_LAG = 23  # 2: exp(-dt / 2 tau), exp(-dt / tau) of the thruster lag
T_NCHK = 25  # waypoint checks per integration step (dense output between samples)
T_SIZE = 26

# ---------------------------------------------------------------- episode output layout
O_COST = 0
O_LOG_COST = 1
O_COMPLETED = 2
O_T_END = 3
O_CRASHED = 4
O_OVERSHOOT = 5
O_RISE = 6
O_SETTLING = 7
O_SSE = 8
O_PEAK = 9
O_EFFORT = 10
O_N_WP = 11
O_PATH_IAE = 12
O_N_REC = 13
O_SIZE = 14

MODE_STEP = 0
MODE_SQUARE = 1
N_STATE_FIXED = 25

_JIT = dict(cache=True, nogil=True, error_model="numpy")  # no fastmath: results must not depend on inlining
# The per-stage functions are inlined into the episode loop at numba-IR level: this removes the
# array reference counting of each call, which otherwise costs as much as the physics.
_INLINE = dict(_JIT, inline="always")


def pack_plant(cfg: PlantConfig) -> np.ndarray:
    """Flatten a :class:`~uuv_envs.params.PlantConfig` into the kernel's parameter vector."""
    v, th = cfg.vehicle, cfg.thrusters
    n = th.n_thrusters
    p = np.zeros(P_BMAT + 12 * n)
    p[P_MASS] = v.mass_kg
    p[P_IB : P_IB + 3] = v.inertia_kgm2
    p[P_RG : P_RG + 3] = v.r_g_m
    p[P_MA : P_MA + 6] = v.added_mass
    p[P_DL : P_DL + 6] = v.linear_damping
    p[P_DQ : P_DQ + 6] = v.quadratic_damping
    p[P_WB] = v.weight_n + v.buoyancy_n
    p[P_H : P_H + 3] = v.weight_n * np.asarray(v.r_g_m) + v.buoyancy_n * np.asarray(v.r_b_m)
    p[P_GAMMA] = v.quaternion_gain
    p[P_FMAX] = th.max_thrust_n
    p[P_FMIN] = th.min_thrust_n
    p[P_INV_TAU] = 1.0 / th.time_constant_s  # kept for users of the packed vector
    p[P_CUR : P_CUR + 3] = cfg.current_mps
    p[P_CUR_NED] = cfg.current_frame == "ned"
    p[P_CURDER_EXACT] = cfg.current_derivative == "exact"
    p[P_REST_EXACT] = cfg.restoring_rotation == "exact"
    p[P_NFILT] = cfg.derivative_filter_hz
    p[P_DER_MEAS] = cfg.derivative_on == "measurement"
    p[P_ILIM] = cfg.integrator_limit
    p[P_ZYX] = cfg.angle_sequence == "zyx"
    p[P_RUN_POS] = cfg.runaway_position_m
    p[P_RUN_SPEED] = cfg.runaway_speed
    p[P_NTHR] = n
    p[P_MINV : P_MINV + 36] = np.linalg.inv(v.mass_matrix).ravel()
    p[P_BMAT : P_BMAT + 6 * n] = th.plant_matrix.ravel()
    p[P_BMAT + 6 * n : P_BMAT + 12 * n] = th.allocation_matrix.ravel()
    p.setflags(write=False)
    return p


def crash_penalty(task: Task, cfg: PlantConfig) -> tuple[float, float]:
    """The finite (cost, log_cost) given to a crashed episode.

    It is twice the largest value any episode that does not crash can reach: every error sample
    of such an episode is bounded by ``runaway_position_m`` plus the largest reference (position)
    or by 180 deg plus the largest reference (angles), so its IAE is below ``bound * duration`` and
    its eTxIAE below ``sum(weights * bounds) * exp(duration)``.
    """
    from uuv_envs.tasks import StepTask

    if isinstance(task, StepTask):
        bound = max(cfg.runaway_position_m, 180.0) + abs(task.step_size)
        cost = 2.0 * bound * task.duration_s
        return cost, math.log(cost)
    wp = np.abs(task.waypoint_array).max(axis=0)
    bounds = np.where(np.arange(6) < 3, cfg.runaway_position_m, 180.0) + wp
    log_cost = task.max_duration_s + math.log(2.0 * float(np.dot(task.distance_weights, bounds)))
    cost = math.exp(log_cost) if log_cost < 709.0 else math.inf
    return cost, log_cost


def pack_task(task: Task, cfg: PlantConfig, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Flatten a task into the kernel's task vector and its (n, 6) waypoint array."""
    from uuv_envs.tasks import StepTask

    sub = int(round(cfg.control_period_s / dt))
    t = np.zeros(T_SIZE)
    t[T_DT] = dt
    t[T_SUB] = sub
    t[T_NSTEPS] = int(round(task.duration_s / dt))
    t[T_DELAY] = cfg.command_delay
    t[T_CRASH_COST], t[T_CRASH_LOG] = crash_penalty(task, cfg)
    t[T_FW : T_FW + 5] = pid_weights(cfg.derivative_filter_hz, dt)
    tau = cfg.thrusters.time_constant_s
    t[T_LAG : T_LAG + 2] = (math.exp(-0.5 * dt / tau), math.exp(-dt / tau))
    if isinstance(task, StepTask):
        t[T_MODE] = MODE_STEP
        t[T_DOF] = task.dof_index
        t[T_AMP] = task.step_size
        t[T_KSTEP] = int(round(task.t_step_s / dt))
        t[T_W + task.dof_index] = 1.0
        wps = np.zeros((1, 6))
    else:
        t[T_MODE] = MODE_SQUARE
        t[T_RADIUS] = task.switch_radius
        t[T_FINAL] = task.final_radius
        t[T_W : T_W + 6] = task.distance_weights
        if task.check_interval_s is not None and task.check_interval_s < dt:
            t[T_NCHK] = int(round(dt / task.check_interval_s))
        else:
            t[T_NCHK] = 1
        wps = task.waypoint_array
    return t, wps


# ==================================================================== the plant
@nb.njit(**_INLINE)
def attitude_angles(q0, q1, q2, q3, zyx):
    """Roll, pitch, yaw in rad from a (not necessarily unit) quaternion (SPEC 2.6).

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


@nb.njit(**_INLINE)
def _atan2_rate(a, b, da, db):
    """d/dt atan2(a, b) given da/dt and db/dt."""
    r2 = a * a + b * b
    return (b * da - a * db) / r2 if r2 > 0.0 else 0.0


@nb.njit(**_INLINE)
def outputs(x, p, y, ydot):
    """Controlled outputs and their rates at state ``x``.

    Writes ``y = [x, y, z (m), roll, pitch, yaw (deg)]`` and ``ydot`` (m/s, deg/s). The angle
    rates are the exact time derivatives of the angle formulas along ``q' `` of the kinematics.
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
    zyx = p[P_ZYX] != 0.0
    nq = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3
    # position and its rate p' = R(q) nu_1 (same formula as the kinematics)
    y[0] = x[0]
    y[1] = x[1]
    y[2] = x[2]
    ydot[0] = (1.0 - 2.0 * (q2 * q2 + q3 * q3)) * u + 2.0 * (q1 * q2 - q3 * q0) * v + 2.0 * (q1 * q3 + q2 * q0) * w
    ydot[1] = 2.0 * (q1 * q2 + q3 * q0) * u + (1.0 - 2.0 * (q1 * q1 + q3 * q3)) * v + 2.0 * (q2 * q3 - q1 * q0) * w
    ydot[2] = 2.0 * (q1 * q3 - q2 * q0) * u + 2.0 * (q2 * q3 + q1 * q0) * v + (1.0 - 2.0 * (q1 * q1 + q2 * q2)) * w
    # quaternion rate of the kinematics
    kq = 0.5 * p[P_GAMMA] * (1.0 - nq)
    d0 = 0.5 * (-q1 * pr - q2 * qr - q3 * rr) + kq * q0
    d1 = 0.5 * (q0 * pr - q3 * qr + q2 * rr) + kq * q1
    d2 = 0.5 * (q3 * pr + q0 * qr - q1 * rr) + kq * q2
    d3 = 0.5 * (-q2 * pr + q1 * qr + q0 * rr) + kq * q3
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


@nb.njit(**_INLINE)
def vehicle_derivatives(x, p, tau, dx):
    """Time derivative of the vehicle states eta and nu (SPEC 2.4, 9.3), into ``dx[0:13]``.

    Parameters
    ----------
    x : ndarray, shape (>= 13,)
        State (see the module docstring); only ``x[0:13]`` is read.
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

    # --- kinematics (SPEC 2.4): p' = R(q) nu_1, q' = T(q) nu_2 / 2 + gamma/2 (1 - q.q) q.
    r00 = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
    r01 = 2.0 * (q1 * q2 - q3 * q0)
    r02 = 2.0 * (q1 * q3 + q2 * q0)
    r10 = 2.0 * (q1 * q2 + q3 * q0)
    r11 = 1.0 - 2.0 * (q1 * q1 + q3 * q3)
    r12 = 2.0 * (q2 * q3 - q1 * q0)
    r20 = 2.0 * (q1 * q3 - q2 * q0)
    r21 = 2.0 * (q2 * q3 + q1 * q0)
    r22 = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
    dx[0] = r00 * u + r01 * v + r02 * w
    dx[1] = r10 * u + r11 * v + r12 * w
    dx[2] = r20 * u + r21 * v + r22 * w
    kq = 0.5 * p[P_GAMMA] * (1.0 - nq)
    dx[3] = 0.5 * (-q1 * pr - q2 * qr - q3 * rr) + kq * q0
    dx[4] = 0.5 * (q0 * pr - q3 * qr + q2 * rr) + kq * q1
    dx[5] = 0.5 * (q3 * pr + q0 * qr - q1 * rr) + kq * q2
    dx[6] = 0.5 * (-q2 * pr + q1 * qr + q0 * rr) + kq * q3

    tX = tau[0]
    tY = tau[1]
    tZ = tau[2]
    tK = tau[3]
    tM = tau[4]
    tN = tau[5]

    # --- current in body axes and its "derivative" term (SPEC 2.4 kinetics, 7.1, 7.2).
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

    # --- restoring forces -g(eta) (SPEC 2.4): rotate NED z into body axes with conj(q)/|q|.
    # with s = conj(q)/|q|: s_i s_j = +-q_i q_j / |q|^2
    inv_nrm = 1.0 / math.sqrt(nq)
    inv_nq = inv_nrm * inv_nrm
    qv2 = q1 * q1 + q2 * q2 + q3 * q3
    if p[P_REST_EXACT] != 0.0:
        sc = (q0 * q0 - qv2) * inv_nq
    else:  # the original's (q0 - |qv|) in place of (q0^2 - |qv|^2), SPEC 7.3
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
    f0 = tX + p[P_MA] * dc0 - crb0 - ca0 - e0 + g0
    f1 = tY + p[P_MA + 1] * dc1 - crb1 - ca1 - e1 + g1
    f2 = tZ + p[P_MA + 2] * dc2 - crb2 - ca2 - e2 + g2
    f3 = tK - crb3 - ca3 - e3 + g3
    f4 = tM - crb4 - ca4 - e4 + g4
    f5 = tN - crb5 - ca5 - e5 + g5
    for i in range(6):
        b = P_MINV + 6 * i
        dx[7 + i] = p[b] * f0 + p[b + 1] * f1 + p[b + 2] * f2 + p[b + 3] * f3 + p[b + 4] * f4 + p[b + 5] * f5


@nb.njit(**_INLINE)
def plant_step(x, p, held, tau_h, tau_f, dt, lag, k1, k2, k3, k4, xt, tau_s):
    """Advance the vehicle and thruster states of ``x`` in place over one step of ``dt`` s.

    The thrusters are linear with a held command, so they are advanced exactly:
    ``f(t + s) = held + (f(t) - held) exp(-s / tau)``, and so is their generalised force
    ``tau_f = B f`` towards ``tau_h = B held``; the vehicle sees the exact force at the stages
    of one classical Runge-Kutta step (SPEC 2.4, 9.3). ``lag = [exp(-dt / 2 tau),
    exp(-dt / tau)]``. The PID states are not touched: they do not act on the plant within a
    step, and :func:`pid_step` advances them from the sampled outputs.
    """
    n = int(p[P_NTHR])
    e_half = lag[0]
    e_full = lag[1]
    for r in range(6):
        tau_s[r] = tau_f[r]
    vehicle_derivatives(x, p, tau_s, k1)
    for i in range(13):
        xt[i] = x[i] + 0.5 * dt * k1[i]
    for r in range(6):
        tau_s[r] = tau_h[r] + (tau_f[r] - tau_h[r]) * e_half
    vehicle_derivatives(xt, p, tau_s, k2)
    for i in range(13):
        xt[i] = x[i] + 0.5 * dt * k2[i]
    vehicle_derivatives(xt, p, tau_s, k3)
    for i in range(13):
        xt[i] = x[i] + dt * k3[i]
    for r in range(6):
        tau_f[r] = tau_h[r] + (tau_f[r] - tau_h[r]) * e_full
    vehicle_derivatives(xt, p, tau_f, k4)
    h6 = dt / 6.0
    for i in range(13):
        x[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    for j in range(n):
        x[25 + j] = held[j] + (x[25 + j] - held[j]) * e_full


@nb.njit(**_INLINE)
def generalised_force(p, f, tau):
    """``tau = B f``: thruster forces (n,) to body forces and moments (6,), SPEC 2.4."""
    n = int(p[P_NTHR])
    for r in range(6):
        acc = 0.0
        for j in range(n):
            acc += p[P_BMAT + r * n + j] * f[j]
        tau[r] = acc


def pid_weights(rate: float, dt: float) -> np.ndarray:
    """Hermite quadrature weights that advance the PID states over one step of ``dt`` s.

    With the error ``e`` and its rate known at both ends of the step, its cubic Hermite
    interpolant integrates exactly:

    * integrator ``I' = e``: ``dI = dt/2 (e0 + e1) + dt^2/12 (de0 - de1)``;
    * derivative filter ``F' = rate (v - F)``: ``F1 = E F0 + a0 v0 + a1 v1 + b0 dv0 + b1 dv1`` with
      ``E = exp(-rate dt)`` (exact for the fast filter pole, N dt = 0.25 at the default step).

    Returns ``[E, a0, a1, b0, b1]``.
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


@nb.njit(**_INLINE)
def pid_step(x, gains, p, fw, dt, e0, de0, e1, de1, y0, dy0, y1, dy1):
    """Advance the six PID integrator and filter states over one step (SPEC 2.3).

    ``e0, de0`` are the error and its rate at the start of the step (with the reference in
    effect over the step), ``e1, de1`` at its end; ``y*`` and ``dy*`` the outputs for a
    derivative on the measurement. ``fw`` are the weights of :func:`pid_weights`.
    """
    ilim = p[P_ILIM]
    der_meas = p[P_DER_MEAS] != 0.0
    h2 = 0.5 * dt
    h12 = dt * dt / 12.0
    for i in range(6):
        integ = x[13 + i]
        if not ((integ >= ilim and e0[i] > 0.0) or (integ <= -ilim and e0[i] < 0.0)):
            integ += h2 * (e0[i] + e1[i]) + h12 * (de0[i] - de1[i])
            x[13 + i] = min(ilim, max(-ilim, integ))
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
        x[19 + i] = fw[0] * x[19 + i] + kd * (fw[1] * v0 + fw[2] * v1 + fw[3] * dv0 + fw[4] * dv1)


@nb.njit(**_INLINE)
def control_sample(x, gains, p, e, y, cmd):
    """Thruster command of the controller at a sample instant (SPEC 2.2 steps 2-4, 9.2).

    The six parallel PIDs ``u = kp e + ki I + N (kd e - F)`` (``-kd y`` for a derivative on the
    measurement) act on the error ``e``; the force part is rotated into body axes (R(q)^T) and
    allocated with pinv(B). ``cmd`` receives the command already saturated to the thruster
    limits. Returns False if the command is not finite.
    """
    nf = p[P_NFILT]
    der_meas = p[P_DER_MEAS] != 0.0
    u0 = gains[0] * e[0] + gains[1] * x[13] + nf * (gains[2] * (-y[0] if der_meas else e[0]) - x[19])
    u1 = gains[3] * e[1] + gains[4] * x[14] + nf * (gains[5] * (-y[1] if der_meas else e[1]) - x[20])
    u2 = gains[6] * e[2] + gains[7] * x[15] + nf * (gains[8] * (-y[2] if der_meas else e[2]) - x[21])
    u3 = gains[9] * e[3] + gains[10] * x[16] + nf * (gains[11] * (-y[3] if der_meas else e[3]) - x[22])
    u4 = gains[12] * e[4] + gains[13] * x[17] + nf * (gains[14] * (-y[4] if der_meas else e[4]) - x[23])
    u5 = gains[15] * e[5] + gains[16] * x[18] + nf * (gains[17] * (-y[5] if der_meas else e[5]) - x[24])
    # tau_body[0:3] = R_nb u[0:3] with R_nb = R(q)^T of the unit quaternion (angle2dcm 'XYZ').
    q0 = x[3]
    q1 = x[4]
    q2 = x[5]
    q3 = x[6]
    nq = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3
    r00 = 1.0 - 2.0 * (q2 * q2 + q3 * q3) / nq
    r01 = 2.0 * (q1 * q2 - q3 * q0) / nq
    r02 = 2.0 * (q1 * q3 + q2 * q0) / nq
    r10 = 2.0 * (q1 * q2 + q3 * q0) / nq
    r11 = 1.0 - 2.0 * (q1 * q1 + q3 * q3) / nq
    r12 = 2.0 * (q2 * q3 - q1 * q0) / nq
    r20 = 2.0 * (q1 * q3 - q2 * q0) / nq
    r21 = 2.0 * (q2 * q3 + q1 * q0) / nq
    r22 = 1.0 - 2.0 * (q1 * q1 + q2 * q2) / nq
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
        c = p[k] * b0 + p[k + 1] * b1 + p[k + 2] * b2 + p[k + 3] * u3 + p[k + 4] * u4 + p[k + 5] * u5
        if not math.isfinite(c):
            ok = False
            c = 0.0
        cmd[j] = min(fmax, max(fmin, c))
    return ok


@nb.njit(**_INLINE)
def dense_event(ref, wts, thr, dt, n_chk, y0, dy0, y1, dy1, ye):
    """First interior check point of a step at which the waypoint distance is <= ``thr``.

    The outputs are interpolated between the samples with the cubic Hermite polynomial of
    their values and rates (the RK4 step's natural dense output) and the distance is checked
    at ``n_chk - 1`` evenly spaced interior points, as the original checked it at every one of
    its 1e-4 s solver steps. Returns the fraction of the step at the event (0 if none) and the
    interpolated outputs there in ``ye``. A cheap bound skips the points when the step stays
    clear of the radius.
    """
    d0 = 0.0
    bnd = 0.0
    for i in range(6):
        di = wts[i] * (ref[i] - y0[i])
        d0 += di * di
        bi = wts[i] * (abs(y1[i] - y0[i]) + (4.0 / 27.0) * dt * (abs(dy0[i]) + abs(dy1[i])))
        bnd += bi * bi
    if math.sqrt(d0) - math.sqrt(bnd) > thr:
        return 0.0
    for j in range(1, n_chk):
        tau = j / n_chk
        t2 = tau * tau
        t3 = t2 * tau
        h00 = 2.0 * t3 - 3.0 * t2 + 1.0
        h01 = -2.0 * t3 + 3.0 * t2
        h10 = (t3 - 2.0 * t2 + tau) * dt
        h11 = (t3 - t2) * dt
        d2 = 0.0
        for i in range(6):
            ye[i] = h00 * y0[i] + h01 * y1[i] + h10 * dy0[i] + h11 * dy1[i]
            di = wts[i] * (ref[i] - ye[i])
            d2 += di * di
        if math.sqrt(d2) <= thr:
            return tau
    return 0.0


# ==================================================================== the episode
@nb.njit(**_JIT)
def run_episode(gains, p, task, waypoints, out, switch_times, rec_t, rec_ref, rec_meas, rec_thrust):
    """Simulate one whole episode and write its cost and metrics into ``out``.

    Event conventions (SPEC 2.2, 2.5, 9): the controller is sampled every ``T_SUB`` integration
    steps (400 Hz) and its command reaches the thrusters one sample later (zero before the
    first); the step reference is on from ``t_step`` for the dynamics, and each trapezoid
    interval of the costs uses the one-sided limits of the reference at its ends (the old value
    on the left of a step or waypoint switch, the new one on the right); waypoint switches are
    checked at every sample and take effect from that sample on; the square episode ends at the
    first sample within ``T_FINAL`` of the last waypoint. eTxIAE is accumulated in log space.

    Parameters
    ----------
    gains : ndarray, shape (18,)
    p : ndarray
        Packed plant (``pack_plant``).
    task : ndarray, shape (T_SIZE,)
        Packed task (``pack_task``).
    waypoints : ndarray, shape (n_wp, 6)
    out : ndarray, shape (O_SIZE,)
        Results, layout ``O_*``.
    switch_times : ndarray, shape (n_wp,)
        Time at which each waypoint was reached, s (``inf`` if never).
    rec_t, rec_ref, rec_meas, rec_thrust : ndarray
        Trail buffers of shape (n_rec,), (n_rec, 6), (n_rec, 6), (n_rec, n) sampled at every
        control instant; pass zero-length arrays to record nothing.
    """
    n = int(p[P_NTHR])
    ns = N_STATE_FIXED + n
    x = np.zeros(ns)
    x[3] = 1.0
    k1 = np.empty(ns)
    k2 = np.empty(ns)
    k3 = np.empty(ns)
    k4 = np.empty(ns)
    xt = np.empty(ns)
    tau_h = np.zeros(6)  # B held
    tau_f = np.zeros(6)  # B f, the thrusters' generalised force
    tau_s = np.empty(6)
    held = np.zeros(n)
    stored = np.zeros(n)
    ref = np.zeros(6)  # reference in effect over the coming step
    y0 = np.zeros(6)  # outputs and rates at the start of the step
    dy0 = np.zeros(6)
    e0 = np.zeros(6)
    de0 = np.zeros(6)
    y1 = np.zeros(6)  # ... and at its end
    dy1 = np.zeros(6)
    e1 = np.zeros(6)
    de1 = np.zeros(6)

    mode = int(task[T_MODE])
    dof = int(task[T_DOF])
    amp = task[T_AMP]
    kstep = int(task[T_KSTEP])
    nsteps = int(task[T_NSTEPS])
    dt = task[T_DT]
    sub = int(task[T_SUB])
    radius = task[T_RADIUS]
    final = task[T_FINAL]
    delay = task[T_DELAY] != 0.0
    wts = task[T_W : T_W + 6]
    fw = task[T_FW : T_FW + 5]
    lag = task[T_LAG : T_LAG + 2]
    n_wp = waypoints.shape[0]
    run_pos = p[P_RUN_POS]
    run_speed = p[P_RUN_SPEED]
    n_rec_max = rec_t.shape[0]
    for j in range(n_wp):
        switch_times[j] = math.inf

    idx = 0  # current waypoint (square)
    if mode == MODE_SQUARE:
        for i in range(6):
            ref[i] = waypoints[0, i]

    iae = 0.0  # integral of sum_i w_i |r_i - y_i|, trapezoid
    lse_shift = 0.0  # eTxIAE / dt = exp(lse_shift) * lse_sum, rescaled every 256 s
    lse_sum = 0.0
    effort = 0.0
    prev_effort = 0.0
    peak = -math.inf  # step metrics, as fractions of the amplitude
    t10 = math.inf
    t90 = math.inf
    t_settle = 0.0
    prev_f = 0.0
    crashed = False
    completed = False
    k_end = nsteps
    t_end = 0.0
    t_ev = 0.0
    s_right = 0.0
    n_rec = 0
    n_chk = int(task[T_NCHK])
    ye = np.zeros(6)

    for k in range(nsteps + 1):
        t = k * dt
        outputs(x, p, y1, dy1)
        if mode == MODE_SQUARE:
            if t - lse_shift > 256.0:
                new_shift = math.floor(t / 256.0) * 256.0
                lse_sum *= math.exp(lse_shift - new_shift)
                lse_shift = new_shift
            ewt = math.exp(t - lse_shift)
        else:
            ewt = 0.0
        eff = 0.0
        for j in range(n):
            eff += abs(x[25 + j])
        event = False  # a waypoint reached inside the step just integrated (square)
        if k > 0:
            # ---- close the step [t_k-1, t_k]: PID states, then the left half of the costs
            for i in range(6):
                e1[i] = ref[i] - y1[i]
                de1[i] = -dy1[i]
            pid_step(x, gains, p, fw, dt, e0, de0, e1, de1, y0, dy0, y1, dy1)
            if mode == MODE_SQUARE and n_chk > 1:
                thr = final if idx == n_wp - 1 else radius
                tau_ev = dense_event(ref, wts, thr, dt, n_chk, y0, dy0, y1, dy1, ye)
                if tau_ev > 0.0:
                    event = True
                    t_ev = t - dt + tau_ev * dt
                    switch_times[idx] = t_ev
            if event and idx == n_wp - 1:
                # the episode ends inside the step: trapezoid over [t_k-1, t_ev] only
                s = 0.0
                for i in range(6):
                    s += wts[i] * abs(ref[i] - ye[i])
                h = tau_ev * dt
                e_prev = math.exp(t - dt - lse_shift)
                iae += -0.5 * (dt - h) * s_right + 0.5 * h * s
                lse_sum += -0.5 * (1.0 - tau_ev) * s_right * e_prev + 0.5 * tau_ev * s * math.exp(t_ev - lse_shift)
                effort += 0.5 * h * (prev_effort + eff)
                completed = True
                k_end = k
                t_end = t_ev
                break
            s = 0.0
            for i in range(6):
                s += wts[i] * abs(e1[i])
            iae += 0.5 * dt * s
            lse_sum += 0.5 * s * ewt
            effort += 0.5 * dt * (prev_effort + eff)
        prev_effort = eff
        # ---- step metrics on the stepped DOF
        if mode == MODE_STEP and k > kstep and amp != 0.0:
            fr = y1[dof] / amp
            tr = t - kstep * dt
            if fr > peak:
                peak = fr
            if t10 == math.inf and fr >= 0.1:
                t10 = tr - dt * (fr - 0.1) / (fr - prev_f) if fr != prev_f else tr
            if t90 == math.inf and fr >= 0.9:
                t90 = tr - dt * (fr - 0.9) / (fr - prev_f) if fr != prev_f else tr
            if abs(fr - 1.0) > 0.02:
                t_settle = tr
            prev_f = fr
        # ---- crash: a non-finite or runaway state
        tot = 0.0  # a NaN in a PID state reaches the command, which control_sample checks
        for i in range(13):
            tot += x[i]
        bad = not math.isfinite(tot)
        if abs(x[0]) > run_pos or abs(x[1]) > run_pos or abs(x[2]) > run_pos:
            bad = True
        for i in range(7, 13):
            if abs(x[i]) > run_speed:
                bad = True
        if bad:
            crashed = True
            k_end = k
            break
        # ---- guidance: advance the waypoint or finish (square); switch the step on (step)
        if mode == MODE_SQUARE:
            if not event:
                d2 = 0.0
                for i in range(6):
                    di = wts[i] * (ref[i] - y1[i])
                    d2 += di * di
                d = math.sqrt(d2)
                if idx == n_wp - 1:
                    if d <= final:
                        switch_times[idx] = t
                        completed = True
                        k_end = k
                        t_end = t
                elif d <= radius:
                    switch_times[idx] = t
                    event = True
            if event:  # the new waypoint acts from this sample on
                idx += 1
                for i in range(6):
                    ref[i] = waypoints[idx, i]
        elif k == kstep:
            ref[dof] = amp
        # ---- record the trail at control instants
        if k % sub == 0 and n_rec < n_rec_max:
            rec_t[n_rec] = t
            for i in range(6):
                rec_ref[n_rec, i] = ref[i]
                rec_meas[n_rec, i] = y1[i]
            for j in range(n):
                rec_thrust[n_rec, j] = x[25 + j]
            n_rec += 1
        if completed or k == nsteps:
            break
        # ---- open the step [t_k, t_k+1]: right half of the costs
        s_right = 0.0
        for i in range(6):
            y0[i] = y1[i]
            dy0[i] = dy1[i]
            e0[i] = ref[i] - y1[i]
            de0[i] = -dy1[i]
            s_right += wts[i] * abs(e0[i])
        iae += 0.5 * dt * s_right
        lse_sum += 0.5 * s_right * ewt
        # ---- controller sample (400 Hz) through the one-sample delay
        if k % sub == 0:
            if delay:
                for j in range(n):
                    held[j] = stored[j]
                ok = control_sample(x, gains, p, e0, y0, stored)
            else:
                ok = control_sample(x, gains, p, e0, y0, held)
            if not ok:
                crashed = True
                k_end = k
                break
            generalised_force(p, held, tau_h)
        plant_step(x, p, held, tau_h, tau_f, dt, lag, k1, k2, k3, k4, xt, tau_s)

    if not completed:
        t_end = k_end * dt
    out[O_T_END] = t_end
    out[O_COMPLETED] = 1.0 if completed else 0.0
    out[O_CRASHED] = 1.0 if crashed else 0.0
    out[O_EFFORT] = effort
    out[O_PATH_IAE] = iae
    out[O_N_WP] = idx + 1 if completed else idx
    out[O_N_REC] = n_rec
    if crashed:
        out[O_COST] = task[T_CRASH_COST]
        out[O_LOG_COST] = task[T_CRASH_LOG]
    elif mode == MODE_STEP:
        out[O_COST] = iae
        out[O_LOG_COST] = math.log(iae) if iae > 0.0 else -math.inf
    else:
        lc = math.log(dt) + lse_shift + math.log(lse_sum) if lse_sum > 0.0 else -math.inf
        out[O_LOG_COST] = lc
        out[O_COST] = math.exp(lc) if lc < 709.78 else math.inf
    if mode == MODE_STEP and not crashed:
        out[O_PEAK] = peak * amp if peak > -math.inf else 0.0
        out[O_OVERSHOOT] = max(0.0, (peak - 1.0) * 100.0) if peak > -math.inf else 0.0
        out[O_RISE] = t90 - t10 if t90 < math.inf else math.inf
        out[O_SETTLING] = t_settle if abs(prev_f - 1.0) <= 0.02 else math.inf
        out[O_SSE] = amp - y1[dof]
    else:
        out[O_PEAK] = 0.0
        out[O_OVERSHOOT] = 0.0
        out[O_RISE] = math.inf
        out[O_SETTLING] = math.inf
        out[O_SSE] = 0.0 if mode == MODE_SQUARE else math.inf


@nb.njit(parallel=True, **_JIT)
def run_batch(gains, p, task, waypoints, out, switch_times):
    """Run :func:`run_episode` for every row of ``gains`` (shape (m, 18)) across cores."""
    m = gains.shape[0]
    n = int(p[P_NTHR])
    for b in nb.prange(m):
        rec_t = np.empty(0)
        rec_2 = np.empty((0, 6))
        rec_3 = np.empty((0, 6))
        rec_4 = np.empty((0, n))
        run_episode(gains[b], p, task, waypoints, out[b], switch_times[b], rec_t, rec_2, rec_3, rec_4)
