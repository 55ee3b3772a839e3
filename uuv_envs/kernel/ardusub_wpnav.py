"""GUIDED mode's waypoint navigation in the ArduSub emulation: S-curve legs (docs/ardusub.md section 2).

In GUIDED a position setpoint does not move the position controller's target at once. ArduSub's
waypoint navigator (``AC_WPNav``) plans a straight leg from its last destination to the new one
and moves the target, with its velocity and acceleration as feedforward, along an S-curve
(``SCurve``): a speed profile whose jerk rises and falls in raised-cosine pulses, limited in snap,
jerk, acceleration and speed along the leg. Each loop the leg's clock advances by the loop time
times a rate (the *track time scalar*) that falls below one when the vehicle lags its target.

Written from the documented behaviour of ArduSub 4.7.0-dev (ArduPilot commit 90700977c5):
``libraries/AP_Math/SCurve.cpp`` (the segments, their kinematics, the times of a rest-to-rest
leg), ``libraries/AC_WPNav/AC_WPNav.cpp`` (``set_wp_destination``, ``advance_wp_target_along_track``,
the jerk and snap limits), ``libraries/AP_Math/control.cpp`` (``kinematic_limit``). No line of
ArduPilot is copied; the segment times are derived here (see :func:`_leg_times`). Only what GUIDED
position setpoints use is emulated: legs from rest to rest, without fast waypoints, splines, speed
changes along a leg or terrain.

Units are metres and seconds, NED, where the firmware works in centimetres, NEU.
"""

from __future__ import annotations

import math

import numba as nb

from uuv_envs.kernel.ardusub_layout import (
    A_ACCEL_MAX,
    A_INPUT_TC,
    A_POSXY_P,
    A_POSZ_P,
    A_RATE_MAX,
    A_WPNAV_ACCEL,
    A_WPNAV_ACCEL_Z,
    A_WPNAV_JERK,
    A_WPNAV_RADIUS,
    A_WPNAV_SPEED,
    A_WPNAV_SPEED_DN,
    A_WPNAV_SPEED_UP,
    AS_ACC_D,
    AS_POS_T,
    AS_VEL_D,
    AS_WP_DEST,
    AS_WP_LEN,
    AS_WP_ORIGIN,
    AS_WP_P,
    AS_WP_REACHED,
    AS_WP_SCALE,
    AS_WP_SEG,
    AS_WP_TIME,
    AS_WP_TRACK,
    AS_WP_UNIT,
    KIND_CONST,
    KIND_FALL,
    KIND_RISE,
    SEG_A,
    SEG_J,
    SEG_KIND,
    SEG_N,
    SEG_P,
    SEG_T,
    SEG_V,
    SEG_W,
)
from uuv_envs.kernel.ardusub_parts import GRAVITY, inv_sqrt_controller
from uuv_envs.kernel.layout import CALLED

__all__ = [
    "leg_build",
    "leg_eval",
    "wpnav_advance",
    "wpnav_jerk_snap",
    "wpnav_reset",
    "wpnav_set_destination",
    "wpnav_stopping_point",
]

DEG = math.pi / 180.0
STOP_UP_MAX = 3.0  # AC_PosControl's bound on the vertical stopping distance while climbing, m
STOP_DOWN_MAX = 2.0  # ... and while descending, m


# ------------------------------------------------------------------ one leg: SCurve
@nb.njit(**CALLED)
def _segment_at(kind, t, dur, jerk, a0, v0, p0):
    """Acceleration, velocity and position ``t`` s into a segment of ``kind`` and duration ``dur`` from (a0, v0, p0).

    A rising segment's jerk is ``J/2 (1 - cos(pi t / dur))``, a falling one's ``J/2 (1 + cos(pi t / dur))``,
    a constant one's ``J``; the three integrals are written out.
    """
    if kind == KIND_CONST or dur <= 0.0:
        j = jerk if kind == KIND_CONST else 0.0
        return a0 + j * t, v0 + a0 * t + 0.5 * j * t * t, p0 + v0 * t + 0.5 * a0 * t * t + j * t * t * t / 6.0
    h = 0.5 * jerk
    b = math.pi / dur
    sn = math.sin(b * t)
    cs = math.cos(b * t)
    sign = 1.0 if kind == KIND_RISE else -1.0  # the cosine term's sign: rising 1 - cos, falling 1 + cos
    acc = a0 + h * (t - sign * sn / b)
    vel = v0 + a0 * t + h * (0.5 * t * t - sign * (1.0 - cs) / (b * b))
    pos = p0 + v0 * t + 0.5 * a0 * t * t + h * (t * t * t / 6.0 - sign * (t / (b * b) - sn / (b * b * b)))
    return acc, vel, pos


