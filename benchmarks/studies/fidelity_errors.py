"""Print the distribution of our errors against the recorded Simulink runs (``tests/data/simulink_runs.json``).

The bounds of ``tests/uuv_envs/test_fidelity.py`` are set from these figures (a stated margin over
each); rerun this script after any change to the kernel and compare its output with the figures
quoted there (a refactor that keeps the physics must print the same numbers, digit for digit)::

    NUMBA_NUM_THREADS=1 python -m benchmarks.studies.fidelity_errors [--data tests/data/simulink_runs.json]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np

from uuv_envs import DOFS, MANUAL_GAINS, SquareTask, StepTask, simulate, simulate_batch

DT = 2.5e-3
CONVERGENCE_RTOL = 1e-3  # cost at dt vs dt/2 (as in test_fidelity.py)
QUANTILES = (0.5, 0.9, 0.99)


def full_gains(run: dict) -> np.ndarray:
    """The (n, 18) gain vectors of a recorded run: base_gains with the tuned slots replaced."""
    base = np.asarray(run["base_gains"], dtype=float)
    mask = np.asarray(run["tuned_mask"], dtype=bool)
    g = np.tile(base, (len(run["evaluations"]), 1))
    g[:, mask] = np.array([e["gains"] for e in run["evaluations"]], dtype=float)
    return g


def recorded_costs(run: dict) -> np.ndarray:
    """The costs the original model recorded for a run's evaluations, shape (n,)."""
    return np.array([e["cost"] for e in run["evaluations"]], dtype=float)


def _describe(name: str, err: np.ndarray) -> None:
    qs = ", ".join(f"p{round(100 * q)} {np.quantile(err, q):.6e}" for q in QUANTILES)
    print(f"{name}: n={err.size}, {qs}, max {err.max():.6e}")


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = Path(__file__).resolve().parents[2] / "tests" / "data" / "simulink_runs.json"
    p.add_argument("--data", type=Path, default=default, help="the recorded runs (default: %(default)s)")
    args = p.parse_args(argv)
    runs = json.loads(args.data.read_text())["runs"]

    rel_conv, unconverged = [], []
    for run in (r for r in runs if r["task"] == "step"):
        g, rec = full_gains(run), recorded_costs(run)
        task = StepTask(dof=run["dof"])
        a = simulate_batch(g, task, dt=DT)
        b = simulate_batch(g, task, dt=DT / 2)
        conv = np.abs(a.cost - b.cost) / np.abs(b.cost)
        rel = np.abs(a.cost - rec) / rec
        ok = conv <= CONVERGENCE_RTOL
        rel_conv.append(rel[ok])
        for i in np.flatnonzero(~ok):
            unconverged.append((run["dof"], run["run"], int(i), float(rel[i]), float(conv[i])))
        worst = int(np.argmax(np.where(ok, rel, -1.0)))
        print(f"step {run['dof']:5s} run {run['run']!s:4s}: n={rel.size:4d}, max rel. error {rel[ok].max():.3e} at #{worst}")
    _describe("step, converged, relative error", np.concatenate(rel_conv))
    for dof, run_id, i, rel, conv in unconverged:
        print(f"step, not converged in dt: {dof} run {run_id} #{i}: rel. error {rel:.6e}, |c(dt) - c(dt/2)| / c {conv:.3e}")

    (sq,) = [r for r in runs if r["task"] == "square"]
    g, rec = full_gains(sq), recorded_costs(sq)
    b = simulate_batch(g, SquareTask())
    err = np.abs(b.log_cost - np.log(rec))
    nc = ~b.completed
    _describe("square, unfinished, |ln eTxIAE - ln recorded|", err[nc])
    print(f"square, unfinished: share within 1e-3 {np.mean(err[nc] <= 1e-3):.4f}; crashed {int(b.crashed.sum())}")
    for i in np.flatnonzero(b.completed):
        t = b.completion_time_s[i]
        print(f"square, completed #{i}: |dln| {err[i]:.6e}, completion {t:.6f} s, recorded cost {rec[i]:.6e}")

    ep = simulate(MANUAL_GAINS, SquareTask(max_duration_s=300.0))
    print(f"manual gains, square 300 s: completion {ep.completion_time_s:.6f} s, eTxIAE {ep.cost:.6e}, ln {ep.log_cost:.6f}")
    for dof in DOFS:
        env = gym.make(f"UUVStep-{dof}")
        env.reset(seed=0)
        k = 3 * DOFS.index(dof)
        info = env.step(MANUAL_GAINS[k : k + 3])[4]
        print(f"manual gains, UUVStep-{dof}: IAE {info['cost']:.6f}")
    if unconverged:
        dof, run_id, i = unconverged[0][:3]
        (run,) = [r for r in runs if r["task"] == "step" and r["dof"] == dof and r["run"] == run_id]
        gi, ri = full_gains(run)[i], recorded_costs(run)[i]
        for dt in (2.5e-3, 1.25e-3, 5e-4, 2.5e-4, 1e-4):
            c = simulate(gi, StepTask(dof=dof), dt=dt).cost
            print(f"{dof} run {run_id} #{i} at dt={dt:g}: cost {c:.6f} (recorded {ri:.6f}), rel. error {abs(c - ri) / ri:.6e}")
    print(f"(ln 2 = {math.log(2):.4f})")


if __name__ == "__main__":
    main()
