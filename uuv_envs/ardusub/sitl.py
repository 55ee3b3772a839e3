"""Fly an episode with ArduSub's own firmware: its SITL on this plant through the JSON bridge (docs/ardusub.md section 9).

:class:`SitlSession` starts an ArduSub SITL binary (built from ArduPilot's source; none is shipped)
with ``--model JSON``, serves it this plant (:class:`~uuv_envs.ardusub.json_bridge.JsonBridge`,
answered from the session's own physics thread, in lockstep with ArduPilot's frames) and drives it
over MAVLink (pymavlink, the ``sitl`` extra): parameters, mode, arming, setpoints.
:meth:`SitlSession.fly_step` flies one step episode as the step environments define it and scores
it with the same cost, :func:`step_iae`; the vehicle is held still between episodes.

The setpoints go as a ground station sends them: roll, pitch and yaw steps as ``SET_ATTITUDE_TARGET``
in depth hold (ALT_HOLD, resent every second: ArduSub drops a target older than 5 s), the depth
step as ``SET_POSITION_TARGET_GLOBAL_INT`` in ALT_HOLD (its target depth), the x and y steps as
``SET_POSITION_TARGET_LOCAL_NED`` in GUIDED with the heading held at 0. Each is sent from the
physics thread before the reply to the frame at which it is due; ArduSub's controllers act on it
one 400 Hz loop (2.5 ms) after the emulation's instant.
"""

from __future__ import annotations

import math
import os
import shutil
import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from uuv_envs.ardusub.flight_cost import measured_outputs, path_log_cost, step_iae
from uuv_envs.ardusub.json_bridge import JsonBridge, Trail
from uuv_envs.ardusub.parameters import parameter
from uuv_envs.ardusub.space import SITL_DEFAULTS
from uuv_envs.kernel.ardusub import quat_from_euler
from uuv_envs.kernel.kinematics import outputs
from uuv_envs.kernel.packing import pack_plant
from uuv_envs.validation import check_choice, check_real

__all__ = ["HOME", "DEPTH_M", "INS_CONVERGED_S", "SESSION_PARAMETERS", "SitlConfig", "SitlSession", "SitlFlight",
           "step_iae", "path_log_cost", "measured_outputs"]

#: What a session sets besides the controller parameters: the vectored 8-thruster frame with every
#: motor on its channel (SITL's sub.parm puts a camera mount on channel 8), one physics frame per
#: 400 Hz loop, the simulator's exact attitude and position instead of the EKF (the emulation reads
#: the true state), the depth sensor, an exactly calibrated accelerometer (SITL's defaults bias it by
#: 1.1 cm/s^2), no simulated gyro drift (SIM_DRIFT_SPEED: 0.05 deg/s more each minute after boot, on all
#: three axes), and no arming checks or failsafes (docs/ardusub.md section 9).
SESSION_PARAMETERS: dict[str, float] = {
    "FRAME_CONFIG": 2, "SERVO8_FUNCTION": 40, "SIM_RATE_HZ": 400, "SCHED_LOOP_RATE": 400, "AHRS_EKF_TYPE": 10,
    "BARO_EXT_BUS": 1, "SIM_BARO_RND": 0, "SIM_DRIFT_SPEED": 0, "ARMING_CHECK": 0, "FS_GCS_ENABLE": 0, "FS_PILOT_INPUT": 0,
    "FS_LEAK_ENABLE": 0, "FS_EKF_ACTION": 0, "FS_CRASH_CHECK": 0, "FS_PRESS_ENABLE": 0, "FS_TEMP_ENABLE": 0,
    "LOG_DISARMED": 0, "LOG_BACKEND_TYPE": 0,
    **{f"INS_ACC{i}{kind}_{axis}": value for i in ("", "2") for kind, value in (("OFFS", 0.0), ("SCAL", 1.0))
       for axis in "XYZ"},
}
#: SITL's home at sea level: its depth sensor reads water pressure from the altitude above sea level, and at
#: SITL's default 584 m a submerged vehicle reads a negative pressure (ArduSub's surface logic then acts).
HOME = "-35.363262,149.165237,0,0"
_ALT_HOLD, _GUIDED, _MANUAL = 2, 4, 19  # ArduSub's mode numbers
#: Simulated time an episode's vehicle waits disarmed in depth hold before arming, s: AC_PosControl
#: relaxes the depth integrator with a 0.16 s time constant (POSCONTROL_RELAX_TC).
RELAX_S = 1.0
#: How deep SITL episodes fly by default, m: mid-centimetre (SitlConfig.depth_m).
DEPTH_M = 10.005
#: Simulated time after boot before a session's first arming, s: ArduPilot designs its gyro filters for the
#: sample rate it estimates while disarmed in the first 30 s after boot (its accelerometer filter once, for
#: the registered rate); SITL registers 1000 Hz and samples at 400. At 31 s the estimate is within 0.2 % of
#: 400 Hz (docs/ardusub.md section 9).
INS_CONVERGED_S = 31.0
_ATT_MASK = 1 | 2 | 4 | 64  # SET_ATTITUDE_TARGET: body rates and throttle ignored (ALT_HOLD keeps the depth)
_DEPTH_MASK = 1 | 2 | 8 | 16 | 32 | 64 | 128 | 256 | 1024 | 2048  # SET_POSITION_TARGET_GLOBAL_INT: z only
_POS_MASK = 8 | 16 | 32 | 64 | 128 | 256 | 2048  # SET_POSITION_TARGET_LOCAL_NED: position and yaw


