"""ArduPilot SITL's JSON physics backend served by the project's plant: ArduSub flies the vehicle (docs/ardusub.md section 5).

The protocol, as ArduPilot's side implements it (ArduPilot libraries/SITL/SIM_JSON.cpp, ArduSub V4.7.0-dev, commit
90700977c5; read for its behaviour only, nothing of it is copied here):

* Once per physics frame ArduPilot sends one little-endian UDP datagram to port 9002: ``uint16 magic`` (18458: 16
  servo channels; 29569: 32), ``uint16 frame_rate`` (its physics rate, Hz, truncated), ``uint32 frame_count``,
  ``uint16 pwm[16]`` (us; 0 for a channel not yet output): 40 bytes. It then blocks until the physics answers.
* The answer is one JSON text line, read by a string search, not a JSON parser: a value starts two characters after
  its key (``"key":value``, no space after the colon) and a vector is read as ``[a, b, c]``. Required are
  ``timestamp`` (s), ``imu`` ``gyro`` (body rates, rad/s) and ``accel_body`` (body specific force, m/s^2),
  ``position`` (NED, m), ``velocity`` (NED, m/s), and one of ``attitude`` or ``quaternion`` ([w, x, y, z], body to
  NED); an answer without one is dropped. ArduPilot parses only a line with a line end on both sides, so a session's
  first answer is dropped unless it starts with one: the bridge's answers start and end with "\\n".
* ArduPilot's frame counter starts at 0 with the process and goes up by one only when it has parsed an answer. It
  waits in 100 ms slices and after about 1.1 s without an answer sends the same packet again. So a repeated
  ``frame_count`` is a frame whose answer was lost or unusable: the bridge sends that answer again and does not
  integrate (the plant would run ahead of ArduPilot's clock). A ``frame_count`` that goes back is a restarted
  ArduPilot: the bridge starts time and plant again. ArduPilot never skips a number; a jump means frames someone else
  answered (another physics on the port, a bridge reopened on a running SITL): ArduPilot's clock moved only by the
  timestamps it was sent, so the bridge counts the missed frames and integrates one frame.
* ArduPilot's clock advances by the difference of successive timestamps times 1e6, truncated to whole microseconds
  (one that goes back is a "physics reset": no time passes); the bridge adds 0.1 ns per frame so that no difference
  of doubles truncates a microsecond away (:attr:`JsonBridge.wire_timestamp_s`). A step in (0, 0.1) s also sets
  its frame rate to the step's inverse (with time sync, the default), then moved by at most 1 Hz per frame towards
  ``SIM_LOOP_RATE_HZ``: the next packet's ``frame_rate``. The bridge integrates 1/frame_rate s per frame and advances
  its timestamp as much: the rate settles at ``SIM_LOOP_RATE_HZ``.

>>> import json, struct
>>> bridge = JsonBridge(vehicle="bluerov2-heavy")
>>> packet = struct.pack("<HHI16H", MAGIC_16, 400, 0, *[1500] * 16)  # frame 0 at 400 Hz, motors stopped
>>> reply = json.loads(bridge.handle(packet))
>>> reply["timestamp"], round(reply["position"][2], 3)  # one frame of 1/400 s (+ 0.1 ns); 10 m down (depth_offset_m)
(0.0025000001, 10.0)
"""

from __future__ import annotations

import argparse
import socket
import struct
import threading
import time
import warnings
from collections.abc import Sequence

import numpy as np

from uuv_envs.ardusub.bridge_config import DEFAULT_PORT, BridgeConfig, BridgeStats, Trail
from uuv_envs.kernel.layout import N_VEHICLE
from uuv_envs.kernel.packing import pack_plant
from uuv_envs.kernel.stepper import advance
from uuv_envs.params import PlantConfig
from uuv_envs.simulation import DEFAULT_DT
from uuv_envs.validation import check_bool, check_real
from uuv_envs.vehicles import Vehicle

__all__ = ["MAGIC_16", "MAGIC_32", "GRAVITY_MSS", "DEFAULT_PORT", "BridgeConfig", "BridgeStats", "Trail", "JsonBridge", "main"]

