"""ArduSub's controllers, emulated in the kernel: attitude, depth, horizontal position, motor mixing (docs/ardusub.md).

Written from the documented behaviour of ArduSub 4.7.0-dev (ArduPilot commit 90700977c5), file by
file as docs/ardusub.md section 2 lists them: ``AC_PID`` (filters, IMAX, the slew limiter, PDMX),
``AC_PID_Basic``, ``AC_PID_2D``, ``AC_P_1D``/``AC_P_2D`` and ``sqrt_controller`` (AP_Math/control),
the quaternion attitude controller with input shaping (``AC_AttitudeControl``), ArduSub's rate
controller (``AC_AttitudeControl_Sub``), the vertical and horizontal position controllers
(``AC_PosControl``), the vectored 6DOF mixer (``AP_Motors6DOF``) and the INS's 2-pole filters. No
line of ArduPilot is copied; arithmetic is in float64 where ArduPilot uses float32.

:func:`ardusub_sample` runs one loop of ArduSub's fast loop in its order: the INS samples the
gyro and accelerometer, the rate controllers act on the targets the mode set in the previous
loop, the motors mix and output PWM (which the vehicle's T200 curve turns into thrust), then the
mode sets new targets (attitude input shaping and the attitude controller, the depth controller,
the horizontal controller).
"""

from __future__ import annotations

import math

import numba as nb

from uuv_envs.kernel.ardusub_layout import (
    A_ACCEL_FILTER,
    A_ACCEL_MAX,
    A_ACCZ,
    A_ACCZ_FF,
    A_ANG_P,
    A_ANGLE_MAX,
    A_GYRO_FILTER,
    A_HORIZONTAL,
    A_INPUT_TC,
    A_LOOP_HZ,
    A_MOTOR_SIGN,
    A_MOTOR_THRUSTER,
    A_N_MOTORS,
    A_PILOT_ACCEL_Z,
    A_PILOT_SPEED_DN,
    A_PILOT_SPEED_UP,
    A_POSXY_P,
    A_POSZ_P,
    A_PSC_ANGLE_MAX,
    A_PWM_MAX,
    A_PWM_MIN,
    A_RAT,
    A_RATE_FF_ENAB,
    A_RATE_MAX,
    A_SLEW_YAW,
    A_THST_HOVER,
    A_VELXY,
    A_VELZ,
    A_WPNAV_ACCEL,
    A_WPNAV_ACCEL_Z,
    A_WPNAV_SPEED,
    A_WPNAV_SPEED_DN,
    A_WPNAV_SPEED_UP,
    AS_ACC_D,
    AS_ACC_F,
    AS_ACC_T_XY,
    AS_ACCZ,
    AS_ANG_VEL_T,
    AS_EULER_RATE_T,
    AS_EULER_T,
    AS_FWD,
    AS_GYRO_F,
    AS_LAT,
    AS_LIM_HI,
    AS_LIM_LO,
    AS_LIM_XY,
    AS_LOOP,
    AS_POS_T,
    AS_PWM,
    AS_RAT,
    AS_RATE_T,
    AS_REF,
    AS_SAT,
    AS_STARTED,
    AS_THR_F,
    AS_THR_IN,
    AS_VEL_D,
    AS_VEL_T_XY,
    AS_VELXY,
    AS_VELZ,
    AS_WP_REACHED,
    PID_INTEG,
    PID_N,
    PID_RESET,
    PID_TARGET,
    PID_TDER,
    R_DFF,
    R_IMAX,
    R_N,
    R_P,
)
from uuv_envs.kernel.ardusub_parts import (
    GRAVITY,
    ac_pid,
    biquad_apply,
    inv_sqrt_controller,
    lowpass_alpha,
    mix_vectored_6dof,
    pid_2d,
    pid_basic,
    pwm_to_thrust,
    sqrt_controller,
)
from uuv_envs.kernel.ardusub_wpnav import wpnav_advance, wpnav_reset, wpnav_set_destination, wpnav_stopping_point
from uuv_envs.kernel.kinematics import rotation
from uuv_envs.kernel.layout import CALLED

