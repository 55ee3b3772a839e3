"""The SITL JSON bridge against a scripted ArduPilot side: the packets SIM_JSON.cpp sends, the replies it can read.

Nothing here runs SITL: the packets are built as ArduPilot builds them (``<HHI16H``: magic, frame_rate,
frame_count, 16 pulse widths) and each reply is read both as JSON and the way ArduPilot's string-search parser
reads it (a value two characters after its key).
"""

from __future__ import annotations

import dataclasses
import json
import socket
import struct
import threading

import numpy as np
import pytest

from uuv_envs.ardusub.json_bridge import GRAVITY_MSS, MAGIC_16, MAGIC_32, BridgeConfig, JsonBridge, main
from uuv_envs.kernel.integration import generalised_force
from uuv_envs.kernel.packing import pack_plant
from uuv_envs.params import PlantConfig
from uuv_envs.vehicles import get_vehicle

VEHICLE = get_vehicle("bluerov2-heavy")
NEUTRAL = [1500] * 16
RATE = 400


def packet(count: int, pwm=NEUTRAL, rate: int = RATE, magic: int = MAGIC_16) -> bytes:
    return struct.pack("<HHI16H", magic, rate, count, *pwm)


def fly(bridge: JsonBridge, frames: int, pwm=NEUTRAL, start: int = 0, rate: int = RATE) -> list[dict]:
    """Send frames ``start .. start + frames - 1``; the replies, parsed."""
    return [json.loads(bridge.handle(packet(k, pwm, rate))) for k in range(start, start + frames)]


def pwm_with(output: int, us: int) -> list[int]:
    pwm = list(NEUTRAL)
    pwm[output] = us
    return pwm


def ardupilot_reads(line: str, section: str, key: str) -> list[float]:
    """The value of ``section``/``key`` as SIM_JSON.cpp's parser finds it: string search, value 2 characters after the key."""
    p = line.find(section) + len(section) + 1  # a section of "" starts the search one character in
    p = line.find(key, p)
    assert p >= 0, f"{section}/{key} not found"
    text = line[p + len(key) + 2 :]
    if text.startswith("["):
        return [float(v) for v in text[1 : text.index("]")].split(",")]
    return [float(text[: min(text.find(","), text.find("}"))])]


def kinematic_accel(reply: dict) -> np.ndarray:
    """Body-axes acceleration dv/dt + w x v from the reply: the specific force plus gravity in body axes, R(q)^T [0, 0, g]."""
    w, a, b, c = reply["quaternion"]
    g_body = GRAVITY_MSS * np.array([2.0 * (a * c - b * w), 2.0 * (b * c + a * w), 1.0 - 2.0 * (a * a + b * b)])
    return np.array(reply["imu"]["accel_body"]) + g_body


# ---------------------------------------------------------------------------- the reply line
def test_the_reply_is_one_json_line_that_ardupilots_parser_reads():
    raw = JsonBridge().handle(packet(0))
    line = raw.decode("ascii")
    # a line end before (ArduPilot parses only between two line ends) and after, and none inside
    assert line.startswith("\n") and line.endswith("\n") and line.count("\n") == 2
    assert ": " not in line and " " not in line
    reply = json.loads(line)
    assert set(reply) == {"timestamp", "imu", "position", "velocity", "quaternion"}
    assert set(reply["imu"]) == {"gyro", "accel_body"}
    body = line.strip()
    for section, key, size in [("", "timestamp", 1), ("imu", "gyro", 3), ("imu", "accel_body", 3), ("", "position", 3),
                               ("", "velocity", 3), ("", "quaternion", 4)]:
        value = ardupilot_reads(body, section, key)
        expected = reply[section][key] if section else reply[key]
        assert value == (expected if isinstance(expected, list) else [expected]) and len(value) == size