#: Magic of ArduPilot's 16-channel servo packet, and of the 32-channel one (refused: 16 are wired).
MAGIC_16, MAGIC_32 = 18458, 29569
#: ArduPilot's GRAVITY_MSS, m/s^2: the gravity its accelerometer model reads.
GRAVITY_MSS = 9.80665
_PACKET, _HEADER = struct.Struct("<HHI16H"), struct.Struct("<HHI")
# timestamp and position exact (ArduPilot reads them as doubles), the rest to float32's 9 digits (read as floats)
_LINE = ('\n{"timestamp":%r,"imu":{"gyro":[%.9g,%.9g,%.9g],"accel_body":[%.9g,%.9g,%.9g]},'
         '"position":[%r,%r,%r],"velocity":[%.9g,%.9g,%.9g],"quaternion":[%.9g,%.9g,%.9g,%.9g]}\n')
_WIRE_MARGIN_S = 1e-10  # added to each frame's timestamp step: ArduPilot truncates the step to whole us (wire_timestamp_s)
_UNKNOWN, _RATE = "unknown magic (not 18458) or none", "frame_rate 0"
_WIDE = "32-channel packet (magic 29569): the bridge wires 16 servo channels"
_LENGTH = "wrong length for a 16-channel packet (not 40 bytes)"