__all__ = ["ardusub_sample", "quat_from_euler"]

DEG = math.pi / 180.0
BOOT_MS = 60000.0  # the millisecond clock at the first loop: a vehicle booted a minute before


@nb.njit(**CALLED)
def _quat_mul(a0, a1, a2, a3, b0, b1, b2, b3):
    return (
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    )


@nb.njit(**CALLED)
def quat_from_euler(phi, theta, psi):
    """The body-to-NED quaternion ``(w, x, y, z)`` of ZYX Euler angles roll, pitch, yaw (rad)."""
    cr = math.cos(0.5 * phi)
    sr = math.sin(0.5 * phi)
    cp = math.cos(0.5 * theta)
    sp = math.sin(0.5 * theta)
    cy = math.cos(0.5 * psi)
    sy = math.sin(0.5 * psi)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


@nb.njit(**CALLED)
def _euler_zyx(q0, q1, q2, q3):
    n = q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3
    phi = math.atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2) / n)
    theta = math.asin(min(1.0, max(-1.0, 2.0 * (q0 * q2 - q3 * q1) / n)))
    psi = math.atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3) / n)
    return phi, theta, psi


@nb.njit(**CALLED)
def _wrap_pi(x):
    two_pi = 2.0 * math.pi
    return x - two_pi * math.floor((x + math.pi) / two_pi)


@nb.njit(**CALLED)
def _shape_angle(error, tc, accel_max, target_vel, dt):
    """``input_shaping_angle`` with no desired rate and no rate limit: the sqrt-shaped approach, then the acceleration limit."""
    desired = sqrt_controller(error, 1.0 / max(tc, 0.01), accel_max, dt)
    if accel_max > 0.0:
        dv = accel_max * dt
        return min(target_vel + dv, max(target_vel - dv, desired))
    return desired