def test_the_first_frame_at_rest_reads_gravity_plus_the_plants_own_acceleration():
    """All motors at 1500: the BlueROV2's plant still moves (its water current and buoyancy), so the accelerometer
    reads [0, 0, -g] plus the acceleration the plant itself shows at t = h: v(2h) / 2h from rest (central difference)."""
    r1, r2 = fly(JsonBridge(), 2)
    h = 1.0 / RATE
    q = np.array(r1["quaternion"])
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
    assert r1["timestamp"] == pytest.approx(h, abs=2e-10)  # + 0.1 ns (the clock's margin)
    plant_accel = np.array(r2["velocity"]) / (2.0 * h)  # level to 1e-8 rad, so body and NED axes agree
    expected = np.array([0.0, 0.0, -GRAVITY_MSS]) + plant_accel
    # the central difference errs by h^2 |a''| / 6: about 2e-4 of the 3.9 m/s^2 the current gives
    np.testing.assert_allclose(r1["imu"]["accel_body"], expected, rtol=1e-3, atol=1e-4)
    assert np.abs(r1["imu"]["gyro"]).max() < 1e-4
    assert r1["position"][2] == pytest.approx(10.0, abs=1e-5)  # the depth offset


def test_without_a_current_the_vehicle_at_rest_has_no_horizontal_acceleration():
    (r1,) = fly(JsonBridge(plant=PlantConfig(current_mps=(0.0, 0.0, 0.0))), 1)
    assert abs(r1["imu"]["accel_body"][0]) < 1e-3 and abs(r1["imu"]["accel_body"][1]) < 1e-3


def test_the_timestamp_advances_by_one_frame_of_the_packets_rate():
    bridge = JsonBridge()
    stamps = [r["timestamp"] for r in fly(bridge, 10)]
    np.testing.assert_allclose(np.diff(stamps), 1.0 / RATE, rtol=0, atol=2e-10)  # + 0.1 ns a frame (the margin)
    later = [r["timestamp"] for r in fly(bridge, 5, start=10, rate=1200)]  # ArduPilot moved its rate
    assert later[0] - stamps[-1] == pytest.approx(1.0 / 1200, abs=1e-6)  # in whole microseconds: 833 or 834 us
    np.testing.assert_allclose(np.diff(later), 1.0 / 1200, rtol=0, atol=1e-6)
    assert bridge.time_s == pytest.approx(10 / RATE + 5 / 1200, abs=1e-12)
    assert bridge.stats.frames == bridge.stats.integrated == 15


def ardupilot_clock_us(stamps: list[float], start_us: int) -> list[int]:
    """ArduPilot's microsecond clock fed these timestamps: SIM_JSON.cpp's ``time_now_us += deltat * 1.0e6`` on a
    uint64, i.e. the double sum truncated to an integer each frame (a step that goes back adds nothing)."""
    clock, last, out = start_us, 0.0, []
    for t in stamps:
        deltat = t - last if t >= last else 0.0
        clock = int(float(clock) + deltat * 1.0e6)
        last = t
        out.append(clock)
    return out


@pytest.mark.parametrize("rate", [400, 1200, 333])
def test_ardupilots_truncating_clock_advances_by_the_plants_whole_microseconds(rate):
    """100 s of frames: ArduPilot's clock, which truncates each step to whole microseconds, must read the plant's time
    to the microsecond at every frame (at 400 Hz: exactly 2500 us a frame). Timestamps of k / 400 lose a microsecond
    in 18 % of the frames, and ArduPilot's 400 Hz loop then skips a frame and runs twice in the next."""
    bridge = JsonBridge()
    bridge.hold(True)  # time advances, nothing is integrated: the clock alone
    frames = 100 * rate
    stamps = [json.loads(bridge.handle(packet(k, rate=rate)))["timestamp"] for k in range(frames)]
    start = 1_234_567  # ArduPilot's clock at the first frame: any value
    clock = np.array(ardupilot_clock_us(stamps, start)) - start
    plant_us = np.round(np.arange(1, frames + 1) * 1e6 / rate).astype(int)
    np.testing.assert_array_equal(clock, plant_us)
    assert bridge.time_s == pytest.approx(100.0, abs=1e-9)
    assert stamps[-1] - bridge.time_s == pytest.approx(frames * 1e-10, abs=1e-9)  # the margin: 0.1 ns a frame