@dataclass(frozen=True)
class SitlConfig:
    """How to run ArduSub's SITL.

    Parameters
    ----------
    binary : path
        The ``ardusub`` SITL binary (``build/sitl/bin/ardusub`` of an ArduPilot build).
    vehicle : str or Vehicle
        The plant the bridge serves (it needs an ``[ardusub]`` table).
    speedup : float
        SITL's ``--speedup``: simulated time per wall time (> 0).
    boot_timeout_s : float
        Wall time to wait for SITL's first heartbeat, s.
    mavlink_port, json_port : int
        SITL's TCP MAVLink port (instance 0: 5760) and the UDP port its JSON backend sends to (9002).
    depth_m : float
        How deep the episodes fly, m (> 0): the plant's origin is this far below the surface
        ArduSub booted at (its depth sensor calibrates there), clear of its surface logic. SITL
        keeps the altitude in whole centimetres (truncated); the default puts the origin in the
        middle of one, so the depth ArduSub reads errs by at most 5 mm (docs/ardusub.md section 9).
    """

    binary: str | os.PathLike[str]
    vehicle: object = "bluerov2-heavy"
    speedup: float = 10.0
    boot_timeout_s: float = 60.0
    mavlink_port: int = 5760
    json_port: int = 9002
    depth_m: float = DEPTH_M

    def __post_init__(self) -> None:
        path = Path(self.binary)
        if not path.is_file() or not os.access(path, os.X_OK):
            raise ValueError(f"The 'binary' of SitlConfig must be an executable ArduSub SITL binary. Got {str(path)!r} instead.")
        check_real(self.speedup, "speedup", "SitlConfig", low=0.0, low_open=True)
        check_real(self.boot_timeout_s, "boot_timeout_s", "SitlConfig", low=0.0, low_open=True)
        check_real(self.depth_m, "depth_m", "SitlConfig", low=0.0, low_open=True)


@dataclass
class SitlFlight:
    """One episode flown by ArduSub in SITL: times (s), plant states, PWM per frame, and its cost."""

    t_s: np.ndarray
    states: np.ndarray
    pwm: np.ndarray
    outputs: np.ndarray
    cost: float
    setpoint_frames: list[float] = field(default_factory=list)
    completion_time_s: float | None = None  # the square: when it ended within the final radius (None: not)
    waypoints_reached: int = 0