@nb.njit(**CALLED)
def _attitude(s, a, q0, q1, q2, q3, gyro_z, des_phi, des_theta, des_psi, dt):
    """``input_euler_angle_roll_pitch_yaw`` (yaw slewed) and ``attitude_controller_run_quat``.

    Writes the rate targets into ``s[AS_RATE_T:]``.
    """
    acc = (a[A_ACCEL_MAX] * 0.01 * DEG, a[A_ACCEL_MAX + 1] * 0.01 * DEG, a[A_ACCEL_MAX + 2] * 0.01 * DEG)
    et = AS_EULER_T
    er = AS_EULER_RATE_T
    av = AS_ANG_VEL_T
    # update_attitude_target: the target follows its own angular velocity over the last loop
    for i in range(3):
        s[et + i] += s[er + i] * dt
    phi_t = s[et]
    th_t = s[et + 1]
    des = (des_phi, des_theta, des_psi)
    if a[A_RATE_FF_ENAB] != 0.0:
        for i in range(3):
            s[er + i] = _shape_angle(_wrap_pi(des[i] - s[et + i]), a[A_INPUT_TC], acc[i], s[er + i], dt)
        slew = a[A_SLEW_YAW] * 0.01 * DEG
        s[er + 2] = min(slew, max(-slew, s[er + 2]))
        # the Euler-angle rates as a body angular velocity of the target (the feedforward)
        sph = math.sin(phi_t)
        cph = math.cos(phi_t)
        sth = math.sin(th_t)
        cth = math.cos(th_t)
        s[av] = s[er] - sth * s[er + 2]
        s[av + 1] = cph * s[er + 1] + sph * cth * s[er + 2]
        s[av + 2] = -sph * s[er + 1] + cph * cth * s[er + 2]
        for i in range(3):
            rmax = a[A_RATE_MAX + i] * DEG
            if rmax > 0.0:
                s[av + i] = min(rmax, max(-rmax, s[av + i]))
    else:
        s[et] = des_phi
        s[et + 1] = des_theta
        slew = a[A_SLEW_YAW] * 0.01 * DEG * dt
        s[et + 2] = _wrap_pi(s[et + 2] + min(slew, max(-slew, _wrap_pi(des_psi - s[et + 2]))))
        for i in range(3):
            s[er + i] = 0.0
            s[av + i] = 0.0
    # the attitude error: the rotation from the body to the target, in body axes
    t0, t1, t2, t3 = quat_from_euler(s[et], s[et + 1], s[et + 2])
    e0, e1, e2, e3 = _quat_mul(q0, -q1, -q2, -q3, t0, t1, t2, t3)
    if e0 < 0.0:
        e0, e1, e2, e3 = -e0, -e1, -e2, -e3
    vn = math.sqrt(e1 * e1 + e2 * e2 + e3 * e3)
    ang = 2.0 * math.atan2(vn, e0)
    k = ang / vn if vn > 0.0 else 2.0
    err = (e1 * k, e2 * k, e3 * k)
    # the heading error is bounded by what saturates the yaw rate loop at zero rate
    yaw_acc = min(120.0 * DEG, max(10.0 * DEG, 0.5 * acc[2]))
    kp_rate_yaw = a[A_RAT + 2 * R_N + R_P]
    ez = err[2]
    if kp_rate_yaw != 0.0 and a[A_ANG_P + 2] != 0.0:
        emax = min(inv_sqrt_controller(1.0 / kp_rate_yaw, a[A_ANG_P + 2], yaw_acc), 45.0 * DEG)
        ez = min(emax, max(-emax, ez))
    rp_acc = (min(720.0 * DEG, max(40.0 * DEG, 0.5 * acc[0])), min(720.0 * DEG, max(40.0 * DEG, 0.5 * acc[1])), yaw_acc)
    errs = (err[0], err[1], ez)
    # the target's angular velocity seen in body axes: R(e)^T ... as rotation_target_to_body * w
    w0 = s[av]
    w1 = s[av + 1]
    w2 = s[av + 2]
    # v' = e v e*, with e the body-to-target rotation
    c0, c1, c2, c3 = _quat_mul(e0, e1, e2, e3, 0.0, w0, w1, w2)
    _, f0, f1, f2 = _quat_mul(c0, c1, c2, c3, e0, -e1, -e2, -e3)
    ff = (f0, f1, f2)
    # the thrust-vector error (tilt between the body's and the target's z axes)
    tilt = 2.0 * math.asin(min(1.0, math.sqrt(e1 * e1 + e2 * e2)))
    thr_err = 30.0 * DEG
    for i in range(3):
        if acc[i] != 0.0:
            r = sqrt_controller(errs[i], a[A_ANG_P + i], rp_acc[i], dt)
        else:
            r = a[A_ANG_P + i] * errs[i]
        rmax = a[A_RATE_MAX + i] * DEG
        if rmax > 0.0:
            r = min(rmax, max(-rmax, r))
        s[AS_RATE_T + i] = r
    if tilt > 2.0 * thr_err:
        s[AS_RATE_T + 2] = gyro_z
    elif tilt > thr_err:
        sc = 1.0 - (tilt - thr_err) / thr_err
        s[AS_RATE_T] += ff[0] * sc
        s[AS_RATE_T + 1] += ff[1] * sc
        s[AS_RATE_T + 2] += ff[2]
        s[AS_RATE_T + 2] = gyro_z * (1.0 - sc) + s[AS_RATE_T + 2] * sc
    else:
        for i in range(3):
            s[AS_RATE_T + i] += ff[i]


