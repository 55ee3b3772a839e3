"""Memory layout of the ArduSub controller emulation: its packed parameter vector and its state.

The kernel tells the two controllers apart by the length of the controller vector it is given:
:data:`~uuv_envs.gains.N_GAINS` (18) entries are the paper's six PIDs, :data:`A_SIZE` entries the
ArduSub controller (docs/ardusub.md). The vector holds ArduSub's parameters in ArduSub's own units
(``A_*`` below, named as the firmware names them), then the interface between ArduSub's motor
outputs and the vehicle's thrusters (frame factors, channel map, PWM-to-thrust curve), which the
vehicle file gives.

Per-axis blocks of the rate PIDs ``ATC_RAT_{RLL,PIT,YAW}_*`` (``A_RAT + R_N * axis``):
``[P, I, D, IMAX, FLTT, FLTE, FLTD, SMAX, PDMX, D_FF]``. ``FF`` is absent: ArduSub's rate
controller does not apply it (docs/ardusub.md section 2.3).
"""

from __future__ import annotations

# ---------------------------------------------------------------- the rate PID block
R_P, R_I, R_D, R_IMAX, R_FLTT, R_FLTE, R_FLTD, R_SMAX, R_PDMX, R_DFF = range(10)
R_N = 10

# ---------------------------------------------------------------- parameters (ArduSub units)
A_ANG_P = 0  # 3: ATC_ANG_{RLL,PIT,YAW}_P, 1/s
A_RAT = 3  # 3 x R_N: ATC_RAT_{RLL,PIT,YAW}_* (output per rad/s)
A_INPUT_TC = 33  # ATC_INPUT_TC, s
A_ACCEL_MAX = 34  # 3: ATC_ACCEL_{R,P,Y}_MAX, cdeg/s^2
A_RATE_MAX = 37  # 3: ATC_RATE_{R,P,Y}_MAX, deg/s (0: none)
A_SLEW_YAW = 40  # ATC_SLEW_YAW, cdeg/s
A_RATE_FF_ENAB = 41  # ATC_RATE_FF_ENAB
A_POSZ_P = 42  # PSC_POSZ_P, 1/s
A_VELZ = 43  # 7: PSC_VELZ_{P, I, D, IMAX, FLTE, FLTD, FF}
A_ACCZ = 50  # R_N: PSC_ACCZ_* (as a rate block; its FF follows)
A_ACCZ_FF = 60  # PSC_ACCZ_FF
A_POSXY_P = 61  # PSC_POSXY_P, 1/s
A_VELXY = 62  # 7: PSC_VELXY_{P, I, D, IMAX, FLTE, FLTD, FF}
A_PILOT_SPEED_UP = 69  # cm/s
A_PILOT_SPEED_DN = 70  # cm/s (0: PILOT_SPEED_UP)
A_PILOT_ACCEL_Z = 71  # cm/s^2
A_THST_HOVER = 72  # MOT_THST_HOVER
A_ANGLE_MAX = 73  # ANGLE_MAX, cdeg
A_PSC_ANGLE_MAX = 74  # PSC_ANGLE_MAX, deg (0: ANGLE_MAX)
A_WPNAV_SPEED = 75  # WPNAV_SPEED, cm/s: the horizontal speed limit of the position controller
A_WPNAV_ACCEL = 76  # WPNAV_ACCEL, cm/s^2
A_GYRO_FILTER = 77  # INS_GYRO_FILTER, Hz (0: none)
A_ACCEL_FILTER = 78  # INS_ACCEL_FILTER, Hz (0: none)
A_PWM_MIN = 79  # MOT_PWM_MIN, us
A_PWM_MAX = 80  # MOT_PWM_MAX, us
A_MOT_DIR = 81  # 8: MOT_{1..8}_DIRECTION
A_WPNAV_SPEED_UP = 89  # WPNAV_SPEED_UP, cm/s: GUIDED's climb speed limit
A_WPNAV_SPEED_DN = 90  # WPNAV_SPEED_DN, cm/s: its descent speed limit
A_WPNAV_ACCEL_Z = 91  # WPNAV_ACCEL_Z, cm/s^2: its vertical acceleration limit
A_WPNAV_JERK = 92  # WPNAV_JERK, m/s^3: the S-curve's jerk limit
A_WPNAV_RADIUS = 93  # WPNAV_RADIUS, cm: how near a leg's end the vehicle must be for the leg to count as reached
A_N_PARAMS = 94

# ---------------------------------------------------------------- mode and interface
A_HORIZONTAL = A_N_PARAMS  # 1.0: GUIDED (the waypoint navigator and the position controller fly x, y and depth); 0.0: depth hold
A_LOOP_HZ = A_HORIZONTAL + 1  # the controller's loop rate, Hz (the kernel's control rate)
A_N_MOTORS = A_LOOP_HZ + 1
A_FACTORS = A_N_MOTORS + 1  # 8 x 6: per motor [roll, pitch, yaw, throttle, forward, lateral] (the frame's mixing factors)
A_MOTOR_THRUSTER = A_FACTORS + 48  # 8: the vehicle thruster each motor output drives (-1: none)
A_MOTOR_SIGN = A_MOTOR_THRUSTER + 8  # 8: +1 if PWM above neutral pushes along that thruster's axis, -1 if against it
A_CURVE_N = A_MOTOR_SIGN + 8  # number of knots of the PWM-to-thrust curve
A_CURVE = A_CURVE_N + 1  # 2 x MAX_KNOTS: PWM knots (us), then thrust knots (N)
MAX_KNOTS = 32
A_SIZE = A_CURVE + 2 * MAX_KNOTS
MAX_MOTORS = 8

