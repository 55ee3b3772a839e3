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
T_FW = 18  # 4: exponential Simpson weights of the derivative filter
T_SIZE = 22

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

_JIT = dict(cache=True, nogil=True, error_model="numpy")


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
    p[P_INV_TAU] = 1.0 / th.time_constant_s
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
        bound = max(cfg.runaway_position_m, 180.0) + abs(task.amplitude)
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
    t[T_FW : T_FW + 4] = filter_weights(cfg.derivative_filter_hz, dt)
    if isinstance(task, StepTask):
        t[T_MODE] = MODE_STEP
        t[T_DOF] = task.dof_index
        t[T_AMP] = task.amplitude
        t[T_KSTEP] = int(round(task.t_step_s / dt))
        t[T_W + task.dof_index] = 1.0
        wps = np.zeros((1, 6))
    else:
        t[T_MODE] = MODE_SQUARE
        t[T_RADIUS] = task.switch_radius
        t[T_FINAL] = task.final_radius
        t[T_W : T_W + 6] = task.distance_weights
        wps = task.waypoint_array
    return t, wps


# ==================================================================== the plant
@nb.njit(**_JIT)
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


@nb.njit(**_JIT)
def measurement(x, zyx, out):
    """Controlled outputs ``[x, y, z (m), roll, pitch, yaw (deg)]`` of state ``x`` into ``out``."""
    out[0] = x[0]
    out[1] = x[1]
    out[2] = x[2]
    phi, theta, psi = attitude_angles(x[3], x[4], x[5], x[6], zyx)
    out[3] = phi * RAD2DEG
    out[4] = theta * RAD2DEG
    out[5] = psi * RAD2DEG