@nb.njit(**CALLED)
def _depth(s, a, z, vz, accel_up, dt, now_ms, up, dn, acc):
    """``AC_PosControl::update_U_controller`` to the target depth ``s[AS_POS_T + 2]`` with the desired climb as feedforward.

    ``up``, ``dn`` (m/s) and ``acc`` (m/s^2) are the mode's vertical limits (depth hold: the pilot's;
    GUIDED: the waypoint navigator's). The throttle goes into ``s[AS_THR_IN]``. A target farther than
    the P loop's error limit (the inverse square-root controller of those limits) is moved to that
    limit; in depth hold it stays there (a depth setpoint beyond it is not reached), in GUIDED the
    navigator sets the target again every loop.
    """
    kp = a[A_POSZ_P]
    err = -s[AS_POS_T + 2] + z  # up is -z
    if kp > 0.0:
        e_min = inv_sqrt_controller(-dn, kp, acc)
        e_max = inv_sqrt_controller(up, kp, acc)
        err = min(e_max, max(e_min, err))
        s[AS_POS_T + 2] = z - err  # AC_P_1D moves a target beyond its error limit to the limit
    vel_t = sqrt_controller(err, kp, acc, 0.0) - s[AS_VEL_D + 2]
    lo = s[AS_LIM_LO] != 0.0
    hi = s[AS_LIM_HI] != 0.0
    acc_t = pid_basic(s, AS_VELZ, a, A_VELZ, vel_t * 100.0, -vz * 100.0, dt, lo, hi) * 0.01 - s[AS_ACC_D + 2]
    hover = min(0.6875, max(0.125, a[A_THST_HOVER]))
    imax = max(a[A_ACCZ + R_IMAX], hover * 1000.0)
    thr = ac_pid(s, AS_ACCZ, a, A_ACCZ, acc_t * 100.0, accel_up * 100.0, dt, lo or hi, imax, now_ms) * 0.001
    thr += (s[AS_ACCZ + PID_TARGET] * a[A_ACCZ_FF] + s[AS_ACCZ + PID_TDER] * a[A_ACCZ + R_DFF]) * 0.001
    s[AS_THR_IN] = thr + hover


@nb.njit(**CALLED)
def _limit_accel_xy(vx, vy, ax, ay, amax):
    """``limit_accel_xy``: bound the acceleration to ``amax``, keeping its part across the desired velocity first."""
    if not amax > 0.0 or ax * ax + ay * ay <= amax * amax:
        return ax, ay, False
    v = math.hypot(vx, vy)
    if v == 0.0:
        al = math.hypot(ax, ay)
        return ax * amax / al, ay * amax / al, True
    ux = vx / v
    uy = vy / v
    along = ux * ax + uy * ay
    cx = ax - ux * along
    cy = ay - uy * along
    cl = math.hypot(cx, cy)
    if cl > amax:
        cx *= amax / cl
        cy *= amax / cl
        along = 0.0
    else:
        lim = math.sqrt(max(0.0, amax * amax - cl * cl))
        along = min(lim, max(-lim, along))
    return cx + ux * along, cy + uy * along, True


@nb.njit(**CALLED)
def _horizontal(s, a, x, y, vx, vy, yaw, dt):
    """``AC_PosControl::update_NE_controller`` to the target ``s[AS_POS_T:]``, the desired velocity and acceleration fed forward.

    Its lean angles become the forward and lateral inputs (``translate_wpnav_rp``).
    """
    kp = a[A_POSXY_P]
    speed = a[A_WPNAV_SPEED] * 0.01
    acc = a[A_WPNAV_ACCEL] * 0.01
    ex = s[AS_POS_T] - x
    ey = s[AS_POS_T + 1] - y
    if kp > 0.0:
        emax = inv_sqrt_controller(speed, kp, acc)
        el = math.hypot(ex, ey)
        if emax > 0.0 and el > emax:
            ex *= emax / el
            ey *= emax / el
            s[AS_POS_T] = x + ex  # AC_P_2D moves the target to its error limit
            s[AS_POS_T + 1] = y + ey
    el = math.hypot(ex, ey)
    vtx = s[AS_VEL_D]
    vty = s[AS_VEL_D + 1]
    if el > 0.0:
        v = sqrt_controller(el, kp, acc, 0.0)
        vtx += ex * v / el
        vty += ey * v / el
    s[AS_VEL_T_XY] = vtx
    s[AS_VEL_T_XY + 1] = vty
    ax, ay = pid_2d(s, AS_VELXY, a, A_VELXY, vtx * 100.0, vty * 100.0, vx * 100.0, vy * 100.0, dt, s[AS_LIM_XY], s[AS_LIM_XY + 1])
    ax = ax * 0.01 + s[AS_ACC_D]
    ay = ay * 0.01 + s[AS_ACC_D + 1]
    angle_max_cd = a[A_ANGLE_MAX]
    lean = angle_max_cd * 0.01 * DEG
    if a[A_PSC_ANGLE_MAX] > 0.0:
        lean = min(lean, a[A_PSC_ANGLE_MAX] * DEG)
    amax = GRAVITY * math.tan(lean)
    s[AS_LIM_XY] = ax
    s[AS_LIM_XY + 1] = ay
    ax, ay, limited = _limit_accel_xy(s[AS_VEL_D], s[AS_VEL_D + 1], ax, ay, amax)
    if not limited:
        s[AS_LIM_XY] = 0.0
        s[AS_LIM_XY + 1] = 0.0
    s[AS_ACC_T_XY] = ax
    s[AS_ACC_T_XY + 1] = ay
    cy = math.cos(yaw)
    sy = math.sin(yaw)
    fwd = ax * cy + ay * sy
    right = -ax * sy + ay * cy
    pitch = math.atan(-fwd / GRAVITY)
    roll = math.atan(right * math.cos(pitch) / GRAVITY)
    # the lean angles in whole centidegrees (int32), bounded by ANGLE_MAX, as fractions of it
    lat_cd = min(angle_max_cd, max(-angle_max_cd, float(int(roll / DEG * 100.0))))
    fwd_cd = min(angle_max_cd, max(-angle_max_cd, float(int(-pitch / DEG * 100.0))))
    s[AS_LAT] = lat_cd / angle_max_cd
    s[AS_FWD] = fwd_cd / angle_max_cd