# ---------------------------------------------------------------------------- frame counting
def test_a_repeated_frame_gets_the_same_bytes_and_does_not_integrate():
    bridge = JsonBridge()
    fly(bridge, 3)
    first = bridge.handle(packet(3))
    state = bridge.state
    assert bridge.handle(packet(3)) == first
    assert bridge.handle(packet(3, pwm_with(0, 1900))) == first  # a resend: the pulses are not read again
    np.testing.assert_array_equal(bridge.state, state)
    assert (bridge.stats.duplicates, bridge.stats.frames) == (2, 4)


def test_a_frame_count_that_goes_back_is_a_restarted_ardupilot():
    bridge = JsonBridge()
    fly(bridge, 20, pwm_with(0, 1800))
    assert bridge.handle(packet(0)) == JsonBridge().handle(packet(0))  # time and plant from the start, then one frame
    assert json.loads(bridge.handle(packet(1)))["timestamp"] == pytest.approx(2.0 / RATE, abs=1e-9)
    assert bridge.stats.resets == 1


def test_skipped_frame_numbers_are_counted_and_one_frame_is_integrated():
    bridge = JsonBridge()
    fly(bridge, 2)
    reply = json.loads(bridge.handle(packet(6)))
    assert reply["timestamp"] == pytest.approx(3.0 / RATE, abs=1e-9)
    assert (bridge.stats.missed, bridge.stats.integrated) == (4, 3)


def test_a_bridge_meeting_a_running_sitl_takes_its_first_frame_number_as_is():
    bridge = JsonBridge()
    fly(bridge, 2, start=5000)
    assert (bridge.stats.missed, bridge.stats.resets, bridge.stats.frames) == (0, 0, 2)


@pytest.mark.parametrize(
    "bad, reason",
    [
        (b"\x1a", "unknown magic"),
        (struct.pack("<HHI16H", 1234, RATE, 0, *NEUTRAL), "unknown magic"),
        (packet(0)[:-1], "wrong length"),
        (packet(0) + b"\x00", "wrong length"),
        (packet(0, rate=0), "frame_rate 0"),
    ],
)
def test_bad_packets_are_ignored_and_counted(bad, reason):
    bridge = JsonBridge()
    assert bridge.handle(bad) is None and bridge.handle(bad) is None
    assert bridge.stats.ignored == 2 and bridge.stats.frames == 0 and bridge.time_s == 0.0
    ((text, n),) = bridge.stats.reasons.items()
    assert reason in text and n == 2
    assert json.loads(bridge.handle(packet(0)))["timestamp"] == pytest.approx(1.0 / RATE)  # and the next frame is served


def test_a_32_channel_packet_is_refused_with_a_counted_reason():
    bridge = JsonBridge()
    wide = struct.pack("<HHI32H", MAGIC_32, RATE, 0, *([1500] * 32))
    with pytest.warns(RuntimeWarning, match="32-channel"):
        assert bridge.handle(wide) is None
    ((text, n),) = bridge.stats.reasons.items()
    assert "29569" in text and "16" in text and n == 1 and bridge.stats.ignored == 1


def test_handle_refuses_what_is_not_bytes():
    with pytest.raises(TypeError, match="'packet' parameter of JsonBridge.handle must be bytes"):
        JsonBridge().handle("hello")


