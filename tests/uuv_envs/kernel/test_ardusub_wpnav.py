"""GUIDED's waypoint navigator (kernel/ardusub_wpnav.py) against ArduPilot's own S-curve.

The reference, tests/data/scurve_reference.json, holds ten legs computed by ArduPilot's
``SCurve::calculate_track`` (libraries/AP_Math/SCurve.cpp of commit 90700977c5, compiled with the SITL
build's flags, in float32 and centimetres) and sampled every 0.05 s by ``move_from_time_pos_vel_accel``.
The emulation computes in float64 and metres. Tolerances: float32 carries 2^-24 = 6e-8 relative; the
leg's clock and positions accumulate it over 23 segments, and the file stores 7 significant digits
(1e-5 m at 30 m), so positions are held to 2e-6 of the leg's length plus 2e-6 m, speeds and
accelerations to 2e-5 of their limit plus 2e-6, and the segment times to 1e-5 s.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from uuv_envs.ardusub.controller import ArduSubController
from uuv_envs.kernel import ardusub_layout as L
from uuv_envs.kernel import ardusub_wpnav as W
from uuv_envs.vehicles import get_vehicle

REF = json.loads((Path(__file__).parents[2] / "data" / "scurve_reference.json").read_text())
CASES = {c["name"]: c for c in REF["cases"]}


def _leg(case: dict) -> tuple[np.ndarray, bool]:
    s = np.zeros(L.SEG_N * L.SEG_W)
    d = np.asarray(case["destination_m"], dtype=float)
    ok = W.leg_build(s, 0, float(np.linalg.norm(d)), case["track_vel_max"], case["track_accel_max"], case["jerk"], case["snap"])
    return s, ok


@pytest.mark.parametrize("name", sorted(CASES))
def test_segment_table_matches_ardupilot(name: str) -> None:
    case = CASES[name]
    s, ok = _leg(case)
    assert ok
    mine = s.reshape(L.SEG_N, L.SEG_W)
    ref = np.asarray(case["segments"], dtype=float)
    assert mine.shape == ref.shape == (23, 6)
    np.testing.assert_allclose(mine[:, L.SEG_T], ref[:, 0], atol=1e-5, rtol=2e-6)
    length = float(np.linalg.norm(case["destination_m"]))
    np.testing.assert_allclose(mine[:, L.SEG_P], ref[:, 5], atol=2e-6 + 2e-6 * length)
    np.testing.assert_allclose(mine[:, L.SEG_V], ref[:, 4], atol=2e-6 + 2e-5 * case["track_vel_max"])
    np.testing.assert_allclose(mine[:, L.SEG_A], ref[:, 3], atol=2e-6 + 2e-5 * case["track_accel_max"])
    # a segment of no duration has no kind in ArduPilot either (it is stored as constant jerk)
    timed = np.diff(ref[:, 0], prepend=0.0) > 1e-6
    np.testing.assert_array_equal(mine[timed, L.SEG_KIND], ref[timed, 1])


@pytest.mark.parametrize("name", sorted(CASES))
def test_trajectory_matches_ardupilot(name: str) -> None:
    case = CASES[name]
    s, _ = _leg(case)
    d = np.asarray(case["destination_m"], dtype=float)
    length = float(np.linalg.norm(d))
    unit = d / length
    t = np.asarray(case["t"], dtype=float)
    mine = np.array([W.leg_eval(s, 0, min(ti, s[(L.SEG_N - 1) * L.SEG_W + L.SEG_T])) for ti in t])
    pos = np.asarray(case["pos"], dtype=float)
    vel = np.asarray(case["vel"], dtype=float)
    acc = np.asarray(case["accel"], dtype=float)
    np.testing.assert_allclose(mine[:, 2, None] * unit, pos, atol=2e-6 + 2e-6 * length)
    np.testing.assert_allclose(mine[:, 1, None] * unit, vel, atol=2e-6 + 2e-5 * case["track_vel_max"])
    np.testing.assert_allclose(mine[:, 0, None] * unit, acc, atol=2e-6 + 2e-5 * case["track_accel_max"])


@pytest.mark.parametrize("name", sorted(CASES))
def test_kinematic_limits_match_ardupilot(name: str) -> None:
    c = CASES[name]
    dx, dy, dz_up = c["destination_m"]
    speed = W._kinematic_limit(dx, dy, dz_up, c["speed_xy"], c["speed_up"], c["speed_down"])
    accel = W._kinematic_limit(dx, dy, dz_up, c["accel_xy"], c["accel_z"], c["accel_z"])
    assert speed == pytest.approx(c["track_vel_max"], rel=1e-6)
    assert accel == pytest.approx(c["track_accel_max"], rel=1e-6)


def _packed(**values: float) -> np.ndarray:
    return ArduSubController(values).pack(get_vehicle("bluerov2-heavy").ardusub, horizontal=True, loop_hz=400.0)


def _leg_from_origin(a: np.ndarray, x: float, y: float, z: float) -> np.ndarray:
    """A navigator state at rest at the origin with a leg planned to ``(x, y, z)`` (NED, m)."""
    s = np.zeros(L.AS_SIZE)
    W.wpnav_reset(s, 0.0, 0.0, 0.0)
    W.wpnav_set_destination(s, a, x, y, z)
    return s


def _leg_end(s: np.ndarray) -> float:
    """The planned leg's duration, s."""
    return float(s[L.AS_WP_SEG + (L.SEG_N - 1) * L.SEG_W + L.SEG_T])