@nb.njit(**CALLED)
def _guided_restart(s, a, px, py, pz, vx, vy, vz, accel_up):
    """``wp_and_spline_init`` on a leg not reached: navigator and position controller restart at the stopping point.

    As ``init_U_controller_stopping_point`` and ``init_NE_controller_stopping_point`` do: the vertical
    velocity PID's integrator is cleared, the acceleration PID's set to give the present throttle,
    the horizontal velocity PID's set to the last acceleration target, their filters reset, and the
    target put at rest at the stopping point.
    """
    sx, sy, sz = wpnav_stopping_point(a, px, py, pz, vx, vy, vz)
    wpnav_reset(s, sx, sy, sz)
    accz = a[A_WPNAV_ACCEL_Z] * 0.01
    hover = min(0.6875, max(0.125, a[A_THST_HOVER]))
    acc_t = min(accz, max(-accz, accel_up))
    s[AS_VELZ + 2] = 0.0
    s[AS_VELZ + 3] = 1.0
    s[AS_ACCZ + PID_RESET] = 1.0
    s[AS_ACCZ + PID_INTEG] = ((s[AS_THR_IN] - hover) * 1000.0 - a[A_ACCZ + R_P] * (acc_t - accel_up) * 100.0
                              - a[A_ACCZ_FF] * acc_t * 100.0)
    ff = a[A_VELXY + 6]
    s[AS_VELXY + 4] = (s[AS_ACC_T_XY] - s[AS_VEL_T_XY] * ff) * 100.0
    s[AS_VELXY + 5] = (s[AS_ACC_T_XY + 1] - s[AS_VEL_T_XY + 1] * ff) * 100.0
    s[AS_VELXY + 6] = 1.0
    s[AS_POS_T] = sx
    s[AS_POS_T + 1] = sy
    s[AS_POS_T + 2] = sz
    for i in range(3):
        s[AS_VEL_D + i] = 0.0
        s[AS_ACC_D + i] = 0.0