# ---------------------------------------------------------------------------- thrust wiring
@pytest.mark.parametrize("output", range(8))
def test_full_pwm_on_one_motor_output_accelerates_the_vehicle_along_its_thrusters_column(output):
    """Channel ``output + 1`` at 1900 us, the others at 1500, against the same frames at 1500: the driven thruster
    (and only it) builds up ``sign * thrust(1900)`` through its lag, and the body acceleration changes by
    (M^-1 B f)[0:3] of the thrust f built up. Without a current and after 2 frames the damping of the velocity the
    thrust has added changes that by under 0.3 % (the current's quadratic damping would add 2 %): 1 % is allowed."""
    ard = VEHICLE.ardusub
    frames = 2
    still = PlantConfig(current_mps=(0.0, 0.0, 0.0))
    neutral, driven = JsonBridge(plant=still), JsonBridge(plant=still)
    r0 = fly(neutral, frames)[-1]
    r1 = fly(driven, frames, pwm_with(output, 1900))[-1]
    f = driven.state[13:]
    j = ard.motor_thrusters[output]
    tau_s = VEHICLE.thrusters.time_constant_s
    built = ard.motor_signs[output] * float(ard.thrust(1900.0)) * (1.0 - np.exp(-frames / RATE / tau_s))
    assert f[j] == pytest.approx(built, rel=1e-9)
    assert np.all(np.delete(f, j) == 0.0) and np.all(neutral.state[13:] == 0.0)
    tau = np.zeros(6)
    p = pack_plant(driven.plant)
    generalised_force(p, f, tau)
    np.testing.assert_allclose(tau, driven.plant.thrusters.plant_matrix[:, j] * f[j], rtol=1e-12, atol=1e-12)
    expected = (np.linalg.inv(driven.plant.vehicle.mass_matrix) @ tau)[:3]
    change = kinematic_accel(r1) - kinematic_accel(r0)
    assert change @ expected / (np.linalg.norm(change) * np.linalg.norm(expected)) > 0.999
    np.testing.assert_allclose(change, expected, rtol=0, atol=1e-2 * np.linalg.norm(expected))


def test_a_pulse_of_zero_counts_as_1500_and_channels_past_the_motors_are_not_read():
    reply = JsonBridge().handle(packet(0))
    assert JsonBridge().handle(packet(0, [0] * 16)) == reply
    assert JsonBridge().handle(packet(0, [1500] * 8 + [1900] * 8)) == reply


# ---------------------------------------------------------------------------- hold, state, trail
def test_hold_keeps_the_state_while_time_advances_and_release_moves_on():
    bridge = JsonBridge()
    x = bridge.state
    x[0:3] = [1.0, -2.0, 0.5]
    x[3:7] = [np.cos(0.2), 0.0, 0.0, np.sin(0.2)]  # yawed 0.4 rad
    bridge.set_state(x)
    bridge.hold(True)
    assert bridge.held
    replies = fly(bridge, 10, pwm_with(0, 1900))
    np.testing.assert_array_equal(bridge.state, x)
    assert replies[-1]["timestamp"] == pytest.approx(10 / RATE, abs=2e-9)  # + 0.1 ns a frame
    for r in replies:  # clamped where it is: no motion, the accelerometer reads gravity alone
        assert r["velocity"] == [0.0, 0.0, 0.0] and r["imu"]["gyro"] == [0.0, 0.0, 0.0]
        np.testing.assert_allclose(r["imu"]["accel_body"], [0.0, 0.0, -GRAVITY_MSS], atol=1e-12)
        np.testing.assert_allclose(r["position"], [1.0, -2.0, 10.5])
    assert (bridge.stats.held_frames, bridge.stats.integrated) == (10, 0)
    bridge.hold(False)
    fly(bridge, 1, pwm_with(0, 1900), start=10)
    assert not np.array_equal(bridge.state, x) and bridge.stats.integrated == 1


def test_set_state_renormalises_the_quaternion_and_reset_returns_to_rest():
    bridge = JsonBridge()
    x = bridge.state
    x[3] = 1.0 + 5e-4
    bridge.set_state(x)
    assert np.linalg.norm(bridge.state[3:7]) == pytest.approx(1.0, abs=1e-15)
    fly(bridge, 3)
    bridge.reset()
    expected = np.zeros(13 + bridge.n_thrusters)
    expected[3] = 1.0
    np.testing.assert_array_equal(bridge.state, expected)
    assert bridge.time_s == 0.0 and bridge.handle(packet(0)) == JsonBridge().handle(packet(0))


def test_the_trail_records_each_integrated_frame():
    bridge = JsonBridge()
    fly(bridge, 2)
    bridge.record(True)
    fly(bridge, 5, pwm_with(2, 1700), start=2)
    bridge.hold(True)
    fly(bridge, 2, start=7)  # held frames move nothing: not recorded
    trail = bridge.trail()
    assert trail.time_s.shape == (5,) and trail.state.shape == (5, 21) and trail.pwm.shape == (5, 16)
    np.testing.assert_allclose(trail.time_s, np.arange(3, 8) / RATE, atol=1e-12)
    assert np.all(trail.pwm[:, 2] == 1700) and trail.pwm.dtype == np.uint16
    np.testing.assert_array_equal(trail.state[-1], bridge.state)
    bridge.record(False)
    bridge.hold(False)
    fly(bridge, 2, start=9)
    assert bridge.trail().time_s.size == 5
    bridge.record(True)
    assert bridge.trail().time_s.size == 0 and bridge.trail().state.shape == (0, 21)