@nb.njit(**CALLED)
def _append(s, o, i, kind, dur, jerk):
    """Write segment ``i`` after segment ``i - 1``; a segment of no duration repeats the last one's end. Returns ``i + 1``."""
    q = o + (i - 1) * SEG_W
    r = o + i * SEG_W
    if dur > 0.0:
        acc, vel, pos = _segment_at(kind, dur, dur, jerk, s[q + SEG_A], s[q + SEG_V], s[q + SEG_P])
        s[r + SEG_T] = s[q + SEG_T] + dur
        s[r + SEG_KIND] = kind
        s[r + SEG_J] = jerk
    else:
        acc, vel, pos = s[q + SEG_A], s[q + SEG_V], s[q + SEG_P]
        s[r + SEG_T] = s[q + SEG_T]
        s[r + SEG_KIND] = KIND_CONST
        s[r + SEG_J] = jerk if kind == KIND_CONST else 0.0
    s[r + SEG_A] = acc
    s[r + SEG_V] = vel
    s[r + SEG_P] = pos
    return i + 1


@nb.njit(**CALLED)
def _pulse(s, o, i, tj, jerk, hold):
    """A jerk pulse: jerk rising to ``jerk`` over ``tj``, held for ``hold``, falling back over ``tj``."""
    i = _append(s, o, i, KIND_RISE, tj, jerk)
    i = _append(s, o, i, KIND_CONST, hold, jerk)
    return _append(s, o, i, KIND_FALL, tj, jerk)


@nb.njit(**CALLED)
def _cruise_root(am, t1, half):
    """The time at constant acceleration ``am`` that covers ``half`` with two pulses of duration ``t1`` each.

    From rest, a pulse that raises the acceleration from 0 to ``am`` lasts ``t1 = tj + am / J`` and adds
    ``am t1 / 2`` of speed; pulse, ``t4`` at ``am``, pulse cover ``am t1^2 + 1.5 am t1 t4 + am t4^2 / 2``
    (the pulses' shape terms cancel, each pulse being antisymmetric about its middle). Setting that to
    ``half`` gives the quadratic's positive root.
    """
    return -1.5 * t1 + math.sqrt(0.25 * t1 * t1 + 2.0 * half / am)


@nb.njit(**CALLED)
def _accel_for_length(jm, tj, half):
    """The peak acceleration ``A`` (> 0) whose pulse pair, with no constant-acceleration time, covers ``half``.

    Solves ``A (tj + A / J)^2 = half`` (increasing and convex in A > 0) by Newton's method from above.
    """
    x = max(jm * tj, (half * jm * jm) ** (1.0 / 3.0)) * 1.01 + 1e-12
    for _ in range(60):
        t1 = tj + x / jm
        f = x * t1 * t1 - half
        d = t1 * t1 + 2.0 * x * t1 / jm
        step = f / d
        x -= step
        if abs(step) <= 1e-14 * max(x, 1e-12):
            break
    return x