def test_jerk_and_snap_follow_the_attitude_limits() -> None:
    # ArduSub's defaults: no rate limit, so WPNAV_JERK; snap = J pi / (2 ATC_INPUT_TC) / 2 (cases A-G's 5.236)
    jerk, snap = W.wpnav_jerk_snap(_packed())
    assert jerk == pytest.approx(1.0)
    assert snap == pytest.approx(math.pi / (2 * 0.15) / 2, rel=1e-9)
    assert snap == pytest.approx(CASES["A"]["snap"], rel=1e-6)
    # a roll and pitch rate limit below WPNAV_JERK / g bounds the jerk; a small angular acceleration the snap
    jerk, snap = W.wpnav_jerk_snap(_packed(ATC_RATE_R_MAX=5.0, ATC_RATE_P_MAX=10.0, WPNAV_JERK=5.0))
    assert jerk == pytest.approx(math.radians(5.0) * 9.80665, rel=1e-9)
    _, snap = W.wpnav_jerk_snap(_packed(ATC_ACCEL_R_MAX=1000.0, ATC_ACCEL_P_MAX=2000.0))
    assert snap == pytest.approx(0.5 * math.radians(10.0) * 9.80665, rel=1e-9)


@pytest.mark.parametrize("name", ["A", "B", "F", "G"])
def test_a_destination_plans_the_reference_leg(name: str) -> None:
    """wpnav_set_destination with ArduSub's defaults plans cases A-G (NED: the reference's up is -z)."""
    c = CASES[name]
    dx, dy, dz_up = c["destination_m"]
    s = _leg_from_origin(_packed(), dx, dy, -dz_up)
    assert s[L.AS_WP_TRACK] == 1.0 and s[L.AS_WP_REACHED] == 0.0
    assert _leg_end(s) == pytest.approx(c["time_end_s"], abs=1e-5)


def test_the_target_walks_the_leg_and_the_leg_is_reached() -> None:
    """Flown by a vehicle that sits on its target, the target runs the leg in its own time and ends at rest on the destination."""
    a = _packed()
    s = _leg_from_origin(a, 3.0, 0.0, 0.0)
    dt = 1.0 / 400.0
    end = _leg_end(s)
    k = 0
    while s[L.AS_WP_REACHED] == 0.0 and k < 10000:
        p = s[L.AS_POS_T : L.AS_POS_T + 3].copy()
        v = s[L.AS_VEL_D : L.AS_VEL_D + 3].copy()
        W.wpnav_advance(s, a, p[0], p[1], p[2], v[0], v[1], v[2], dt)
        k += 1
    # on target and at its speed the clock runs at full rate: the leg takes its own duration
    assert k * dt == pytest.approx(end, abs=2 * dt)
    np.testing.assert_allclose(s[L.AS_POS_T : L.AS_POS_T + 3], [3.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(s[L.AS_VEL_D : L.AS_VEL_D + 3], 0.0, atol=1e-9)


def test_a_vehicle_that_lags_slows_the_clock() -> None:
    a = _packed()
    s = _leg_from_origin(a, 3.0, 0.0, 0.0)
    dt = 1.0 / 400.0
    for _ in range(800):  # a vehicle held at the origin
        W.wpnav_advance(s, a, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, dt)
    # the rate falls towards 0 with the time constant WPNAV_ACCEL / WPNAV_JERK (2.5 s): after 2 s below exp(-0.8) - margin
    assert s[L.AS_WP_SCALE] < 0.6
    assert s[L.AS_WP_TIME] < 2.0 * 0.85
    assert s[L.AS_WP_REACHED] == 0.0


def test_stopping_point_is_the_inverse_sqrt_controller_distance() -> None:
    a = _packed()  # WPNAV_SPEED 1 m/s, WPNAV_ACCEL 2.5 m/s^2
    from uuv_envs.kernel.ardusub_parts import inv_sqrt_controller

    kp = a[L.A_POSXY_P]
    d = inv_sqrt_controller(0.5, kp, 2.5)
    sx, sy, sz = W.wpnav_stopping_point(a, 1.0, 2.0, 3.0, 0.3, 0.4, 0.0)
    assert (sx, sy) == pytest.approx((1.0 + 0.6 * d, 2.0 + 0.8 * d))
    assert sz == pytest.approx(3.0)
    # climbing at 5 m/s stops no more than 3 m up; a speed above WPNAV_SPEED is taken at WPNAV_SPEED
    assert W.wpnav_stopping_point(a, 0.0, 0.0, 0.0, 0.0, 0.0, -5.0)[2] == pytest.approx(-3.0)
    assert W.wpnav_stopping_point(a, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0)[0] == pytest.approx(inv_sqrt_controller(1.0, kp, 2.5))