def test_the_reported_position_is_the_integral_of_the_reported_ned_velocity():
    """One motor at 1750 us for 1 s: the vehicle surges, sways and yaws (1.3 rad), so NED and body axes differ.

    The trapezoid rule over frames of h = 2.5 ms errs by at most T h^2 max|v''| / 12 (T = 1 s); v'' is bounded from
    the replies' own second differences, with a factor 2 for the samples missing the peak.
    """
    h, n = 1.0 / RATE, RATE
    replies = fly(JsonBridge(), n, pwm_with(0, 1750))
    pos = np.array([r["position"] for r in replies])
    vel = np.array([r["velocity"] for r in replies])
    integral = h * (vel[1:] + vel[:-1]).sum(axis=0) / 2.0
    jerk = np.abs(np.diff(vel, 2, axis=0)).max() / h**2
    tolerance = 2.0 * (n - 1) * h * h**2 * jerk / 12.0 + 1e-9
    np.testing.assert_allclose(pos[-1] - pos[0], integral, rtol=0, atol=tolerance)
    # the body-axes velocity integrated instead misses by far more: the test sees the rotation
    w, a, b, c = replies[-1]["quaternion"]
    assert abs(2.0 * np.arctan2(c, w)) > 0.1
    body = np.array([np.asarray(r["velocity"]) @ _rotation(r["quaternion"]) for r in replies])
    assert np.abs(h * (body[1:] + body[:-1]).sum(axis=0) / 2.0 - (pos[-1] - pos[0])).max() > 100 * tolerance


def _rotation(q) -> np.ndarray:
    w, a, b, c = q
    return np.array([
        [1 - 2 * (b * b + c * c), 2 * (a * b - w * c), 2 * (a * c + w * b)],
        [2 * (a * b + w * c), 1 - 2 * (a * a + c * c), 2 * (b * c - w * a)],
        [2 * (a * c - w * b), 2 * (b * c + w * a), 1 - 2 * (a * a + b * b)],
    ])


# ---------------------------------------------------------------------------- over UDP
def test_lockstep_over_loopback_udp_answers_every_frame_in_order():
    with JsonBridge(port=0, timeout_s=0.2) as bridge:
        assert bridge.port > 0
        thread = bridge.serve_in_thread()
        client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        client.settimeout(5.0)
        try:
            for k in range(400):
                client.sendto(packet(k), ("127.0.0.1", bridge.port))
                reply, _ = client.recvfrom(4096)
                assert json.loads(reply)["timestamp"] == pytest.approx((k + 1) / RATE, abs=1e-7)  # + 0.1 ns a frame
        finally:
            client.close()
        assert bridge.stats.frames == 400 and bridge.stats.ignored == 0
        assert bridge.frames_per_second > 0.0
    assert not thread.is_alive()


def test_serve_returns_when_the_clock_reaches_until_or_the_event_is_set():
    bridge = JsonBridge(port=0, timeout_s=0.05)
    thread = bridge.serve_in_thread(until=4 / RATE)
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.settimeout(5.0)
    for k in range(4):
        client.sendto(packet(k), ("127.0.0.1", bridge.port))
        client.recvfrom(4096)
    thread.join(5.0)
    assert not thread.is_alive() and bridge.stats.frames == 4
    stop = threading.Event()
    thread = bridge.serve_in_thread(stop_event=stop)
    stop.set()
    thread.join(5.0)
    assert not thread.is_alive()
    client.close()
    bridge.close()


def test_a_port_in_use_is_reported():
    with JsonBridge(port=0) as first:
        with pytest.raises(OSError, match=f"could not bind UDP 127.0.0.1:{first.port}"):
            JsonBridge(port=first.port).open()


