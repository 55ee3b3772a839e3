"""ArduSub's tuned parameters against its defaults, in the emulation and in ArduSub's own SITL (docs/results/ardusub-0.8.md).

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
  states (:func:`replay`: its motor outputs against ArduSub's, frame by frame).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import uuv_envs  # noqa: F401  (registers the environments)
from tuners.parm_export import export_parm, tuned_parameters
from tuners.results import PlanResult
from uuv_envs.ardusub.parameters import FIRMWARE, FIRMWARE_COMMIT, parameter
from uuv_envs.ardusub.parm import read_parm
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


def emulated_trail(dof: str, values: dict[str, float]) -> np.ndarray:
    """The emulation's outputs (k, 6) at the 400 Hz control instants of the step episode of ``dof``."""
    env = gym.make(f"UUVStep-{dof}", vehicle="bluerov2-heavy", controller="ardusub", record_trail=True).unwrapped
    env.reset()
    full = np.array([values.get(n, v) for n, v in zip(TUNED, env.base_gains)])
    env.step(full[env.slots])
    return env.last_episode.trail.measurement


def deviation(a: np.ndarray, b: np.ndarray, dof: str, t_step_s: float = 1.0, hz: float = 400.0) -> dict[str, float]:
    """Largest |a - b| of the stepped output over the transient window, and the RMS over the episode."""
    i = ("x", "y", "z", "roll", "pitch", "yaw").index(dof)
    n = min(len(a), len(b))
    d = np.abs(a[:n, i] - b[:n, i])
    k0, k1 = int(round(t_step_s * hz)), int(round((t_step_s + TRANSIENT_S) * hz)) + 1
    return {"transient_max": float(d[k0:k1].max()), "rms": float(np.sqrt(np.mean(d**2)))}


def replay(flight, dof: str, amplitude: float, values: dict[str, float]) -> dict[str, float]:
    """The emulated controller fed a SITL flight's own states, frame by frame: its PWM against ArduSub's.

    Open loop: each frame the emulation reads the state SITL's vehicle was in and writes its
    motor outputs, which are compared with the outputs ArduSub sent for that frame. Of each group
    of four motors the differential part (each motor less the group's mean: what the attitude acts
    by) is compared apart from the common part (the throttle, which integrates the depth error and
    so drifts open loop: SITL's position is 1 cm quantised), in us.
    """
    from uuv_envs.kernel.ardusub import ardusub_sample
    from uuv_envs.kernel.ardusub_layout import AS_PWM, AS_SIZE
    from uuv_envs.kernel.integration import generalised_force
    from uuv_envs.kernel.kinetics import vehicle_derivatives
    from uuv_envs.kernel.packing import pack_plant

    env = gym.make(f"UUVStep-{dof}", vehicle="bluerov2-heavy", controller="ardusub").unwrapped
    full = np.array([values.get(n, v) for n, v in zip(TUNED, env.base_gains)])
    a, p = env.cost_function.packing.row(full), pack_plant(env.plant)
    st, cmd, mix, dx, tau = np.zeros(AS_SIZE), np.zeros(8), np.zeros(8), np.zeros(13), np.zeros(6)
    idx = ("x", "y", "z", "roll", "pitch", "yaw").index(dof)
    emu = []
    for k in range(len(flight.t_s) - 1):
        x = flight.states[k]
        generalised_force(p, x[13:], tau)
        vehicle_derivatives(x, p, tau, dx)
        ref = np.zeros(6)
        ref[idx] = amplitude if flight.t_s[k] >= env.task.t_step_s - 1e-9 else 0.0
        ardusub_sample(x, dx, st, a, ref, cmd, 8, mix)
        emu.append(st[AS_PWM : AS_PWM + 8].copy())
    e, s = np.array(emu), flight.pwm[:, :8].astype(float)

    def differential(m: np.ndarray) -> np.ndarray:
        return np.hstack([m[:, g] - m[:, g].mean(axis=1, keepdims=True) for g in (slice(0, 4), slice(4, 8))])

    d = np.abs(differential(s) - differential(e))
    return {"differential_median_us": float(np.median(d)), "differential_p95_us": float(np.percentile(d, 95)),
            "pwm_median_us": float(np.median(np.abs(s - e))), "pwm_p95_us": float(np.percentile(np.abs(s - e), 95))}


def fly_sitl(binary: str, sets: dict[str, dict[str, float]], repeats: int, speedup: float) -> dict:
    """SITL costs of each named parameter set: ``repeats`` flights of every step and of the square.

    Each flight has a SITL of its own, booted for it: ArduSub's bottom detector counts the loops
    in which the vehicle is vertically still with the throttle at its lower limit (every arming's
    spool-up, held, adds 0.5 s) and resets the count only when its verdict changes, so within one
    SITL the n-th episode could start "on the bottom" (depth target 10 cm up) because of the
    episodes before it. Beside each step flight's cost: its trajectory's deviation from the
    emulation's (:func:`deviation`), and from the first SITL flight of the same episode (SITL
    against itself).
    """
    from uuv_envs.ardusub.sitl import SitlConfig, SitlSession

    config = SitlConfig(binary=binary, speedup=speedup)
    out: dict[str, dict[str, list[float]]] = {}
    for name, values in sets.items():
        costs: dict[str, list] = {}
        first: dict[str, np.ndarray] = {}
        for _ in range(repeats):
            for dof, amp in STEPS:
                with SitlSession(config) as session:
                    t0 = time.perf_counter()
                    flight = session.fly_step(dof, amp, values)
                    costs.setdefault("step_wall_s", []).append(time.perf_counter() - t0)
                costs.setdefault(dof, []).append(flight.cost)
                emu = emulated_trail(dof, values)
                costs.setdefault(f"{dof}_vs_emulation", []).append(deviation(flight.outputs, emu, dof))
                if dof not in first:
                    costs.setdefault(f"{dof}_replay", []).append(replay(flight, dof, amp, values))
                if dof in first:
                    costs.setdefault(f"{dof}_vs_sitl", []).append(deviation(flight.outputs, first[dof], dof))
                else:
                    first[dof] = flight.outputs
            with SitlSession(config) as session:
                t0 = time.perf_counter()
                flight = session.fly_square(values)
                costs.setdefault("square_wall_s", []).append(time.perf_counter() - t0)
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
    report = {"firmware": FIRMWARE, "commit": FIRMWARE_COMMIT, "cpu": platform.processor() or platform.machine(),
              "stages": table, "best": {"optimizer": best.optimizer, "seed": best.seed, "parameters": loaded},
              "emulated": {"defaults": emulated({}), "best": emulated(loaded)}}
    print("emulated:", json.dumps(report["emulated"]))
    if args.binary is not None:
        report["sitl"] = fly_sitl(args.binary, {"defaults": {}, "best": loaded}, args.repeats, args.speedup)
        print("sitl:", json.dumps(report["sitl"]))
    if args.out is not None:
        atomic_write_json(args.out, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