# ---------------------------------------------------------------- state
# an AC_PID: filtered target, filtered error, filtered derivative, integrator, reset pending,
# the last P and D outputs (the slew limiter's input), the target's derivative, then the slew
# limiter (S_*)
PID_TARGET, PID_ERROR, PID_DERIV, PID_INTEG, PID_RESET, PID_LAST_P, PID_LAST_D, PID_TDER = range(8)
PID_SLEW = 8
S_FILT, S_LAST, S_MAX_POS, S_MAX_NEG, S_POS_MS, S_NEG_MS, S_OUT, S_MOD, S_POS_IDX, S_NEG_IDX = range(10)
S_POS_STORED, S_NEG_STORED, S_POS_EV, S_NEG_EV = 10, 11, 12, 14  # S_POS_EV, S_NEG_EV: 2 event times each, ms
PID_N = PID_SLEW + 16

AS_RAT = 0  # 3 x PID_N: rate PIDs
AS_ACCZ = 3 * PID_N  # PID_N: vertical acceleration PID
AS_VELZ = AS_ACCZ + PID_N  # 4: AC_PID_Basic error, derivative, integrator, reset pending
AS_VELXY = AS_VELZ + 4  # 7: AC_PID_2D error (2), derivative (2), integrator (2), reset pending
AS_EULER_T = AS_VELXY + 7  # 3: attitude target, ZYX Euler angles, rad
AS_EULER_RATE_T = AS_EULER_T + 3  # 3: its Euler-angle rate, rad/s
AS_ANG_VEL_T = AS_EULER_RATE_T + 3  # 3: its body angular velocity (the feedforward), rad/s
AS_RATE_T = AS_ANG_VEL_T + 3  # 3: the rate controllers' target, rad/s (set by the mode, used next loop)
AS_THR_IN = AS_RATE_T + 3  # throttle demand 0..1 (set_throttle_out)
AS_THR_F = AS_THR_IN + 1  # its 2 Hz filter
AS_FWD = AS_THR_F + 1  # forward demand -1..1
AS_LAT = AS_FWD + 1  # lateral demand -1..1
AS_LIM_LO = AS_LAT + 1  # the mixer's throttle_lower limit flag
AS_LIM_HI = AS_LIM_LO + 1  # ... and throttle_upper
AS_LIM_XY = AS_LIM_HI + 1  # 2: the horizontal controller's limit vector
AS_GYRO_F = AS_LIM_XY + 2  # 6: the gyro's 2-pole filter delays, (d1, d2) per axis
AS_ACC_F = AS_GYRO_F + 6  # 6: the accelerometer's
AS_SAT = AS_ACC_F + 6  # 1.0 if a motor output sits at MOT_PWM_MIN or MAX
AS_STARTED = AS_SAT + 1  # 0.0 before the first loop
AS_LOOP = AS_STARTED + 1  # loops run, for the slew limiters' millisecond clock
AS_PWM = AS_LOOP + 1  # MAX_MOTORS: the last motor outputs, us
AS_REF = AS_PWM + MAX_MOTORS  # 3: the last position setpoint received (NED, m)
AS_POS_T = AS_REF + 3  # 3: the position controller's target (NED, m), which its error limit moves
AS_VEL_D = AS_POS_T + 3  # 3: its desired velocity (NED, m/s), the waypoint navigator's feedforward
AS_ACC_D = AS_VEL_D + 3  # 3: its desired acceleration (NED, m/s^2)
AS_VEL_T_XY = AS_ACC_D + 3  # 2: the horizontal velocity target of the last loop (m/s)
AS_ACC_T_XY = AS_VEL_T_XY + 2  # 2: the horizontal acceleration target of the last loop, after its limit (m/s^2)
# GUIDED's waypoint navigator (AC_WPNav) and its leg (SCurve), NED, m
AS_WP_ORIGIN = AS_ACC_T_XY + 2  # 3: the leg's origin
AS_WP_DEST = AS_WP_ORIGIN + 3  # 3: its destination
AS_WP_UNIT = AS_WP_DEST + 3  # 3: the unit vector from origin to destination
AS_WP_LEN = AS_WP_UNIT + 3  # the leg's length
AS_WP_TIME = AS_WP_LEN + 1  # the leg's clock, s
AS_WP_P = AS_WP_TIME + 1  # the distance along the leg at that time
AS_WP_SCALE = AS_WP_P + 1  # the clock's rate (AC_WPNav's track time scalar), 0..1
AS_WP_REACHED = AS_WP_SCALE + 1  # 1.0 once the leg is finished and the vehicle within WPNAV_RADIUS
AS_WP_TRACK = AS_WP_REACHED + 1  # 1.0 if the leg has a track (not of zero length)
AS_WP_SEG = AS_WP_TRACK + 1  # SEG_N x SEG_W: the S-curve's segments
SEG_N = 23  # SCurve's segments: start, acceleration (7), speed change (7, unused: empty), cruise, deceleration (7)
SEG_W = 6  # per segment: end time (s), kind, jerk (m/s^3), then acceleration, velocity, position at its end
SEG_T, SEG_KIND, SEG_J, SEG_A, SEG_V, SEG_P = range(SEG_W)
KIND_CONST, KIND_RISE, KIND_FALL = 0.0, 1.0, 2.0  # constant jerk; raised-cosine jerk rising from 0 to J; falling from J to 0
AS_SIZE = AS_WP_SEG + SEG_N * SEG_W