class JsonBridge:
    """The plant of a vehicle served as ArduPilot SITL's JSON physics (module docstring).

    Parameters
    ----------
    config : BridgeConfig, optional
        The configuration; or give its fields as keywords (``JsonBridge(vehicle="bluerov2-heavy", port=0)``).

    Motor output i (servo channel i + 1, i below the frame's motor count) drives thruster ``motor_thrusters[i]`` of
    the vehicle's ``[ardusub]`` table with the command ``motor_signs[i] * thrust(pwm[i])`` N, held over the frame; the
    other channels are not read, and a pulse of 0 (a channel not yet output) counts as 1500 us. The reply's position
    is the plant's NED position with :attr:`BridgeConfig.depth_offset_m` added to down, its velocity ``R(q) [u, v,
    w]``, its IMU the body specific force and rates at the frame's end with ArduPilot's gravity :data:`GRAVITY_MSS`.
    The methods may be called from another thread than the one serving.
    """

    def __init__(self, config: BridgeConfig | None = None, **fields: object) -> None:
        if config is None:
            config = BridgeConfig(**fields)  # type: ignore[arg-type]
        elif fields:
            raise TypeError(f"JsonBridge takes a BridgeConfig or its fields as keywords, not both. Got {sorted(fields)!r} too.")
        elif not isinstance(config, BridgeConfig):
            raise TypeError(f"The 'config' parameter of JsonBridge must be a BridgeConfig. Got {config!r} instead.")
        self.config = config
        self.vehicle: Vehicle = config.vehicle  # type: ignore[assignment]
        self.plant: PlantConfig = config.plant  # type: ignore[assignment]
        self.interface = self.vehicle.ardusub
        self.n_thrusters = self.plant.thrusters.n_thrusters
        #: The bound UDP port after :meth:`open` (the system's pick for port 0), else the configured one.
        self.port = config.port
        self.stats = BridgeStats()
        self._p = pack_plant(self.plant)
        self._motors = np.array(self.interface.motor_thrusters, dtype=np.intp)
        self._curve = (np.array(self.interface.pwm_us), np.array(self.interface.thrust_n))
        self._signs = np.array(self.interface.motor_signs)
        self._x = np.zeros(N_VEHICLE + self.n_thrusters)
        self._before, self._held, self._out = np.empty_like(self._x), np.zeros(self.n_thrusters), np.zeros(6)
        self._lock, self._closing = threading.RLock(), threading.Event()
        self._holding = self._recording = False
        self._trail: list[tuple[float, np.ndarray, np.ndarray]] = []
        self._first_wall: float | None = None
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self.reset()
        # load the compiled step now: a first reply later than ArduPilot's 1.1 s resend would cross the resend
        advance(self._x.copy(), self._p, self._held, 1e-3, self.config.dt, GRAVITY_MSS, np.zeros(6))

    def __repr__(self) -> str:
        return f"JsonBridge({self.vehicle.name!r}, udp {self.config.host}:{self.port}, frames {self.stats.frames})"

    def reset(self) -> None:
        """The plant at rest at the origin, level (``x[3] = 1``), time 0, and no frame seen yet."""
        with self._lock:
            self._x[:] = 0.0
            self._x[3] = 1.0
            self._out[:] = 0.0
            self._t_base, self._k, self._rate, self._frames = 0.0, 0, 0, 0
            self._last_count: int | None = None
            self._reply: bytes | None = None

    def set_state(self, x: object) -> None:
        """Set the plant state (layout of :mod:`~uuv_envs.kernel.layout`, length 13 + n; the quaternion renormalised)."""
        try:
            a = np.array(x, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"The 'x' parameter of JsonBridge.set_state must be an array of numbers. Got {x!r}.") from None
        q = a[3:7] if a.shape == self._x.shape else np.zeros(4)
        if a.shape != self._x.shape or not np.all(np.isfinite(a)) or abs(float(np.linalg.norm(q)) - 1.0) > 1e-3:
            raise ValueError(
                f"The 'x' parameter of JsonBridge.set_state must be a finite state of shape {self._x.shape} with a unit "
                f"quaternion in x[3:7] (within 1e-3). Got shape {a.shape} and {x!r} instead."
            )
        with self._lock:
            self._x[:] = a
            self._x[3:7] = q / np.linalg.norm(q)

    @property
    def state(self) -> np.ndarray:
        """A copy of the plant state."""
        with self._lock:
            return self._x.copy()

    @property
    def time_s(self) -> float:
        """The bridge's clock, s: the plant's time at the last reply (0 before the first frame)."""
        return self._t_base + self._k / self._rate if self._rate else self._t_base

    @property
    def wire_timestamp_s(self) -> float:
        """The last reply's ``timestamp``, s: :attr:`time_s` in whole microseconds, plus 0.1 ns per frame since reset.

        ArduPilot advances its microsecond clock by the timestamps' difference times 1e6, truncated to an
        integer. Sent as ``k / 400``, the differences of the doubles are 2499.99999... us in 18 % of the
        frames: ArduPilot's clock lost a microsecond there, and its 400 Hz loop, waiting for 2500 us, skipped
        such a frame and ran twice in the next one (module docstring). A margin of 0.1 ns per frame, above
        the doubles' rounding for clocks up to 1e5 s (1.5e-11 s) and far below a microsecond, makes each
        difference truncate to the whole microseconds the plant advanced; the timestamp runs ahead of the
        plant's clock by 0.04 us per second of flight at 400 Hz, which nothing in ArduPilot reads.
        """
        return round(self.time_s * 1e6) * 1e-6 + self._frames * _WIRE_MARGIN_S

    @property
    def held(self) -> bool:
        """Whether the bridge is in hold (:meth:`hold`)."""
        return self._holding

    def hold(self, on: bool) -> None:
        """Hold the vehicle (True) or release it (False).

        In hold the plant is not integrated: it stays in its state, and the replies show it clamped there (velocity
        and rates zero, the accelerometer reading gravity alone), while time advances and every frame is answered.
        For ArduSub's boot, arming and EKF settling before an episode; on release the plant moves on from its state.
        """
        on = check_bool(on, "on", "JsonBridge.hold")
        with self._lock:
            self._holding = on

    def record(self, on: bool) -> None:
        """Start (True: the previous trail is dropped) or stop (False) recording the integrated frames."""
        on = check_bool(on, "on", "JsonBridge.record")
        with self._lock:
            self._trail = [] if on else self._trail
            self._recording = on

    def trail(self) -> Trail:
        """The frames recorded so far (:class:`Trail`); a reset by ArduPilot shows as time going back."""
        with self._lock:
            rows = list(self._trail)
        if not rows:
            return Trail(np.zeros(0), np.zeros((0, self._x.size)), np.zeros((0, 16), dtype=np.uint16))
        return Trail(np.array([r[0] for r in rows]), np.stack([r[1] for r in rows]), np.stack([r[2] for r in rows]))

    @property
    def frames_per_second(self) -> float:
        """New frames answered per second of wall time since the first packet (0 before it)."""
        return self.stats.frames / self.stats.wall_s if self.stats.wall_s > 0.0 else 0.0

    def handle(self, packet: bytes) -> bytes | None:
        """Answer one servo packet of ArduPilot: the reply line, or None for a packet not answered.

        A packet of the wrong length or with an unknown magic, a 32-channel packet and one with a frame_rate of 0 are
        not answered (counted in :attr:`stats`). A new frame advances time by 1/frame_rate s and, out of hold,
        integrates the plant as long with the thrusts its pulse widths give. A repeated frame_count gets the previous
        reply again, nothing integrated; one lower than the last starts time and plant again (ArduPilot restarted)
        before the frame; one that skips numbers counts the skipped ones as missed and integrates one frame, as
        ArduPilot's clock advanced only by the timestamps it was sent (module docstring).
        """
        if not isinstance(packet, (bytes, bytearray, memoryview)):
            raise TypeError(f"The 'packet' parameter of JsonBridge.handle must be bytes. Got {packet!r} instead.")
        start = time.perf_counter()
        with self._lock:
            if self._first_wall is None:
                self._first_wall = start
            reply = self._answer(bytes(packet))
            end = time.perf_counter()
            self.stats.busy_s += end - start
            self.stats.wall_s = end - self._first_wall
        return reply

    def _ignore(self, reason: str) -> None:
        self.stats.ignored += 1
        self.stats.reasons[reason] = self.stats.reasons.get(reason, 0) + 1

    def _answer(self, packet: bytes) -> bytes | None:
        magic = int.from_bytes(packet[:2], "little") if len(packet) >= 2 else -1
        if magic == MAGIC_32:
            if _WIDE not in self.stats.reasons:
                warnings.warn(f"JsonBridge: {_WIDE}; it is not answered.", RuntimeWarning, stacklevel=3)
            return self._ignore(_WIDE)
        if magic != MAGIC_16:
            return self._ignore(_UNKNOWN)
        if len(packet) != _PACKET.size:
            return self._ignore(_LENGTH)
        _, rate, count = _HEADER.unpack_from(packet)
        pwm = np.frombuffer(packet, dtype="<u2", count=16, offset=_HEADER.size)
        if rate == 0:
            return self._ignore(_RATE)
        last = self._last_count
        if last is not None:
            if count == last:
                self.stats.duplicates += 1
                return self._reply
            if count < last:
                self.stats.resets += 1
                self.reset()
            elif count > last + 1:
                self.stats.missed += count - last - 1
        if rate != self._rate:  # time as base + k / rate: no error builds up over long flights
            self._t_base, self._k, self._rate = self.time_s, 0, rate
        self._k += 1
        self._frames += 1
        if self._holding:
            self.stats.held_frames += 1
        else:
            self._integrate(pwm, 1.0 / rate)
        self.stats.frames += 1
        self._last_count = count
        self._reply = self._line()
        return self._reply

    def _integrate(self, pwm: np.ndarray, frame_s: float) -> None:
        us = pwm[: self._motors.size].astype(float)
        us[us == 0.0] = 1500.0
        self._held[self._motors] = self._signs * np.interp(us, *self._curve)  # ArduSubInterface.thrust, knots as arrays
        self._before[:] = self._x
        if not advance(self._x, self._p, self._held, frame_s, self.config.dt, GRAVITY_MSS, self._out):
            self._x[:] = self._before
            self._holding = True
            self.stats.diverged += 1
            warnings.warn(f"JsonBridge: the plant's state left the finite numbers at t = {self.time_s:.4f} s; the frame was "
                          "undone and the vehicle is held (hold(False) releases it).", RuntimeWarning, stacklevel=3)
            return
        self.stats.integrated += 1
        if self._recording:
            self._trail.append((self.time_s, self._x.copy(), pwm.astype(np.uint16)))

    def _line(self) -> bytes:
        w, a, b, c = self._x[3:7].tolist()
        n, e, d = self._x[0:3].tolist()
        if self._holding:  # clamped: at rest, the accelerometer reads -R^T [0, 0, g]
            g = GRAVITY_MSS
            imu = [0.0, 0.0, 0.0, -2.0 * (a * c - b * w) * g, -2.0 * (b * c + a * w) * g, -(1.0 - 2.0 * (a * a + b * b)) * g]
            vel = [0.0, 0.0, 0.0]
        else:
            u, v, wb = self._x[7:10].tolist()
            o = self._out.tolist()
            imu = o[3:6] + o[0:3]
            vel = [
                (1.0 - 2.0 * (b * b + c * c)) * u + 2.0 * (a * b - w * c) * v + 2.0 * (a * c + w * b) * wb,
                2.0 * (a * b + w * c) * u + (1.0 - 2.0 * (a * a + c * c)) * v + 2.0 * (b * c - w * a) * wb,
                2.0 * (a * c - w * b) * u + 2.0 * (b * c + w * a) * v + (1.0 - 2.0 * (a * a + b * b)) * wb,
            ]
        values = [self.wire_timestamp_s, *imu, n, e, d + self.config.depth_offset_m, *vel, w, a, b, c]
        return (_LINE % tuple(values)).encode("ascii")

    def open(self) -> JsonBridge:
        """Bind the UDP socket (host, port); :attr:`port` is then the bound port. Returns the bridge."""
        with self._lock:
            if self._sock is not None:
                return self
            host = self.config.host
            sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_DGRAM)
            try:
                sock.bind((host, self.config.port))
            except OSError as exc:
                sock.close()
                where = f"{host}:{self.config.port}"
                raise OSError(f"JsonBridge could not bind UDP {where}: {exc.strerror} (is another physics there?)") from exc
            sock.settimeout(self.config.timeout_s)
            self._closing.clear()
            self._sock, self.port = sock, sock.getsockname()[1]
        return self

    def serve(self, stop_event: threading.Event | None = None, until: float | None = None) -> BridgeStats:
        """Answer packets until ``stop_event`` is set, the clock reaches ``until`` s, or :meth:`close`.

        Opens the socket first if needed. Each packet is handled (:meth:`handle`) and its reply sent to its sender.
        The stop signals are looked at between packets and at least every :attr:`BridgeConfig.timeout_s`. Returns
        :attr:`stats`.
        """
        if stop_event is not None and not isinstance(stop_event, threading.Event):
            raise TypeError(f"The 'stop_event' parameter of JsonBridge.serve must be an Event. Got {stop_event!r} instead.")
        until = None if until is None else check_real(until, "until", "JsonBridge.serve", low=0.0)
        sock = self.open()._sock
        while not (self._closing.is_set() or (stop_event is not None and stop_event.is_set())):
            if until is not None and self.time_s >= until:
                break
            try:
                packet, sender = sock.recvfrom(2048)
            except (TimeoutError, ConnectionResetError, ConnectionRefusedError):  # nothing yet, or a sender gone (ICMP)
                continue
            except OSError:
                if self._closing.is_set():
                    break
                raise
            if self._closing.is_set():
                break
            reply = self.handle(packet)
            if reply is not None:
                sock.sendto(reply, sender)
        return self.stats

    def serve_in_thread(self, stop_event: threading.Event | None = None, until: float | None = None) -> threading.Thread:
        """:meth:`serve` in a daemon thread, started; the socket is bound before it returns."""
        self.open()
        thread = threading.Thread(target=self.serve, args=(stop_event, until), name=f"uuv-sitl:{self.port}", daemon=True)
        self._thread = thread
        thread.start()
        return thread

    def close(self) -> None:
        """Stop serving, close the socket and wait for the serving thread (if any)."""
        self._closing.set()
        with self._lock:
            sock, self._sock = self._sock, None
        if sock is not None:
            try:  # wake a serving thread blocked in recvfrom; else it wakes within timeout_s
                sock.sendto(b"", sock.getsockname()[:2])
            except OSError:
                pass
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(self.config.timeout_s + 1.0)
        if sock is not None:
            sock.close()

    def __enter__(self) -> JsonBridge:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()