# ---------------------------------------------------------------------------- arguments
def test_a_non_loopback_host_needs_allow_remote():
    for host in ("192.0.2.1", "0.0.0.0"):
        with pytest.raises(ValueError, match=f"loopback address .* unless allow_remote=True.*Got '{host}'"):
            BridgeConfig(host=host)
        assert BridgeConfig(host=host, allow_remote=True).host == host
    assert BridgeConfig(host="::1").host == "::1" and BridgeConfig(host="localhost").host == "localhost"
    with pytest.raises(ValueError, match="an IP address or 'localhost'. Got 'example.com'"):
        BridgeConfig(host="example.com")
    with pytest.raises(TypeError, match="'host' parameter of BridgeConfig must be a str"):
        BridgeConfig(host=127)
    with pytest.raises(TypeError, match="'allow_remote' parameter of BridgeConfig must be a bool"):
        BridgeConfig(allow_remote=1)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"port": "9002"}, TypeError, "'port' parameter of BridgeConfig must be an int. Got '9002'"),
        ({"port": True}, TypeError, "'port' parameter of BridgeConfig must be an int"),
        ({"port": 70000}, ValueError, r"'port' parameter of BridgeConfig must be an int in the range \[0, 65535\]. Got 70000"),
        ({"dt": 0.0}, ValueError, "'dt' parameter of BridgeConfig"),
        ({"depth_offset_m": -1.0}, ValueError, "'depth_offset_m' parameter of BridgeConfig"),
        ({"depth_offset_m": float("nan")}, ValueError, "'depth_offset_m' parameter of BridgeConfig"),
        ({"timeout_s": 0}, ValueError, "'timeout_s' parameter of BridgeConfig"),
        ({"vehicle": 3}, TypeError, "'vehicle' parameter of BridgeConfig"),
        ({"plant": "x"}, TypeError, "'plant' parameter of BridgeConfig must be a PlantConfig"),
    ],
)
def test_bad_arguments_are_refused(kwargs, error, match):
    with pytest.raises(error, match=match):
        JsonBridge(**kwargs)


def test_a_vehicle_without_an_ardusub_table_is_refused():
    bare = dataclasses.replace(get_vehicle("bluerov2-heavy"), ardusub=None)
    with pytest.raises(ValueError, match=r"Got 'bluerov2-heavy' instead, which has no \[ardusub\] table"):
        JsonBridge(vehicle=bare)
    with pytest.raises(ValueError, match=r"'vita1' instead, which has no \[ardusub\] table"):
        BridgeConfig(vehicle="vita1")


def test_the_methods_check_their_arguments():
    bridge = JsonBridge()
    with pytest.raises(TypeError, match="a BridgeConfig or its fields as keywords, not both"):
        JsonBridge(BridgeConfig(), port=0)
    with pytest.raises(TypeError, match="'config' parameter of JsonBridge must be a BridgeConfig"):
        JsonBridge("bluerov2-heavy")
    with pytest.raises(ValueError, match=r"finite state of shape \(21,\)"):
        bridge.set_state(np.zeros(21))  # a zero quaternion
    with pytest.raises(ValueError, match=r"shape \(21,\)"):
        bridge.set_state([1.0, 2.0])
    with pytest.raises(TypeError, match="'x' parameter of JsonBridge.set_state must be an array of numbers"):
        bridge.set_state("state")
    with pytest.raises(TypeError, match="'on' parameter of JsonBridge.hold must be a bool"):
        bridge.hold("yes")
    with pytest.raises(TypeError, match="'on' parameter of JsonBridge.record must be a bool"):
        bridge.record(1)
    with pytest.raises(TypeError, match="'stop_event' parameter of JsonBridge.serve"):
        bridge.serve(stop_event=True)
    with pytest.raises(ValueError, match="'until' parameter of JsonBridge.serve"):
        bridge.serve(until=-1.0)


def test_the_cli_names_a_vehicle_it_cannot_serve(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--vehicle", "vita1"])
    assert exc.value.code == 2
    assert "no [ardusub] table" in capsys.readouterr().err