@nb.njit(**CALLED)
def _leg_times(snap, jerk, accel, speed, half):
    """``(J, tj, t2, t4, t6)`` of the half leg from rest: the peak jerk, the jerk rise time, and the three hold times.

    The half leg of length ``half`` accelerates from rest towards ``speed`` in a pulse (jerk up to J
    and back in ``2 tj + t2``), ``t4`` at constant acceleration and a pulse down (``2 tj + t6``). The
    rise time follows from the snap limit (``tj = J pi / (2 snap)``); when the limits do not let the
    jerk reach J the pulse is shortened, else the acceleration is lowered until both the speed and the
    length fit, as SCurve's ``calculate_path`` decides for a start at rest. All zero if a limit is not positive.
    """
    if not (snap > 0.0 and jerk > 0.0 and accel > 0.0 and speed > 0.0 and half > 0.0):
        return 0.0, 0.0, 0.0, 0.0, 0.0
    jm = jerk
    am = accel
    tj = jm * math.pi / (2.0 * snap)
    at = min(am, speed / (2.0 * tj), half / (4.0 * tj * tj))
    if abs(at) < jm * tj:
        # the jerk pulse cannot reach its peak: shorten it to what the length, speed and acceleration allow
        tj = min(tj, (half * math.pi / (8.0 * snap)) ** 0.25, (speed * math.pi / (4.0 * snap)) ** (1.0 / 3.0),
                 math.sqrt(am * math.pi / (2.0 * snap)))
        jm = 2.0 * snap * tj / math.pi
        am = jm * tj
        if speed <= 2.0 * am * tj or half <= 4.0 * am * tj * tj:
            t2 = t4 = t6 = 0.0
        else:
            t1 = tj + am / jm
            t2 = 0.0
            t4 = max(0.0, min(speed / am - t1, _cruise_root(am, t1, half)))
            t6 = 0.0
    else:
        t1 = tj + am / jm
        if speed < am * t1 or half < am * t1 * t1:
            # neither the speed nor the length leaves room for constant acceleration: lower it
            am_speed = 0.5 * jm * (math.sqrt(tj * tj + 4.0 * speed / jm) - tj)
            am = min(am, am_speed, _accel_for_length(jm, tj, half))
            t2 = am / jm - tj
            t4 = 0.0
            t6 = t2
        else:
            t2 = am / jm - tj
            t4 = max(0.0, min(speed / am - t1, _cruise_root(am, t1, half)))
            t6 = t2
    for v in (jm, tj, t2, t4, t6):
        if not math.isfinite(v) or v < 0.0:
            return 0.0, 0.0, 0.0, 0.0, 0.0
    return jm, tj, t2, t4, t6


@nb.njit(**CALLED)
def leg_build(s, o, length, speed, accel, jerk, snap):
    """Fill the segment table ``s[o:o + SEG_N * SEG_W]`` of a leg of ``length`` from rest to rest.

    Returns False (a zero-length leg) if the limits give no path. The table is SCurve's 23
    segments: the start, the acceleration (pulse, hold, pulse), seven empty speed-change segments, the
    cruise, and the deceleration (the acceleration reversed); a leg too short to reach ``speed``
    cruises for no time.
    """
    for k in range(SEG_W):
        s[o + k] = 0.0
    s[o + SEG_KIND] = KIND_CONST
    jm, tj, t2, t4, t6 = _leg_times(snap, jerk, accel, speed, 0.5 * length)
    if jm <= 0.0:
        return False
    i = _pulse(s, o, 1, tj, jm, t2)
    i = _append(s, o, i, KIND_CONST, t4, 0.0)
    i = _pulse(s, o, i, tj, -jm, t6)
    s[o + (i - 1) * SEG_W + SEG_A] = 0.0
    for _ in range(7):
        i = _append(s, o, i, KIND_CONST, 0.0, 0.0)
    q = o + (i - 1) * SEG_W
    v_top = s[q + SEG_V]
    if not v_top > 0.0:
        return False
    i = _append(s, o, i, KIND_CONST, max(0.0, (length - 2.0 * s[q + SEG_P]) / v_top), 0.0)
    i = _pulse(s, o, i, tj, -jm, t6)
    i = _append(s, o, i, KIND_CONST, t4, 0.0)
    i = _pulse(s, o, i, tj, jm, t2)
    last = o + (SEG_N - 1) * SEG_W
    s[last + SEG_A] = 0.0
    s[last + SEG_V] = 0.0
    for k in range(SEG_N * SEG_W):
        if not math.isfinite(s[o + k]):
            return False
    return True


@nb.njit(**CALLED)
def leg_eval(s, o, t):
    """Acceleration, velocity and distance along the leg at its time ``t`` (at the end after its last segment)."""
    i = 0
    while i < SEG_N and s[o + i * SEG_W + SEG_T] <= t:
        i += 1
    if i == 0 or i == SEG_N:
        r = o + (SEG_N - 1 if i == SEG_N else 0) * SEG_W
        return s[r + SEG_A], s[r + SEG_V], max(0.0, s[r + SEG_P])
    r = o + i * SEG_W
    q = r - SEG_W
    acc, vel, pos = _segment_at(s[r + SEG_KIND], t - s[q + SEG_T], s[r + SEG_T] - s[q + SEG_T], s[r + SEG_J],
                                s[q + SEG_A], s[q + SEG_V], s[q + SEG_P])
    return acc, vel, max(0.0, pos)