def main(argv: Sequence[str] | None = None) -> int:
    """``uuv-sitl``: serve a vehicle as SITL's JSON physics until Ctrl-C, then print the counts."""
    parser = argparse.ArgumentParser(prog="uuv-sitl", description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", default="bluerov2-heavy", help="vehicle name or .toml file with an [ardusub] table")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    parser.add_argument("--allow-remote", action="store_true", help="allow a host other hosts reach")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"UDP port SITL sends to (default {DEFAULT_PORT})")
    parser.add_argument("--depth-offset", type=float, default=10.0, help="added to the reported depth, m (default 10)")
    parser.add_argument("--dt", type=float, default=DEFAULT_DT, help=f"largest integration step, s (default {DEFAULT_DT})")
    args = parser.parse_args(argv)
    try:
        bridge = JsonBridge(vehicle=args.vehicle, host=args.host, port=args.port, dt=args.dt,
                            depth_offset_m=args.depth_offset, allow_remote=args.allow_remote).open()
    except (TypeError, ValueError, OSError) as exc:
        parser.error(str(exc))
    print(f"uuv-sitl: {bridge.vehicle.name} is SITL's JSON physics on udp {args.host}:{bridge.port} "
          "(sim_vehicle.py -v ArduSub --model JSON); Ctrl-C stops", flush=True)
    try:
        bridge.serve()
    except KeyboardInterrupt:
        pass
    finally:
        bridge.close()
    s = bridge.stats
    print(f"frames {s.frames} (integrated {s.integrated}, held {s.held_frames}), duplicates {s.duplicates}, resets "
          f"{s.resets}, missed {s.missed}, ignored {s.ignored}, diverged {s.diverged}\nwall {s.wall_s:.2f} s, "
          f"{bridge.frames_per_second:.0f} frames/s (handling {s.busy_s:.2f} s), clock {bridge.time_s:.3f} s")
    for reason, n in s.reasons.items():
        print(f"ignored: {n} x {reason}")
    return 0