@nb.njit(**_JIT)
def derivatives(x, ref, gains, p, held, dx, fin):
    """Time derivative of the full state (SPEC 2.3, 2.4, 9.3), written into ``dx``.

    Parameters
    ----------
    x : ndarray, shape (25 + n,)
        State (see the module docstring).
    ref : ndarray, shape (6,)
        Reference in effect over the step, m and deg.
    gains : ndarray, shape (18,)
        PID gains, order x, y, z, roll, pitch, yaw, each kp, ki, kd.
    p : ndarray
        Packed plant parameters.
    held : ndarray, shape (n,)
        Saturated thruster command held by the zero-order hold, N.
    dx : ndarray, shape (25 + n,)
        Output.
    fin : ndarray, shape (6,)
        Output: the derivative filters' inputs ``kd e`` (or ``-kd y``), N or N m, so that
        ``dx[19:25] = N (fin - F)``.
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

    # --- PID states (SPEC 2.3): I' = e, F' = N (kd e - F); angles in degrees.
    phi, theta, psi = attitude_angles(q0, q1, q2, q3, p[P_ZYX] != 0.0)
    nf = p[P_NFILT]
    ilim = p[P_ILIM]
    der_meas = p[P_DER_MEAS] != 0.0
    for i in range(6):
        if i < 3:
            y = x[i]
        elif i == 3:
            y = phi * RAD2DEG
        elif i == 4:
            y = theta * RAD2DEG
        else:
            y = psi * RAD2DEG
        e = ref[i] - y
        integ = x[13 + i]
        if (integ >= ilim and e > 0.0) or (integ <= -ilim and e < 0.0):
            dx[13 + i] = 0.0
        else:
            dx[13 + i] = e
        d_in = -y if der_meas else e
        fin[i] = gains[3 * i + 2] * d_in
        dx[19 + i] = nf * (fin[i] - x[19 + i])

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

    # --- thrusters (SPEC 2.4 actuator module): f' = (sat(cmd) - f) / tau; tau = B f.
    n = int(p[P_NTHR])
    inv_tau = p[P_INV_TAU]
    tX = 0.0
    tY = 0.0
    tZ = 0.0
    tK = 0.0
    tM = 0.0
    tN = 0.0
    for j in range(n):
        f = x[25 + j]
        dx[25 + j] = (held[j] - f) * inv_tau
        tX += p[P_BMAT + j] * f
        tY += p[P_BMAT + n + j] * f
        tZ += p[P_BMAT + 2 * n + j] * f
        tK += p[P_BMAT + 3 * n + j] * f
        tM += p[P_BMAT + 4 * n + j] * f
        tN += p[P_BMAT + 5 * n + j] * f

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
    # w x v (nu_2 x nu_1)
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
    # I_b nu_2 x nu_2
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
    d0 = (p[P_DL] + p[P_DQ] * abs(ur)) * ur
    d1 = (p[P_DL + 1] + p[P_DQ + 1] * abs(vr)) * vr
    d2 = (p[P_DL + 2] + p[P_DQ + 2] * abs(wr)) * wr
    d3 = (p[P_DL + 3] + p[P_DQ + 3] * abs(pr)) * pr
    d4 = (p[P_DL + 4] + p[P_DQ + 4] * abs(qr)) * qr
    d5 = (p[P_DL + 5] + p[P_DQ + 5] * abs(rr)) * rr

    # --- restoring forces -g(eta) (SPEC 2.4): rotate NED z into body axes with conj(q)/|q|.
    nrm = math.sqrt(nq)
    s0 = q0 / nrm
    s1 = -q1 / nrm
    s2 = -q2 / nrm
    s3 = -q3 / nrm
    if p[P_REST_EXACT] != 0.0:
        sc = s0 * s0 - (s1 * s1 + s2 * s2 + s3 * s3)
    else:  # the original's (q0 - |qv|) in place of (q0^2 - |qv|^2), SPEC 7.3
        sc = s0 - math.sqrt(s1 * s1 + s2 * s2 + s3 * s3)
    gb0 = 2.0 * (s1 * s3 + s0 * s2)
    gb1 = 2.0 * (s2 * s3 - s0 * s1)
    gb2 = sc + 2.0 * s3 * s3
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
    f0 = tX + p[P_MA] * dc0 - crb0 - ca0 - d0 + g0
    f1 = tY + p[P_MA + 1] * dc1 - crb1 - ca1 - d1 + g1
    f2 = tZ + p[P_MA + 2] * dc2 - crb2 - ca2 - d2 + g2
    f3 = tK - crb3 - ca3 - d3 + g3
    f4 = tM - crb4 - ca4 - d4 + g4
    f5 = tN - crb5 - ca5 - d5 + g5
    for i in range(6):
        b = P_MINV + 6 * i
        dx[7 + i] = (
            p[b] * f0 + p[b + 1] * f1 + p[b + 2] * f2 + p[b + 3] * f3 + p[b + 4] * f4 + p[b + 5] * f5
        )


@nb.njit(**_JIT)
def control_sample(x, ref, gains, p, cmd):
    """Thruster command of the controller at a sample instant (SPEC 2.2 steps 2-4, 9.2).

    The six parallel PIDs ``u = kp e + ki I + N (kd e - F)`` act on the error; the force part is
    rotated into body axes (R(q)^T) and allocated with pinv(B). ``cmd`` receives the command
    already saturated to the thruster limits. Returns False if the command is not finite.
    """
    q0 = x[3]
    q1 = x[4]
    q2 = x[5]
    q3 = x[6]
    phi, theta, psi = attitude_angles(q0, q1, q2, q3, p[P_ZYX] != 0.0)
    nf = p[P_NFILT]
    der_meas = p[P_DER_MEAS] != 0.0
    u0 = 0.0
    u1 = 0.0
    u2 = 0.0
    u3 = 0.0
    u4 = 0.0
    u5 = 0.0
    for i in range(6):
        if i < 3:
            y = x[i]
        elif i == 3:
            y = phi * RAD2DEG
        elif i == 4:
            y = theta * RAD2DEG
        else:
            y = psi * RAD2DEG
        e = ref[i] - y
        d_in = -y if der_meas else e
        ui = gains[3 * i] * e + gains[3 * i + 1] * x[13 + i] + nf * (gains[3 * i + 2] * d_in - x[19 + i])
        if i == 0:
            u0 = ui
        elif i == 1:
            u1 = ui
        elif i == 2:
            u2 = ui
        elif i == 3:
            u3 = ui
        elif i == 4:
            u4 = ui
        else:
            u5 = ui
    # tau_body[0:3] = R_nb u[0:3] with R_nb = R(q)^T of the unit quaternion (angle2dcm 'XYZ').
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


def filter_weights(rate: float, dt: float) -> np.ndarray:
    """Weights of the exponential Simpson rule for a first-order filter ``F' = rate (v - F)``.

    Returns ``[E, w0, wm, w1]`` with ``F(t + dt) = E F(t) + w0 v(t) + wm v(t + dt/2) + w1 v(t + dt)``,
    exact when ``v`` is quadratic over the step: ``E = exp(-rate dt)`` and the ``w`` integrate
    ``rate exp(-rate (dt - s))`` against the quadratic Lagrange basis on 0, dt/2, dt.
    """
    from scipy.integrate import quad

    nodes = (0.0, 0.5 * dt, dt)
    w = []
    for j in range(3):
        others = [nodes[i] for i in range(3) if i != j]

        def basis(s, j=j, others=others):
            return (s - others[0]) * (s - others[1]) / ((nodes[j] - others[0]) * (nodes[j] - others[1]))

        w.append(quad(lambda s: rate * math.exp(-rate * (dt - s)) * basis(s), 0.0, dt, epsabs=0.0, epsrel=1e-13)[0])
    return np.array([math.exp(-rate * dt), *w])


@nb.njit(**_JIT)
def rk4_step(x, ref, gains, p, held, dt, fw, k1, k2, k3, k4, xt, fin):
    """Advance ``x`` in place by one step of ``dt`` s.

    The plant, the thrusters and the PID integrators take one classical Runge-Kutta step. The
    derivative-filter states, which do not act on the plant within a step (the command is held),
    are advanced with the exponential Simpson rule ``fw`` (``filter_weights``) on the filter
    input at the Runge-Kutta stages: exact for the fast filter pole (N dt = 0.25 at the default
    step, where RK4's polynomial of exp(-N dt) would dominate the error of stiff-kd episodes).
    """
    ns = x.shape[0]
    derivatives(x, ref, gains, p, held, k1, fin[0])
    for i in range(ns):
        xt[i] = x[i] + 0.5 * dt * k1[i]
    derivatives(xt, ref, gains, p, held, k2, fin[1])
    for i in range(ns):
        xt[i] = x[i] + 0.5 * dt * k2[i]
    derivatives(xt, ref, gains, p, held, k3, fin[2])
    for i in range(ns):
        xt[i] = x[i] + dt * k3[i]
    derivatives(xt, ref, gains, p, held, k4, fin[3])
    h6 = dt / 6.0
    for i in range(19):
        x[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    for i in range(6):
        x[19 + i] = fw[0] * x[19 + i] + fw[1] * fin[0, i] + fw[2] * 0.5 * (fin[1, i] + fin[2, i]) + fw[3] * fin[3, i]
    for i in range(25, ns):
        x[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


# ==================================================================== the episode
@nb.njit(**_JIT)
def run_episode(gains, p, task, waypoints, out, switch_times, rec_t, rec_ref, rec_meas, rec_thrust):
    """Simulate one whole episode and write its cost and metrics into ``out``.

    Event conventions (SPEC 2.2, 2.5, 9): the controller is sampled every ``T_SUB`` integration
    steps (400 Hz) and its command reaches the thrusters one sample later (zero before the first);
    the step reference switches just after ``t_step`` (the sample at ``t_step`` carries the old
    value); waypoint switches are checked after every integration step and take effect on the
    next one; the square episode ends at the first sample within ``T_FINAL`` of the last
    waypoint. Costs are trapezoids over the integration grid; eTxIAE is accumulated in log space.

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
    fin = np.empty((4, 6))
    fw = task[T_FW : T_FW + 4]
    held = np.zeros(n)
    stored = np.zeros(n)
    ref_int = np.zeros(6)
    meas = np.empty(6)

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
    n_wp = waypoints.shape[0]
    run_pos = p[P_RUN_POS]
    run_speed = p[P_RUN_SPEED]
    zyx = p[P_ZYX] != 0.0
    n_rec_max = rec_t.shape[0]
    for j in range(n_wp):
        switch_times[j] = math.inf

    # waypoint index (square); ref_int is the reference in effect over the coming step
    idx = 0
    if mode == MODE_SQUARE:
        for i in range(6):
            ref_int[i] = waypoints[0, i]

    # Cost accumulators. Each trapezoid interval [t_k, t_k+1] uses the one-sided limits of the
    # reference at its ends, so a step or a waypoint switch at t_k counts the old reference on
    # the left interval and the new one on the right (SPEC 2.5: "switches just after t = 1 s").
    iae = 0.0  # integral of sum_i w_i |r_i - y_i|
    lse_shift = 0.0  # eTxIAE / dt = exp(lse_shift) * lse_sum, rescaled every 256 s
    lse_sum = 0.0
    effort = 0.0
    prev_effort = 0.0
    # step metrics
    peak = -math.inf
    t10 = math.inf
    t90 = math.inf
    t_settle = 0.0
    prev_f = 0.0
    crashed = False
    completed = False
    k_end = nsteps
    n_rec = 0

    for k in range(nsteps + 1):
        t = k * dt
        measurement(x, zyx, meas)
        if mode == MODE_SQUARE and t - lse_shift > 256.0:
            new_shift = math.floor(t / 256.0) * 256.0
            lse_sum *= math.exp(lse_shift - new_shift)
            lse_shift = new_shift
        ewt = math.exp(t - lse_shift) if mode == MODE_SQUARE else 0.0
        # ---- left half of the interval that ends at t_k
        eff = 0.0
        for j in range(n):
            eff += abs(x[25 + j])
        if k > 0:
            s = 0.0
            for i in range(6):
                s += wts[i] * abs(ref_int[i] - meas[i])
            iae += 0.5 * dt * s
            lse_sum += 0.5 * s * ewt
            effort += 0.5 * dt * (prev_effort + eff)
        prev_effort = eff
        # ---- step metrics on the stepped DOF, relative to the amplitude
        if mode == MODE_STEP and k > kstep and amp != 0.0:
            fr = meas[dof] / amp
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
        # ---- crash: non-finite or runaway state
        bad = False
        for i in range(ns):
            if not math.isfinite(x[i]):
                bad = True
        if abs(x[0]) > run_pos or abs(x[1]) > run_pos or abs(x[2]) > run_pos:
            bad = True
        for i in range(7, 13):
            if abs(x[i]) > run_speed:
                bad = True
        if bad:
            crashed = True
            k_end = k
            break
        # ---- guidance: advance the waypoint, or finish the path
        if mode == MODE_SQUARE:
            d2 = 0.0
            for i in range(6):
                di = wts[i] * (ref_int[i] - meas[i])
                d2 += di * di
            d = math.sqrt(d2)
            if idx == n_wp - 1:
                if d <= final:
                    switch_times[idx] = t
                    completed = True
                    k_end = k
            elif d <= radius:
                switch_times[idx] = t
                idx += 1
                for i in range(6):
                    ref_int[i] = waypoints[idx, i]
        else:  # the step is on from t_step itself for the dynamics and the right interval
            ref_int[dof] = amp if k >= kstep else 0.0
        # ---- record the trail at control instants
        if k % sub == 0 and n_rec < n_rec_max:
            rec_t[n_rec] = t
            for i in range(6):
                rec_ref[n_rec, i] = ref_int[i]
                rec_meas[n_rec, i] = meas[i]
            for j in range(n):
                rec_thrust[n_rec, j] = x[25 + j]
            n_rec += 1
        if completed or k == nsteps:
            break
        # ---- right half of the interval that starts at t_k
        s = 0.0
        for i in range(6):
            s += wts[i] * abs(ref_int[i] - meas[i])
        iae += 0.5 * dt * s
        lse_sum += 0.5 * s * ewt
        # ---- controller sample (400 Hz) through the one-sample delay
        if k % sub == 0:
            if delay:
                for j in range(n):
                    held[j] = stored[j]
                ok = control_sample(x, ref_int, gains, p, stored)
            else:
                ok = control_sample(x, ref_int, gains, p, held)
            if not ok:
                crashed = True
                k_end = k
                break
        # ---- integrate over [t_k, t_k+1]
        rk4_step(x, ref_int, gains, p, held, dt, fw, k1, k2, k3, k4, xt, fin)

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
        out[O_SSE] = amp - meas[dof]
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
