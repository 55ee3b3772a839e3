"""ArduSub's tuned parameters against its defaults, in the emulation and in ArduSub's own SITL (docs/results/ardusub-0.8.4.md).

Run ``python -m benchmarks.studies.ardusub_check --records <grid folder> [--binary <ardusub SITL>] --out <file.json>``
after ``uuv-bench --plans ardusub-staged --optimizers bo,tpe,cmaes --seeds 10``. It

* reads the grid's records of the ArduSub plans and gives, per optimiser and stage, the median and
  range over the seeds of the best step cost (IAE) beside the emulated cost of ArduSub's defaults
  on that step, and whether every tuned value lies in its documented range;
* takes the run with the lowest closing ln eTxIAE, writes its tuned parameters as a ``.parm``
  file (``--parm``) and reads it back;
* with ``--binary``, flies the defaults and that file's parameters in ArduSub's SITL on the same
  plant (``--repeats`` flights each of the roll, pitch, yaw, z and x steps and of the square) and
  sets each SITL cost beside the emulation's, each step trajectory's deviation from the emulation's
  and from SITL's own first flight, and the emulated controller replayed on the first flight's
  states (:func:`replay`: its motor outputs against ArduSub's, frame by frame);
* judges each SITL step against a tolerance derived from what SITL does that the emulation does
  not (:func:`sitl_band`): the emulation flown in SITL's conditions (its 1 cm position, its setpoint
  a loop late, its sensor noise) spans a cost range and moves the trajectory by a radius, and
  SITL's flights are within tolerance if their cost lies in that range and their trajectory within
  that radius of the emulation's, each widened by SITL's own spread between flights.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import uuv_envs  # noqa: F401  (registers the environments)
from benchmarks.provenance import provenance
from tuners.parm_export import export_parm, tuned_parameters
from tuners.results import PlanResult
from uuv_envs.ardusub.parameters import FIRMWARE, FIRMWARE_COMMIT, parameter
from uuv_envs.ardusub.parm import read_parm
from uuv_envs.ardusub.sitl import DEPTH_M
from uuv_envs.ardusub.space import GROUPS, TUNED
from uuv_envs.fileio import atomic_write_json

STEPS = (("roll", 5.0), ("pitch", 5.0), ("yaw", 5.0), ("z", 3.0), ("x", 3.0))
STAGE_DOF = {"rate_roll": "roll", "angle_roll": "roll", "rate_pitch": "pitch", "angle_pitch": "pitch",
             "rate_yaw": "yaw", "angle_yaw": "yaw", "depth": "z", "horizontal": "x"}


def _results(folder: Path) -> list[PlanResult]:
    out = []
    for path in sorted((folder / "records").glob("*.json")):
        rec = json.loads(path.read_text())
        if rec.get("status") == "ok" and rec["result"]["plan"].startswith("ardusub"):
            out.append(PlanResult.from_dict(rec["result"]))
    return out


def emulated(values: dict[str, float]) -> dict[str, float]:
    """The emulation's cost of ``values`` (over ArduSub's SITL defaults) on each step and the square (ln eTxIAE)."""
    out = {}
    for dof, _ in STEPS:
        env = gym.make(f"UUVStep-{dof}", vehicle="bluerov2-heavy", controller="ardusub").unwrapped
        full = np.array([values.get(n, v) for n, v in zip(TUNED, env.base_gains)])
        out[dof] = float(env.cost_function(full[None, :]).cost[0])
    env = gym.make("UUVSquare", vehicle="bluerov2-heavy", controller="ardusub").unwrapped
    full = np.array([values.get(n, v) for n, v in zip(TUNED, env.base_gains)])
    out["square"] = float(env.cost_function(full[None, :]).log_cost[0])
    return out


def stage_table(results: list[PlanResult]) -> list[dict]:
    """Per optimiser and stage: the seeds' best costs (median, min, max), the defaults' cost, values in range."""
    defaults = emulated({})
    rows = []
    for opt in sorted({r.optimizer for r in results}):
        runs = [r for r in results if r.optimizer == opt]
        for st in runs[0].stages:
            best = np.array([next(s for s in r.stages if s.stage == st.stage).best_cost for r in runs])
            in_range = True
            for r in runs:
                s = next(s for s in r.stages if s.stage == st.stage)
                for name in (n for g in s.loops for n in GROUPS[g]):
                    v = s.full_gains[TUNED.index(name)]
                    in_range &= parameter(name).low <= v <= parameter(name).high
            rows.append({"optimizer": opt, "stage": st.stage, "runs": len(runs), "median": float(np.median(best)),
                         "min": float(best.min()), "max": float(best.max()),
                         "defaults": defaults[STAGE_DOF[st.stage]], "in_range": in_range})
    return rows


TRANSIENT_S = 1.5  # the window after the step whose trajectories are compared point by point, s


def deviation(a: np.ndarray, b: np.ndarray, dof: str, t_step_s: float = 1.0, hz: float = 400.0) -> dict[str, float]:
    """Largest |a - b| of the stepped output over the transient window, and the RMS over the episode."""
    i = ("x", "y", "z", "roll", "pitch", "yaw").index(dof)
    n = min(len(a), len(b))
    d = np.abs(a[:n, i] - b[:n, i])
    k0, k1 = int(round(t_step_s * hz)), int(round((t_step_s + TRANSIENT_S) * hz)) + 1
    return {"transient_max": float(d[k0:k1].max()), "rms": float(np.sqrt(np.mean(d**2)))}


def _ardusub_step(dof: str, values: dict[str, float]) -> tuple[object, np.ndarray, np.ndarray]:
    """The ArduSub step environment of ``dof``, its packed parameter row for ``values`` (over SITL's defaults), its plant."""
    from uuv_envs.kernel.packing import pack_plant

    env = gym.make(f"UUVStep-{dof}", vehicle="bluerov2-heavy", controller="ardusub").unwrapped
    full = np.array([values.get(n, v) for n, v in zip(TUNED, env.base_gains)])
    return env, env.cost_function.packing.row(full), pack_plant(env.plant)


def replay(flight, dof: str, amplitude: float, values: dict[str, float], delays: tuple[int, ...] = (0, 1, 2)) -> dict:
    """The emulated controller fed a SITL flight's own states, frame by frame: its PWM against ArduSub's.

    Open loop: each frame the emulation reads the state SITL's vehicle was in and writes its
    motor outputs, which are compared with the outputs ArduSub sent for that frame. Of each group
    of four motors the differential part (each motor less the group's mean: what the attitude acts
    by) is compared apart from the common part (the throttle, which integrates the depth error and
    so drifts open loop: SITL's position is 1 cm quantised), in us. The step's setpoint reaches the
    emulated law ``d`` loops after the step for each ``d`` in ``delays``; the figures are those of the
    delay with the least mean differential residual over the second after the step (``setpoint_delay_frames``),
    beside that residual for every delay (``transient_residual_us``).
    """
    from uuv_envs.kernel.ardusub import ardusub_sample
    from uuv_envs.kernel.ardusub_layout import AS_PWM, AS_SIZE
    from uuv_envs.kernel.integration import generalised_force
    from uuv_envs.kernel.kinetics import vehicle_derivatives

    env, a, p = _ardusub_step(dof, values)
    idx = ("x", "y", "z", "roll", "pitch", "yaw").index(dof)
    s = flight.pwm[:, :8].astype(float)
    k0 = int(np.searchsorted(flight.t_s, env.task.t_step_s - 1e-9))
    k1 = int(np.searchsorted(flight.t_s, env.task.t_step_s + 1.0 - 1e-9))

    def differential(m: np.ndarray) -> np.ndarray:
        return np.hstack([m[:, g] - m[:, g].mean(axis=1, keepdims=True) for g in (slice(0, 4), slice(4, 8))])

    frames = len(flight.t_s) - 1
    states = {d: np.zeros(AS_SIZE) for d in delays}  # one controller per delay, all fed the same frames
    by_delay = {d: np.zeros((frames, 8)) for d in delays}
    cmd, mix, dx, tau, ref = np.zeros(8), np.zeros(8), np.zeros(13), np.zeros(6), np.zeros(6)
    for k in range(frames):
        x = flight.states[k]
        generalised_force(p, x[13:], tau)
        vehicle_derivatives(x, p, tau, dx)
        for delay, st in states.items():
            ref[idx] = amplitude if k >= k0 + delay else 0.0
            ardusub_sample(x, dx, st, a, ref, cmd, 8, mix)
            by_delay[delay][k] = st[AS_PWM : AS_PWM + 8]
    residual = {d: float(np.abs(differential(s) - differential(e))[k0:k1].mean()) for d, e in by_delay.items()}
    best = min(residual, key=residual.get)
    e = by_delay[best]
    d = np.abs(differential(s) - differential(e))
    return {"setpoint_delay_frames": best, "transient_residual_us": {str(k): v for k, v in residual.items()},
            "differential_median_us": float(np.median(d)), "differential_p95_us": float(np.percentile(d, 95)),
            "pwm_median_us": float(np.median(np.abs(s - e))), "pwm_p95_us": float(np.percentile(np.abs(s - e), 95))}


#: SITL's simulated position as ArduSub reads it (ArduPilot SIM_Aircraft.cpp update_position, AP_AHRS_SIM.cpp,
#: Location.cpp offset_latlng): the altitude in whole centimetres, truncated towards zero, and north and east as
#: whole 1e-7 degree steps of latitude and longitude, truncated towards zero. LATLON_TO_M is ArduPilot's metres per
#: 1e-7 degree of latitude; the longitude step is shorter by the cosine of SITL's home latitude.
LATLON_TO_M = 0.011131884502145034
_HOME_LAT_DEG = -35.363262


def sitl_position(x: float, y: float, z: float, depth_m: float) -> tuple[float, float, float]:
    """The plant's position (m, NED from the episode's origin) as ArduSub reads it in SITL with ``AHRS_EKF_TYPE 10``.

    The origin is ``depth_m`` below SITL's home at sea level; ArduSub's depth targets start from the depth it read
    at the origin, so the depth is returned relative to that reading, as the emulation's depth is to its origin.
    """
    east_step = LATLON_TO_M * math.cos(math.radians(_HOME_LAT_DEG))
    depth_read = math.floor((z + depth_m) * 100.0) / 100.0  # -int32(-(z + depth) * 100) / 100 for a depth > 0
    return (math.trunc(x / LATLON_TO_M) * LATLON_TO_M, math.trunc(y / east_step) * east_step,
            depth_read - math.floor(depth_m * 100.0) / 100.0)


#: SITL's accelerometer and gyro noise floor (AP_InertialSensor_SITL.cpp: uniform, 0.01 m/s^2 and 0.04 deg/s, on every
#: sample whatever SIM_ACC1_RND and SIM_GYR1_RND say); the emulation's variant adds it once per 400 Hz frame at full
#: amplitude, an upper bound on what SITL's faster, averaged samples pass through the INS filters.
ACCEL_NOISE_MSS, GYRO_NOISE_RADS = 0.01, float(np.radians(0.04))


def emulated_in_sitl_conditions(dof: str, amplitude: float, values: dict[str, float], *, depth_m: float | None = DEPTH_M,
                                setpoint_delay_frames: int = 0, imu_noise_seed: int | None = None,
                                duration_s: float | None = None) -> tuple[float, np.ndarray]:
    """The emulation flown as SITL flies it: the bridge's plant frames, the controllers reading what SITL gives them.

    The episode's loop at the controller's 400 Hz: ``ardusub_sample`` on the plant's state, then the plant
    advanced one frame with the bridge's own ``advance`` (what SITL's vehicle integrates). With ``depth_m``
    None, no delay and no noise the controllers read the exact state and the step cost is the environment's.
    Each option adds one thing SITL does and the emulation does not: ``depth_m`` the position as SITL hands it
    to ArduSub (:func:`sitl_position`; the x, y and z steps' depth setpoints, sent as true depths, then lie
    ``depth_m`` less its whole centimetres below the origin's reading), ``setpoint_delay_frames`` the step's
    setpoint reaching the controllers that many 2.5 ms loops later (a MAVLink setpoint sent with a frame acts in
    SITL one loop after it: fed SITL's own states, the emulated law gives ArduSub's outputs best with the setpoint
    one loop late, docs/results/ardusub-0.8.3.md section 2), ``imu_noise_seed`` SITL's sensor noise floor
    (:data:`ACCEL_NOISE_MSS`, :data:`GYRO_NOISE_RADS`).
    Returns the step IAE scored as a SITL flight is (``flight_cost.step_iae``) and the outputs (k, 6) at the frames.
    """
    from uuv_envs.ardusub.flight_cost import measured_outputs, step_iae
    from uuv_envs.ardusub.json_bridge import GRAVITY_MSS
    from uuv_envs.kernel.ardusub import ardusub_sample
    from uuv_envs.kernel.ardusub_layout import AS_SIZE
    from uuv_envs.kernel.integration import generalised_force
    from uuv_envs.kernel.kinetics import vehicle_derivatives
    from uuv_envs.kernel.stepper import advance
    from uuv_envs.simulation import DEFAULT_DT

    if isinstance(setpoint_delay_frames, bool) or not isinstance(setpoint_delay_frames, int) or setpoint_delay_frames < 0:
        raise ValueError(
            f"The 'setpoint_delay_frames' parameter must be an int >= 0. Got {setpoint_delay_frames!r} instead.")
    env, a, p = _ardusub_step(dof, values)
    n_thr = len(env.plant.thrusters.positions_m)
    hz = 400.0
    frames = int(round((env.task.duration_s if duration_s is None else duration_s) * hz))
    x = np.zeros(13 + n_thr)
    x[3] = 1.0
    st, cmd, mix = np.zeros(AS_SIZE), np.zeros(n_thr), np.zeros(8)
    dx, tau, out = np.zeros(x.size), np.zeros(6), np.zeros(6)
    rng = None if imu_noise_seed is None else np.random.default_rng(imu_noise_seed)
    idx = ("x", "y", "z", "roll", "pitch", "yaw").index(dof)
    ref = np.zeros(6)
    # SITL's step setpoints are depths below its home (the origin's true depth, plus the z step), which ArduSub
    # compares with its centimetre reading; relative to the reading at the origin they lie this much deeper
    target_offset_m = 0.0
    if depth_m is not None and dof in ("x", "y", "z"):
        target_offset_m = depth_m - math.floor(depth_m * 100.0) / 100.0
    states = np.empty((frames + 1, x.size))
    states[0] = x
    # what the controllers read: the state itself, or a buffer SITL's position and noise are written into
    seen = x if depth_m is None and rng is None else np.empty_like(x)
    for k in range(frames):
        generalised_force(p, x[13:], tau)
        vehicle_derivatives(x, p, tau, dx)
        if (k - setpoint_delay_frames) / hz >= env.task.t_step_s - 1e-9:
            ref[idx] = amplitude
            ref[2] = (amplitude if dof == "z" else 0.0) + target_offset_m
        if seen is not x:
            seen[:] = x
        if depth_m is not None:
            seen[0:3] = sitl_position(x[0], x[1], x[2], depth_m)
        if rng is not None:  # body rates (x[10:13]) and body accelerations (dx[7:10]) as the IMU reads them
            seen[10:13] += GYRO_NOISE_RADS * rng.uniform(-1.0, 1.0, 3)
            dx[7:10] += ACCEL_NOISE_MSS * rng.uniform(-1.0, 1.0, 3)
        ardusub_sample(seen, dx, st, a, ref, cmd, n_thr, mix)
        advance(x, p, cmd, 1.0 / hz, DEFAULT_DT, GRAVITY_MSS, out)
        states[k + 1] = x
    y = measured_outputs(states, p)
    return step_iae(np.arange(frames + 1) / hz, y[:, idx], amplitude, env.task.t_step_s), y


#: How many realisations of SITL's sensor noise the tolerance spans: if the noise were the only difference, a
#: SITL flight's own realisation would lie beyond the farthest of them with probability 1/(n + 1), 9 %.
NOISE_REALISATIONS = 10
#: The variants of the emulation in SITL's conditions whose spread is the tolerance of the SITL check: SITL's
#: position always, its setpoint on time or one loop late, without its sensor noise and with each realisation.
SITL_VARIANTS = tuple((delay, seed) for delay in (0, 1) for seed in (None, *range(NOISE_REALISATIONS)))
#: The least margin on a step cost's range in the SITL check: 1 % of the cost, above the largest spread between
#: three fresh SITL flights of a settled step measured in 0.8.1 and 0.8.2 (0.7 %).
COST_FLOOR = 0.01


def sitl_band(dof: str, amplitude: float, values: dict[str, float], depth_m: float) -> dict:
    """The tolerance of a step: what SITL's conditions do to the emulation's cost and trajectory.

    Flies the exact emulation and :data:`SITL_VARIANTS`. Returns the variants' costs, the cost range of the
    exact emulation and the variants, the variants' trajectories of the stepped output, and the radius: the
    largest distance of a variant's trajectory from the exact one over the transient (:data:`TRANSIENT_S`).
    """
    exact_cost, exact = emulated_in_sitl_conditions(dof, amplitude, values, depth_m=None)
    costs, trails = [], []
    for delay, seed in SITL_VARIANTS:
        c, y = emulated_in_sitl_conditions(dof, amplitude, values, depth_m=depth_m, setpoint_delay_frames=delay,
                                           imu_noise_seed=seed)
        costs.append(c)
        trails.append(y)
    radius = max(deviation(y, exact, dof)["transient_max"] for y in trails)
    return {"costs": costs, "exact_cost": exact_cost, "low": float(min(costs + [exact_cost])),
            "high": float(max(costs + [exact_cost])), "exact": exact, "trails": trails, "radius": radius}


def fly_sitl(binary: str, sets: dict[str, dict[str, float]], repeats: int, speedup: float) -> dict:
    """SITL costs of each named parameter set: ``repeats`` flights of every step and of the square.

    Each flight has a SITL of its own, booted for it: ArduSub's bottom detector counts the loops
    in which the vehicle is vertically still with the throttle at its lower limit (every arming's
    spool-up, held, adds 0.5 s) and resets the count only when its verdict changes, so within one
    SITL the n-th episode could start "on the bottom" (depth target 10 cm up) because of the
    episodes before it. Beside each step flight's cost: its trajectory's deviation from the
    emulation's (:func:`deviation`), and from the first SITL flight of the same episode (SITL
    against itself). Under ``failures``: each flight SITL failed (a RuntimeError of the session),
    flown once more in a fresh SITL; a second failure raises.
    """
    from uuv_envs.ardusub.sitl import SitlConfig, SitlSession

    config = SitlConfig(binary=binary, speedup=speedup)
    out: dict[str, dict[str, list[float]]] = {"failures": []}

    def fly(what: str, *args):  # one flight in a SITL of its own, again in a fresh one if SITL failed
        for attempt in (1, 2):
            with SitlSession(config) as session:
                t0 = time.perf_counter()
                try:
                    flight = getattr(session, what)(*args)
                except RuntimeError as exc:
                    out["failures"].append({"flight": [what, *args[:2]] if what == "fly_step" else [what],
                                            "attempt": attempt, "error": str(exc)})
                    if attempt == 2:
                        raise
                    continue
                return flight, time.perf_counter() - t0

    for name, values in sets.items():
        costs: dict[str, list] = {}
        trails: dict[str, list[np.ndarray]] = {}
        bands = {dof: sitl_band(dof, amp, values, config.depth_m) for dof, amp in STEPS}
        for _ in range(repeats):
            for dof, amp in STEPS:
                flight, wall = fly("fly_step", dof, amp, values)
                costs.setdefault("step_wall_s", []).append(wall)
                costs.setdefault(dof, []).append(flight.cost)
                costs.setdefault(f"{dof}_vs_emulation", []).append(deviation(flight.outputs, bands[dof]["exact"], dof))
                if dof not in trails:
                    costs.setdefault(f"{dof}_replay", []).append(replay(flight, dof, amp, values))
                else:
                    costs.setdefault(f"{dof}_vs_sitl", []).append(deviation(flight.outputs, trails[dof][0], dof))
                trails.setdefault(dof, []).append(flight.outputs)
        for dof, _ in STEPS:  # the tolerance: what SITL's conditions do, widened by SITL's own spread
            band, flown = bands[dof], costs[dof]
            spread = max((d["transient_max"] for d in costs.get(f"{dof}_vs_sitl", [])), default=0.0)
            cost_margin = max(max(flown) - min(flown), COST_FLOOR * float(np.median(flown)))
            tolerance = band["radius"] + spread
            devs = [deviation(y, band["exact"], dof)["transient_max"] for y in trails[dof]]
            costs[f"{dof}_tolerance"] = {
                "variants": [{"setpoint_delay_frames": d, "imu_noise_seed": s, "cost": c}
                             for (d, s), c in zip(SITL_VARIANTS, band["costs"])],
                "cost_low": band["low"], "cost_high": band["high"], "cost_margin": cost_margin,
                "costs_within": [band["low"] - cost_margin <= c <= band["high"] + cost_margin for c in flown],
                "radius": band["radius"], "sitl_trajectory_spread": spread, "trajectory_tolerance": tolerance,
                "deviation_from_emulation": devs, "trajectories_within": [d <= tolerance for d in devs],
                "deviation_from_nearest_variant": [
                    min(deviation(y, v, dof)["transient_max"] for v in band["trails"]) for y in trails[dof]],
            }
        for _ in range(repeats):
            flight, wall = fly("fly_square", values)
            costs.setdefault("square_wall_s", []).append(wall)
            costs.setdefault("square", []).append(flight.cost)
            costs.setdefault("square_completion_s", []).append(flight.completion_time_s)
        out[name] = costs
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the tables; ``--out`` writes them as JSON."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.studies.ardusub_check", description=__doc__.split("\n")[0])
    ap.add_argument("--records", type=Path, required=True, help="a uuv-bench output folder with ArduSub runs")
    ap.add_argument("--binary", default=None, help="an ardusub SITL binary: also fly in SITL")
    ap.add_argument("--parm", type=Path, default=Path("ardusub-best.parm"), help="where the best run's .parm goes")
    ap.add_argument("--repeats", type=int, default=2, help="SITL flights of each episode per parameter set")
    ap.add_argument("--speedup", type=float, default=10.0, help="SITL's --speedup")
    ap.add_argument("--out", type=Path, default=None, help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    results = _results(args.records)
    if not results:
        ap.error(f"no finished ArduSub run in {args.records}/records")
    table = stage_table(results)
    print(f"{'optimizer':<8}{'stage':<13}{'median':>9}{'min':>9}{'max':>9}{'defaults':>10}  in range")
    for r in table:
        print(f"{r['optimizer']:<8}{r['stage']:<13}{r['median']:>9.3f}{r['min']:>9.3f}{r['max']:>9.3f}"
              f"{r['defaults']:>10.3f}  {r['in_range']}")
    best = min((r for r in results if r.closing), key=lambda r: r.closing_of("tuned").log_cost)
    export_parm(best, args.parm)
    loaded = read_parm(args.parm)
    assert loaded == tuned_parameters(best), "the .parm file does not read back to the tuned values"
    ln = best.closing_of("tuned").log_cost
    print(f"best run: {best.optimizer} seed {best.seed}, closing ln eTxIAE {ln:.3f}; wrote {args.parm}")
    report = {"firmware": FIRMWARE, "commit": FIRMWARE_COMMIT, "provenance": provenance(),
              "stages": table, "best": {"optimizer": best.optimizer, "seed": best.seed, "parameters": loaded},
              "emulated": {"defaults": emulated({}), "best": emulated(loaded)}}
    report["emulated_in_sitl_conditions"] = {
        name: {dof: emulated_in_sitl_conditions(dof, amp, values, depth_m=DEPTH_M)[0] for dof, amp in STEPS}
        for name, values in (("defaults", {}), ("best", loaded))}
    print("emulated in SITL's conditions:", json.dumps(report["emulated_in_sitl_conditions"]))
    print("emulated:", json.dumps(report["emulated"]))
    if args.binary is not None:
        report["sitl"] = fly_sitl(args.binary, {"defaults": {}, "best": loaded}, args.repeats, args.speedup)
        print("sitl:", json.dumps(report["sitl"]))
    if args.out is not None:
        atomic_write_json(args.out, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