@nb.njit(**CALLED)
def _kinematic_limit(dx, dy, dz_up, max_xy, max_up, max_down):
    """The largest speed (or acceleration) along a direction that respects the horizontal and vertical limits."""
    n = math.sqrt(dx * dx + dy * dy + dz_up * dz_up)
    if n == 0.0 or max_xy == 0.0 or max_up == 0.0 or max_down == 0.0:
        return 0.0
    max_xy = abs(max_xy)
    max_up = abs(max_up)
    max_down = abs(max_down)
    xy = math.hypot(dx, dy) / n
    z = dz_up / n
    if xy == 0.0:
        return max_up if z > 0.0 else max_down
    if z == 0.0:
        return max_xy
    lim = max_up if z > 0.0 else max_down
    if abs(z / xy) < lim / max_xy:
        return max_xy / xy
    return abs(lim / z)


# ------------------------------------------------------------------ the navigator: AC_WPNav
@nb.njit(**CALLED)
def wpnav_jerk_snap(a):
    """The S-curve's jerk (m/s^3) and snap (m/s^4) limits: WPNAV_JERK within what the attitude controller can follow."""
    jerk_param = a[A_WPNAV_JERK] if a[A_WPNAV_JERK] > 0.0 else _accel_cmss(a)  # the firmware's fallback, in its units
    jerk = min(a[A_RATE_MAX] * DEG, a[A_RATE_MAX + 1] * DEG) * GRAVITY
    jerk = jerk_param if jerk == 0.0 else min(jerk, jerk_param)
    snap = jerk * math.pi / (2.0 * max(a[A_INPUT_TC], 0.1))
    tilt = min(a[A_ACCEL_MAX] * 0.01 * DEG, a[A_ACCEL_MAX + 1] * 0.01 * DEG) * GRAVITY
    if tilt > 0.0:
        snap = min(snap, tilt)
    return jerk, 0.5 * snap


@nb.njit(**CALLED)
def _accel_cmss(a):
    return a[A_WPNAV_ACCEL] if a[A_WPNAV_ACCEL] > 0.0 else 250.0


@nb.njit(**CALLED)
def _speed_ms(a):
    return max(a[A_WPNAV_SPEED], 10.0) * 0.01


@nb.njit(**CALLED)
def wpnav_stopping_point(a, px, py, pz, vx, vy, vz):
    """Where the vehicle would stop (NED, m): ``AC_PosControl``'s horizontal and vertical stopping points in GUIDED."""
    sx = px
    sy = py
    v = math.hypot(vx, vy)
    kp = a[A_POSXY_P]
    if v > 0.0:
        d = inv_sqrt_controller(min(v, _speed_ms(a)), kp, _accel_cmss(a) * 0.01)
        if d > 0.0:
            sx += vx * d / v
            sy += vy * d / v
    kpz = a[A_POSZ_P]
    accz = a[A_WPNAV_ACCEL_Z] * 0.01
    sz = pz
    if kpz > 0.0 and accz > 0.0:
        up = inv_sqrt_controller(-vz, kpz, accz)  # climbing is -z
        sz = pz - min(STOP_UP_MAX, max(-STOP_DOWN_MAX, up))
    return sx, sy, sz


@nb.njit(**CALLED)
def wpnav_reset(s, x, y, z):
    """``wp_and_spline_init``: no leg, origin and destination at ``(x, y, z)``, the clock at full rate, reached."""
    for i in range(3):
        s[AS_WP_UNIT + i] = 0.0
    s[AS_WP_ORIGIN] = s[AS_WP_DEST] = x
    s[AS_WP_ORIGIN + 1] = s[AS_WP_DEST + 1] = y
    s[AS_WP_ORIGIN + 2] = s[AS_WP_DEST + 2] = z
    s[AS_WP_LEN] = 0.0
    s[AS_WP_TIME] = 0.0
    s[AS_WP_P] = 0.0
    s[AS_WP_SCALE] = 1.0
    s[AS_WP_REACHED] = 1.0
    s[AS_WP_TRACK] = 0.0