@nb.njit(**CALLED)
def _start(s, a, phi, theta, psi):
    """The mode's entry: the attitude target at the current attitude, the PIDs reset, the throttle at its hover value."""
    for i in range(3):
        s[AS_RAT + PID_N * i + PID_RESET] = 1.0
        s[AS_RAT + PID_N * i + PID_INTEG] = 0.0
        s[AS_EULER_RATE_T + i] = 0.0
        s[AS_ANG_VEL_T + i] = 0.0
        s[AS_RATE_T + i] = 0.0
    s[AS_EULER_T] = phi
    s[AS_EULER_T + 1] = theta
    s[AS_EULER_T + 2] = psi
    s[AS_ACCZ + PID_RESET] = 1.0
    s[AS_VELZ + 3] = 1.0
    s[AS_VELXY + 6] = 1.0
    hover = min(0.6875, max(0.125, a[A_THST_HOVER]))
    # init_U_controller from the disarmed throttle 0.5 at zero acceleration
    s[AS_ACCZ + PID_INTEG] = (0.5 - hover) * 1000.0
    s[AS_THR_IN] = 0.5
    s[AS_THR_F] = 0.5
    s[AS_STARTED] = 1.0


@nb.njit(**CALLED)
def ardusub_sample(x, dx, s, a, ref, cmd, n_thr, mix):
    """One loop of ArduSub at a control instant: the thrust command of every thruster into ``cmd`` (N).

    Parameters
    ----------
    x : ndarray
        Plant state (kernel layout): NED position, body-to-NED quaternion, body velocity.
    dx : ndarray
        Its time derivative at this instant (the accelerometer's source).
    s : ndarray, shape (AS_SIZE,)
        The controller's state; zeros before the first loop.
    a : ndarray, shape (A_SIZE,)
        The packed parameters (:mod:`~uuv_envs.kernel.ardusub_layout`).
    ref : ndarray, shape (6,)
        The setpoint: NED position (m) and roll, pitch, yaw (deg).
    cmd : ndarray, shape (n_thr,)
        Receives the thrusters' commands, N.
    mix : ndarray, shape (>= A_N_MOTORS,)
        Work buffer: the motors' outputs, -1..1.

    Returns False if a command is not finite.
    """
    hz = a[A_LOOP_HZ]
    dt = 1.0 / hz
    now_ms = BOOT_MS + math.floor(s[AS_LOOP] * 1000.0 / hz)
    s[AS_LOOP] += 1.0
    q0 = x[3]
    q1 = x[4]
    q2 = x[5]
    q3 = x[6]
    nq = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    q0 /= nq
    q1 /= nq
    q2 /= nq
    q3 /= nq
    phi, theta, psi = _euler_zyx(q0, q1, q2, q3)
    first = s[AS_STARTED] == 0.0
    if first:
        _start(s, a, phi, theta, psi)
    # ---- the INS: gyro and the NED acceleration (gravity removed), each through its filter
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation(q0, q1, q2, q3, 1.0)  # q is normalised above
    u = x[7]
    v = x[8]
    w = x[9]
    pr = x[10]
    qr = x[11]
    rr = x[12]
    # body acceleration of the origin: nu_1' + omega x nu_1, body axes
    abx = dx[7] + qr * w - rr * v
    aby = dx[8] + rr * u - pr * w
    abz = dx[9] + pr * v - qr * u
    gf = a[A_GYRO_FILTER]
    af = a[A_ACCEL_FILTER]
    g0 = biquad_apply(s, AS_GYRO_F, pr, hz, gf, first)
    g1 = biquad_apply(s, AS_GYRO_F + 2, qr, hz, gf, first)
    g2 = biquad_apply(s, AS_GYRO_F + 4, rr, hz, gf, first)
    ab0 = biquad_apply(s, AS_ACC_F, abx, hz, af, first)
    ab1 = biquad_apply(s, AS_ACC_F + 2, aby, hz, af, first)
    ab2 = biquad_apply(s, AS_ACC_F + 4, abz, hz, af, first)
    accel_down = r20 * ab0 + r21 * ab1 + r22 * ab2
    # ---- the rate controllers on the targets of the last loop
    b = A_RAT
    roll = ac_pid(s, AS_RAT, a, b, s[AS_RATE_T], g0, dt, False, a[b + R_IMAX], now_ms)
    b = A_RAT + R_N
    pitch = ac_pid(s, AS_RAT + PID_N, a, b, s[AS_RATE_T + 1], g1, dt, False, a[b + R_IMAX], now_ms)
    b = A_RAT + 2 * R_N
    yaw = ac_pid(s, AS_RAT + 2 * PID_N, a, b, s[AS_RATE_T + 2], g2, dt, False, a[b + R_IMAX], now_ms)
    # ---- the motors: the throttle filter, the mix, PWM, thrust
    s[AS_THR_F] += lowpass_alpha(dt, 2.0) * (s[AS_THR_IN] - s[AS_THR_F])
    s[AS_THR_F] = min(1.0, max(0.0, s[AS_THR_F]))
    thr = min(1.0, max(-1.0, 2.0 * (s[AS_THR_F] - 0.5)))
    s[AS_LIM_LO] = 1.0 if thr <= -1.0 else 0.0
    s[AS_LIM_HI] = 1.0 if thr >= 1.0 else 0.0
    n = int(a[A_N_MOTORS])
    for j in range(n_thr):
        cmd[j] = 0.0
    mix_vectored_6dof(a, roll, pitch, yaw, thr, s[AS_FWD], s[AS_LAT], mix)
    up = a[A_PWM_MAX] - 1500.0
    down = 1500.0 - a[A_PWM_MIN]
    ok = True
    sat = False
    for i in range(n):
        o = mix[i]
        if not math.isfinite(o):
            ok = False
            o = 0.0
        pwm = float(int(1500.0 + o * (up if o > 0.0 else down)))  # int16(1500 + thrust * range) in the firmware
        if pwm >= a[A_PWM_MAX] or pwm <= a[A_PWM_MIN]:
            sat = True
        s[AS_PWM + i] = pwm
        j = int(a[A_MOTOR_THRUSTER + i])
        if 0 <= j < n_thr:
            cmd[j] += a[A_MOTOR_SIGN + i] * pwm_to_thrust(a, pwm)
    s[AS_SAT] = 1.0 if sat else 0.0
    # ---- the mode: attitude targets, then depth, then horizontal position
    _attitude(s, a, q0, q1, q2, q3, g2, ref[3] * DEG, ref[4] * DEG, ref[5] * DEG, dt)
    vz = r20 * u + r21 * v + r22 * w
    if a[A_HORIZONTAL] != 0.0:
        # GUIDED: a new setpoint starts a leg of the waypoint navigator, which moves the target along it
        vx = r00 * u + r01 * v + r02 * w
        vy = r10 * u + r11 * v + r12 * w
        if first:
            sx, sy, sz = wpnav_stopping_point(a, x[0], x[1], x[2], vx, vy, vz)
            wpnav_reset(s, sx, sy, sz)
        if first or ref[0] != s[AS_REF] or ref[1] != s[AS_REF + 1] or ref[2] != s[AS_REF + 2]:
            for i in range(3):
                s[AS_REF + i] = ref[i]
            if s[AS_WP_REACHED] == 0.0:
                _guided_restart(s, a, x[0], x[1], x[2], vx, vy, vz, -accel_down)
            wpnav_set_destination(s, a, ref[0], ref[1], ref[2])
        wpnav_advance(s, a, x[0], x[1], x[2], vx, vy, vz, dt)
        _horizontal(s, a, x[0], x[1], vx, vy, psi, dt)
        _depth(s, a, x[2], vz, -accel_down, dt, now_ms, a[A_WPNAV_SPEED_UP] * 0.01, a[A_WPNAV_SPEED_DN] * 0.01,
               a[A_WPNAV_ACCEL_Z] * 0.01)
    else:
        # depth hold: a new depth setpoint replaces the target, which the depth controller's error limit may move
        for i in range(3):
            if first or ref[i] != s[AS_REF + i]:
                s[AS_REF + i] = ref[i]
                s[AS_POS_T + i] = ref[i]
        up = a[A_PILOT_SPEED_UP] * 0.01
        dn = (a[A_PILOT_SPEED_DN] if a[A_PILOT_SPEED_DN] > 0.0 else a[A_PILOT_SPEED_UP]) * 0.01
        _depth(s, a, x[2], vz, -accel_down, dt, now_ms, up, dn, a[A_PILOT_ACCEL_Z] * 0.01)
        s[AS_FWD] = 0.0
        s[AS_LAT] = 0.0
    return ok