class SitlSession:
    """A running ArduSub SITL on this plant, driven over MAVLink (module docstring). Use as a context manager."""

    def __init__(self, config: SitlConfig, *, plant: object = None) -> None:
        try:
            from pymavlink import mavutil
        except ImportError as exc:  # pragma: no cover - the sitl extra
            raise ImportError("SitlSession needs pymavlink: pip install 'uuv-tune[sitl]'") from exc
        self._mavutil = mavutil
        self.config = config
        # ArduSub boots at the surface, as a vehicle does: its depth sensor takes the surface's pressure then
        self.bridge = JsonBridge(vehicle=config.vehicle, plant=plant, port=config.json_port, depth_offset_m=0.0)
        self._p = pack_plant(self.bridge.plant)
        self._events: list[tuple[float, Callable[[], None]]] = []
        self._episode_mode = _MANUAL  # the mode the next episode flies in (set by _prepare)
        self._on_frame: Callable[[float, np.ndarray], None] | None = None  # called on every frame out of hold
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._dir = Path(tempfile.mkdtemp(prefix="uuv-sitl-"))
        self._proc: subprocess.Popen | None = None
        self._thread: threading.Thread | None = None
        self.mav = None

    # ------------------------------------------------------------------ start and stop
    def __enter__(self) -> SitlSession:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> None:
        """Bind the physics port, start SITL, connect MAVLink, set the session's parameters."""
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", self.config.json_port))
        self._sock.settimeout(0.2)
        self.bridge.hold(True)
        self._thread = threading.Thread(target=self._physics, name="uuv-sitl-physics", daemon=True)
        self._thread.start()
        defaults = self._dir / "session.parm"
        values = {**SESSION_PARAMETERS, **SITL_DEFAULTS}
        defaults.write_text("".join(f"{k} {v!r}\n" for k, v in values.items()))
        cmd = [os.fspath(self.config.binary), "--model", "JSON:127.0.0.1", "--speedup", f"{self.config.speedup:g}",
               "-I0", "-w", "--defaults", os.fspath(defaults), "--home", HOME]
        self._log = open(self._dir / "sitl.log", "wb")
        self._proc = subprocess.Popen(cmd, cwd=self._dir, stdout=self._log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + self.config.boot_timeout_s
        while True:
            try:
                self.mav = self._mavutil.mavlink_connection(f"tcp:127.0.0.1:{self.config.mavlink_port}", source_system=255)
                break
            except OSError:
                if time.monotonic() > deadline or self._proc.poll() is not None:
                    raise RuntimeError(f"ArduSub SITL did not open MAVLink; its log: {self._dir / 'sitl.log'}") from None
                time.sleep(0.2)
        if self.mav.wait_heartbeat(timeout=self.config.boot_timeout_s) is None:
            raise RuntimeError(
                f"ArduSub SITL sent no heartbeat in {self.config.boot_timeout_s:g} s; log {self._dir / 'sitl.log'}"
            )
        self.set_parameters(values)
        # the depth sensor's ground calibration at the surface (2 s), and the IMU filters' sample rate
        self.wait_sim(max(2.0, INS_CONVERGED_S - self.bridge.time_s))
        # the accelerometer's filter is redesigned only when INS_ACCEL_FILTER changes: changed and back, for 400 Hz
        hz = float(values.get("INS_ACCEL_FILTER", parameter("INS_ACCEL_FILTER").default))
        self.set_parameters({"INS_ACCEL_FILTER": hz + 1.0})
        self.wait_sim(0.01)
        self.set_parameters({"INS_ACCEL_FILTER": hz})
        # then the episodes fly deep, clear of ArduSub's surface logic (its targets stay below SURFACE_DEPTH)
        self.bridge.config = replace(self.bridge.config, depth_offset_m=self.config.depth_m)

    def close(self) -> None:
        """Stop SITL and the physics thread; remove the session's folder."""
        self._stop.set()
        if self._proc is not None and self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
        if self._thread is not None:
            self._thread.join(timeout=5)
        if getattr(self, "_sock", None) is not None:
            self._sock.close()
        if getattr(self, "_log", None) is not None:
            self._log.close()
        shutil.rmtree(self._dir, ignore_errors=True)

    # ------------------------------------------------------------------ physics thread
    def _physics(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self._sock.recvfrom(2048)
            except TimeoutError:
                continue
            except OSError:
                return
            reply = self.bridge.handle(data)
            if reply is None:
                continue
            now = self.bridge.time_s
            with self._lock:
                due = [e for e in self._events if e[0] <= now + 1e-9]
                self._events = [e for e in self._events if e[0] > now + 1e-9]
            for _, action in due:
                action()
            hook = self._on_frame
            if hook is not None and not self.bridge.held:
                hook(now, self.bridge.state)
            self._sock.sendto(reply, addr)

    def _at(self, t_s: float, action: Callable[[], None]) -> None:
        with self._lock:
            self._events.append((t_s, action))

    def wait_sim(self, seconds: float) -> None:
        """Block until the simulation clock has advanced ``seconds`` s, reading SITL's MAVLink meanwhile."""
        end = self.bridge.time_s + seconds
        limit = time.monotonic() + 30.0 + 5.0 * seconds / self.config.speedup
        while self.bridge.time_s < end:
            self._keep_up(limit)

    def _keep_up(self, limit: float) -> None:
        """Wait 2 ms for the simulation, SITL's unread MAVLink dropped first: SITL stops its clock while its
        MAVLink output queue holds over 1 KiB (``SITL_State::wait_clock``). RuntimeError past ``limit`` (monotonic s)."""
        if time.monotonic() > limit or (self._proc is not None and self._proc.poll() is not None):
            raise RuntimeError("ArduSub SITL stopped advancing the simulation")
        if self.mav is not None:
            self._drain()
        time.sleep(0.002)

    # ------------------------------------------------------------------ MAVLink
    def set_parameters(self, values: Mapping[str, float], timeout_s: float = 10.0) -> None:
        """Set parameters over MAVLink and wait for each echo (names as ArduSub spells them)."""
        m = self.mav
        self._drain()
        for name, value in values.items():
            wire = name.upper()
            for _ in range(5):
                m.mav.param_set_send(m.target_system, m.target_component, wire.encode(), float(value),
                                     self._mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
                msg = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=timeout_s / 5)
                while msg is not None and msg.param_id != wire:
                    msg = m.recv_match(type="PARAM_VALUE", blocking=True, timeout=timeout_s / 5)
                if msg is not None:
                    break
            else:
                raise RuntimeError(f"ArduSub SITL did not confirm the parameter {wire}")

    def _drain(self) -> None:
        """Drop the messages SITL sent while nobody read them (an episode's heartbeats are stale after it)."""
        while self.mav.recv_match(blocking=False) is not None:
            pass

    def _disarm(self) -> None:
        """Disarm (forced) and leave the mode for MANUAL, so that the next mode starts its controllers afresh."""
        m = self.mav
        mav = self._mavutil.mavlink
        self._drain()
        for _ in range(50):
            m.mav.command_long_send(m.target_system, m.target_component, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                    0, 21196, 0, 0, 0, 0, 0)
            m.mav.command_long_send(m.target_system, m.target_component, mav.MAV_CMD_DO_SET_MODE, 0,
                                    mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, _MANUAL, 0, 0, 0, 0, 0)
            hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)
            if hb is not None and hb.custom_mode == _MANUAL and not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED:
                return
        raise RuntimeError("ArduSub SITL did not disarm")

    def _command(self, command: int, *params: float) -> None:
        """Send a COMMAND_LONG until SITL acknowledges it as accepted (the ack fixes when it took effect)."""
        m = self.mav
        mav = self._mavutil.mavlink
        args = list(params) + [0.0] * (7 - len(params))
        for _ in range(20):
            m.mav.command_long_send(m.target_system, m.target_component, command, 0, *args)
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline:
                ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
                if ack is not None and ack.command == command:
                    if ack.result == mav.MAV_RESULT_ACCEPTED:
                        return
                    break
        raise RuntimeError(f"ArduSub SITL did not accept MAVLink command {command}")

    def _mode_and_arm(self, mode: int, relax_s: float = 0.0) -> None:
        """Enter ``mode``, wait ``relax_s`` s of simulated time disarmed in it, then arm."""
        mav = self._mavutil.mavlink
        self._drain()
        self._command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)
        if relax_s > 0.0:
            self.wait_sim(relax_s)
        self._command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196)

    def _attitude(self, roll_deg: float, pitch_deg: float, yaw_deg: float) -> Callable[[], None]:
        q = list(quat_from_euler(math.radians(roll_deg), math.radians(pitch_deg), math.radians(yaw_deg)))
        m = self.mav

        def send() -> None:
            m.mav.set_attitude_target_send(0, m.target_system, m.target_component, _ATT_MASK, q, 0, 0, 0, 0.5)

        return send

    # ------------------------------------------------------------------ episodes
    def fly_step(self, dof: str, amplitude: float, values: Mapping[str, float], *, duration_s: float = 20.0,
                 t_step_s: float = 1.0, settle_s: float = 1.5) -> SitlFlight:
        """Fly one step episode of ``dof`` with the controller parameters ``values`` and score it (its IAE).

        ``amplitude`` is in m (x, y, z) or deg (roll, pitch, yaw); the vehicle starts at rest at the
        origin, held there for ``settle_s`` s of simulated time after the parameters, the mode and
        the arming, so that ArduSub's targets and filters settle on it.
        """
        check_choice(dof, "dof", "SitlSession.fly_step", ("x", "y", "z", "roll", "pitch", "yaw"))
        horizontal = dof in ("x", "y")
        depth_offset_m = self.bridge.config.depth_offset_m
        m = self.mav
        level = self._attitude(0.0, 0.0, 0.0)
        self._prepare(values, _GUIDED if horizontal else _ALT_HOLD)
        if not horizontal:
            level()
        self.wait_sim(settle_s)
        t0 = self.bridge.time_s
        sent: list[float] = []
        if horizontal:
            target = self._position(amplitude if dof == "x" else 0.0, amplitude if dof == "y" else 0.0, depth_offset_m)
        elif dof == "z":
            def target() -> None:
                m.mav.set_position_target_global_int_send(0, m.target_system, m.target_component, 6, _DEPTH_MASK,
                                                          0, 0, -(amplitude + depth_offset_m), 0, 0, 0, 0, 0, 0, 0, 0)
        else:
            angles = {"roll": (amplitude, 0.0, 0.0), "pitch": (0.0, amplitude, 0.0), "yaw": (0.0, 0.0, amplitude)}[dof]
            target = self._attitude(*angles)
        for k in range(int(math.ceil(duration_s))):  # attitude targets every second: ArduSub drops one after 5 s
            if k < t_step_s:
                self._at(t0 + k, level)
            elif dof in ("roll", "pitch", "yaw"):
                self._at(t0 + k, target)
        self._at(t0 + t_step_s, lambda: (target(), sent.append(self.bridge.time_s)))
        self._release()
        self.wait_sim(duration_s)
        tr = self._finish()
        t = tr.time_s - t0
        keep_rows = t <= duration_s + 1e-9
        t, states, pwm = np.concatenate([[0.0], t[keep_rows]]), tr.state[keep_rows], tr.pwm[keep_rows]
        states = np.vstack([self._rest(), states])
        y = measured_outputs(states, self._p)
        idx = ("x", "y", "z", "roll", "pitch", "yaw").index(dof)
        cost = step_iae(t, y[:, idx], amplitude, t_step_s)
        return SitlFlight(t, states, pwm, y, cost, [s - t0 for s in sent])

    def fly_square(self, values: Mapping[str, float], *, cap_s: float = 100.0, settle_s: float = 1.5) -> SitlFlight:
        """Fly the vehicle's square path (GUIDED, heading held at each waypoint's yaw) with ``values`` and score it.

        The waypoints switch as the square environment switches them: when the 6-D distance of
        the measured outputs to the current waypoint is within the switching radius (the final
        radius for the last), checked at every frame; the flight ends there or at ``cap_s``. Its
        cost is :func:`path_log_cost` of the flight (``SitlFlight.cost`` holds ln eTxIAE).
        """
        task = self.bridge.vehicle.square_task(max_duration_s=cap_s)
        wp = np.asarray(task.waypoints, dtype=float)
        w = np.asarray(task.distance_weights, dtype=float)
        off = self.bridge.config.depth_offset_m
        self._prepare(values, _GUIDED)
        self.wait_sim(settle_s)
        t0 = self.bridge.time_s
        self._at(t0, self._position(wp[0, 0], wp[0, 1], wp[0, 2] + off, wp[0, 5]))  # the first leg starts at release
        state = {"i": 0, "done": None}
        refs: list[int] = []
        y = np.zeros(6)
        dy = np.zeros(6)

        def on_frame(now: float, x: np.ndarray) -> None:
            if state["done"] is not None:
                return
            outputs(x, self._p, y, dy)
            i = state["i"]
            last = i == len(wp) - 1
            if math.sqrt(float(np.sum((w * (wp[i] - y)) ** 2))) <= (task.final_radius if last else task.switch_radius):
                if last:
                    state["done"] = now - t0
                else:
                    state["i"] = i + 1
                    nxt = wp[i + 1]
                    self._position(nxt[0], nxt[1], nxt[2] + off, nxt[5])()
            refs.append(state["i"])

        self._on_frame = on_frame
        self._release()
        end = time.monotonic() + 30.0 + 5.0 * cap_s / self.config.speedup
        while state["done"] is None and self.bridge.time_s - t0 < cap_s:
            self._keep_up(end)
        tr = self._finish()
        n = min(len(refs), tr.time_s.size)
        t = np.concatenate([[0.0], tr.time_s[:n] - t0])
        states = np.vstack([self._rest(), tr.state[:n]])
        out = measured_outputs(states, self._p)
        ref = wp[np.concatenate([[0], np.asarray(refs[:n], dtype=int)])]
        t_end = state["done"] if state["done"] is not None else cap_s
        keep = t <= t_end + 1e-9
        cost = path_log_cost(t[keep], ref[keep], out[keep], w)
        flight = SitlFlight(t[keep], states[keep], tr.pwm[: int(keep.sum()) - 1], out[keep], cost)
        flight.completion_time_s = state["done"]
        flight.waypoints_reached = int(max(refs[:n], default=0)) + (1 if state["done"] is not None else 0)
        return flight

    def _prepare(self, values: Mapping[str, float], mode: int) -> None:
        """Before an episode: the vehicle held at rest, the last episode's mode left, ``values`` set, armed in ALT_HOLD.

        Depth hold, disarmed, relaxes its depth integrator to the hover throttle (time constant
        0.16 s; :data:`RELAX_S` leaves 0.2 % of the last episode's), so the episode's controllers
        start from rest with the hover throttle, as the emulation's do. A
        GUIDED episode enters GUIDED only at release (:meth:`_release`): GUIDED re-initialises its
        depth controller from the attitude controller's throttle, which is zero while disarmed,
        and entered before arming it started every episode from zero throttle and, held, wound
        its integrators up against the hold (to full vertical thrust after a few episodes).
        """
        self.bridge.hold(True)
        self._disarm()  # the last episode's targets and integrators go with its mode
        self.bridge.set_state(self._rest())
        self.set_parameters({parameter(k).name: v for k, v in values.items()})
        self._mode_and_arm(_ALT_HOLD, relax_s=RELAX_S)
        self._episode_mode = mode

    def _release(self) -> None:
        """Start an episode: the vehicle at rest, recorded, free; a GUIDED episode enters GUIDED at this frame."""
        m = self.mav
        mav = self._mavutil.mavlink
        mode = self._episode_mode

        def enter() -> None:
            m.mav.command_long_send(m.target_system, m.target_component, mav.MAV_CMD_DO_SET_MODE, 0,
                                    mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode, 0, 0, 0, 0, 0)

        if mode != _ALT_HOLD:
            with self._lock:  # before any setpoint of the same frame
                self._events.insert(0, (self.bridge.time_s, enter))
        self.bridge.set_state(self._rest())
        self.bridge.record(True)
        self.bridge.hold(False)

    def _finish(self) -> Trail:
        """End an episode: the vehicle held, the frame hook and the recording stopped; the episode's trail.

        Raises RuntimeError if ArduSub did not fly the episode in its mode.
        """
        self.bridge.hold(True)
        self._on_frame = None
        self.bridge.record(False)
        self._drain()
        hb = self.mav.recv_match(type="HEARTBEAT", blocking=True, timeout=5.0)
        if hb is None or hb.custom_mode != self._episode_mode:
            raise RuntimeError(f"ArduSub SITL did not enter mode {self._episode_mode} for the episode "
                               f"(heartbeat: {None if hb is None else hb.custom_mode})")
        return self.bridge.trail()

    def _position(self, x: float, y: float, z: float, yaw_deg: float = 0.0) -> Callable[[], None]:
        m = self.mav

        def send() -> None:
            m.mav.set_position_target_local_ned_send(0, m.target_system, m.target_component, 1, _POS_MASK,
                                                     x, y, z, 0, 0, 0, 0, 0, 0, math.radians(yaw_deg), 0)

        return send

    def _rest(self) -> np.ndarray:
        x = np.zeros(self.bridge.state.size)
        x[3] = 1.0
        return x