@nb.njit(**CALLED)
def wpnav_set_destination(s, a, x, y, z):
    """``set_wp_destination``: a new leg from the last destination to ``(x, y, z)`` (NED, m).

    The caller re-initialises the navigator and the position controller at the stopping point first
    if the last leg was not reached (:func:`wpnav_reset`), as the firmware does.
    """
    for i in range(3):
        s[AS_WP_ORIGIN + i] = s[AS_WP_DEST + i]
    s[AS_WP_DEST] = x
    s[AS_WP_DEST + 1] = y
    s[AS_WP_DEST + 2] = z
    dx = x - s[AS_WP_ORIGIN]
    dy = y - s[AS_WP_ORIGIN + 1]
    dz = z - s[AS_WP_ORIGIN + 2]
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    s[AS_WP_TIME] = 0.0
    s[AS_WP_P] = 0.0
    s[AS_WP_REACHED] = 0.0
    s[AS_WP_TRACK] = 0.0
    s[AS_WP_LEN] = 0.0
    for i in range(3):
        s[AS_WP_UNIT + i] = 0.0
    if length == 0.0:
        return
    up = a[A_WPNAV_SPEED_UP] * 0.01
    down = a[A_WPNAV_SPEED_DN] * 0.01
    accz = a[A_WPNAV_ACCEL_Z] * 0.01
    speed = _kinematic_limit(dx, dy, -dz, _speed_ms(a), up, down)
    accel = _kinematic_limit(dx, dy, -dz, _accel_cmss(a) * 0.01, accz, accz)
    jerk, snap = wpnav_jerk_snap(a)
    if leg_build(s, AS_WP_SEG, length, speed, accel, jerk, snap):
        s[AS_WP_TRACK] = 1.0
        s[AS_WP_LEN] = length
        s[AS_WP_UNIT] = dx / length
        s[AS_WP_UNIT + 1] = dy / length
        s[AS_WP_UNIT + 2] = dz / length


@nb.njit(**CALLED)
def wpnav_advance(s, a, px, py, pz, vx, vy, vz, dt):
    """``advance_wp_target_along_track``: the position controller's target, velocity and acceleration for this loop.

    The clock's rate follows, with the time constant WPNAV_ACCEL / WPNAV_JERK, how well the vehicle
    keeps up: ``0.05 + (v_along - kP e_along) / |v_desired|`` bounded to 0..1, from the last loop's
    desired velocity, the position error along it and the vehicle's velocity along it. Writes
    ``s[AS_POS_T:]``, ``s[AS_VEL_D:]`` and ``s[AS_ACC_D:]``.
    """
    vdx = s[AS_VEL_D]
    vdy = s[AS_VEL_D + 1]
    vdz = s[AS_VEL_D + 2]
    vd = math.sqrt(vdx * vdx + vdy * vdy + vdz * vdz)
    rate = 1.0
    if vd > 0.0:
        ux = vdx / vd
        uy = vdy / vd
        uz = vdz / vd
        err = (s[AS_POS_T] - px) * ux + (s[AS_POS_T + 1] - py) * uy + (s[AS_POS_T + 2] - pz) * uz
        along = vx * ux + vy * uy + vz * uz
        rate = min(1.0, max(0.0, 0.05 + (along - a[A_POSXY_P] * err) / vd))
    tc = 0.01 * _accel_cmss(a) / a[A_WPNAV_JERK] if a[A_WPNAV_JERK] != 0.0 else 1.0
    s[AS_WP_SCALE] += (rate - s[AS_WP_SCALE]) * (dt / tc)
    acc = 0.0
    vel = 0.0
    pos = 0.0
    finished = True
    if s[AS_WP_TRACK] != 0.0:
        t_end = s[AS_WP_SEG + (SEG_N - 1) * SEG_W + SEG_T]
        s[AS_WP_TIME] = min(s[AS_WP_TIME] + s[AS_WP_SCALE] * dt, t_end)
        acc, vel, pos = leg_eval(s, AS_WP_SEG, s[AS_WP_TIME])
        s[AS_WP_P] = pos
        finished = s[AS_WP_TIME] >= t_end or pos >= s[AS_WP_LEN]
    for i in range(3):
        u = s[AS_WP_UNIT + i]
        s[AS_POS_T + i] = s[AS_WP_ORIGIN + i] + u * pos
        s[AS_VEL_D + i] = u * vel
        s[AS_ACC_D + i] = u * acc
    if s[AS_WP_REACHED] == 0.0 and finished:
        ex = px - s[AS_WP_DEST]
        ey = py - s[AS_WP_DEST + 1]
        ez = pz - s[AS_WP_DEST + 2]
        radius = max(a[A_WPNAV_RADIUS], 5.0) * 0.01
        if ex * ex + ey * ey + ez * ez <= radius * radius:
            s[AS_WP_REACHED] = 1.0
