"""Speed of one gain set over a scenario set: the batch speed-up holds across scenarios.

Run ``nice -n 10 python -m benchmarks.studies.scenario_speed`` (``NUMBA_NUM_THREADS`` = the cores to
use, 2 by default on the reference machine). It times, for one step-task gain set (the manual
yaw gains on ``UUVStep-yaw``):

* one episode on the nominal plant (:func:`uuv_envs.simulation.run_problem`, one thread),
* the same gain set over a ``--n``-scenario set (default 64 of ``all``: currents, parameter
  errors, faults, noise, delays) in one batched kernel call
  (:class:`uuv_envs.scenarios.ScenarioEvaluator`) on all numba threads,
* the same gain set 64 times on the nominal plant in one batched call (the plain batch, for
  the scenario batch's overhead over it, which does not depend on the load),
* ``env.step`` of the nominal env and its ratio to the kernel call (the single-env fast path),

and prints the medians, wall and CPU time, and the ratio ``n x single / batch``. The target
is a ratio of at least 1.7 on 2 cores. The three are timed in interleaved rounds
(4 single calls, one scenario batch, one plain batch), so that a drift of the machine's speed
moves them alike; the median and range of the per-round ratios are printed too. Read the wall
times: with numba's OpenMP layer the idle pool thread spins for a while after a parallel call,
so the CPU time of a one-thread call right after a batch exceeds its wall time.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numba
import numpy as np

from uuv_envs import MANUAL_GAINS, StepTask
from uuv_envs.envs import default_base_gains
from uuv_envs.fileio import atomic_write_json
from uuv_envs.gains import loop_slice
from uuv_envs.scenarios import ScenarioEvaluator
from uuv_envs.simulation import problem, run_problem, run_problem_batch

TARGET_RATIO = 1.7


def _timed(call, repeats: int) -> tuple[float, float]:
    """Median wall and CPU time of ``call()`` over ``repeats`` calls, s."""
    wall, cpu = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        call()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu))


def run(n: int = 64, repeats: int = 15, scenarios: str = "all", seed: int = 0) -> dict:
    """Measure and return the figures."""
    import gymnasium as gym

    import uuv_envs  # noqa: F401

    task = StepTask(dof="yaw")
    g = default_base_gains("yaw")
    g[loop_slice("yaw")] = np.asarray(MANUAL_GAINS)[loop_slice("yaw")]
    prob = problem(task)
    ev = ScenarioEvaluator(task, {"name": scenarios, "n": n, "seed": seed}, aggregate="cvar:0.9")
    rng = np.random.default_rng(seed)
    threads = numba.config.NUMBA_NUM_THREADS
    rows = g[None, :].copy()
    plain_rows = np.ascontiguousarray(np.tile(g, (n, 1)))
    numba.set_num_threads(1)
    run_problem(g, prob)  # compile / load the caches
    numba.set_num_threads(threads)
    ev.run(rows, ev.draw_seeds(rng))
    run_problem_batch(plain_rows, prob)
    # Interleaved rounds (4 single episodes on one thread, then one scenario batch and one plain
    # batch on all threads), so that a drift in the machine's speed - a shared or throttled
    # host - moves every figure alike; each round also gives its own ratio.
    t_single, c_single, t_batch, c_batch, t_plain, c_plain, ratios = [], [], [], [], [], [], []
    for _ in range(repeats):
        numba.set_num_threads(1)
        w, c = _timed(lambda: run_problem(g, prob), 4)
        t_single.append(w)
        c_single.append(c)
        numba.set_num_threads(threads)
        w, c = _timed(lambda: ev.run(rows, ev.draw_seeds(rng)), 1)
        t_batch.append(w)
        c_batch.append(c)
        w, c = _timed(lambda: run_problem_batch(plain_rows, prob), 1)
        t_plain.append(w)
        c_plain.append(c)
        ratios.append(n * t_single[-1] / t_batch[-1])
    single, single_cpu = float(np.median(t_single)), float(np.median(c_single))
    batch, batch_cpu = float(np.median(t_batch)), float(np.median(c_batch))
    plain, plain_cpu = float(np.median(t_plain)), float(np.median(c_plain))
    env = gym.make("UUVStep-yaw")
    env.reset(seed=0)
    a = g[loop_slice("yaw")]
    env.step(a)
    numba.set_num_threads(1)
    outer, inner = [], []
    for _ in range(repeats * 4):
        t0 = time.perf_counter()
        env.step(a)
        outer.append(time.perf_counter() - t0)
        inner.append(env.unwrapped.last_episode.wall_time_s)
    numba.set_num_threads(threads)
    ratio = n * single / batch
    return {
        "machine": {"cpus": os.cpu_count(), "numba_threads": threads, "load_avg": os.getloadavg()},
        "scenarios": ev.scenarios.name,
        "single_episode_ms": 1e3 * single,
        "single_episode_cpu_ms": 1e3 * single_cpu,
        "set_batch_ms": 1e3 * batch,
        "set_batch_cpu_ms": 1e3 * batch_cpu,
        "plain_batch_ms": 1e3 * plain,
        "plain_batch_cpu_ms": 1e3 * plain_cpu,
        "n": n,
        "ratio_n_single_over_batch": ratio,
        "ratio_per_round_median": float(np.median(ratios)),
        "ratio_per_round_range": (float(np.min(ratios)), float(np.max(ratios))),
        "cpu_ratio_n_single_over_batch": n * single_cpu / batch_cpu,
        "target_ratio": TARGET_RATIO,
        "meets_target": bool(ratio >= TARGET_RATIO),
        "env_step_ms": 1e3 * float(np.median(outer)),
        "env_step_kernel_ms": 1e3 * float(np.median(inner)),
        "env_step_over_kernel": float(np.median(outer) / np.median(inner)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.studies.scenario_speed", description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=64, help="scenarios in the set (default 64)")
    parser.add_argument(
        "--repeats",
        type=int,
        default=15,
        help="interleaved rounds: 4 single calls, one scenario batch, one plain batch (default 15)",
    )
    parser.add_argument("--scenarios", default="all", help="the named set (default 'all')")
    parser.add_argument("--out", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    r = run(n=args.n, repeats=args.repeats, scenarios=args.scenarios)
    m = r["machine"]
    print(f"machine: {m['cpus']} CPUs, {m['numba_threads']} numba threads, load average {m['load_avg'][0]:.1f}")
    print(f"one step episode (nominal, 1 thread): median {r['single_episode_ms']:.2f} ms wall, "
          f"{r['single_episode_cpu_ms']:.2f} ms CPU")
    print(f"{r['n']} scenarios ({r['scenarios']}) in one batched call: median {r['set_batch_ms']:.1f} ms wall, "
          f"{r['set_batch_cpu_ms']:.1f} ms CPU")
    print(f"{r['n']} nominal episodes in one batched call: median {r['plain_batch_ms']:.1f} ms wall, "
          f"{r['plain_batch_cpu_ms']:.1f} ms CPU (scenario batch / plain batch: "
          f"{r['set_batch_ms'] / r['plain_batch_ms']:.2f} wall, {r['set_batch_cpu_ms'] / r['plain_batch_cpu_ms']:.2f} CPU)")
    print(f"ratio {r['n']} x single / batch: {r['ratio_n_single_over_batch']:.2f} wall (target >= {TARGET_RATIO}: "
          f"{'met' if r['meets_target'] else 'NOT met'}), {r['cpu_ratio_n_single_over_batch']:.2f} CPU")
    lo, hi = r["ratio_per_round_range"]
    print(f"per interleaved round: median ratio {r['ratio_per_round_median']:.2f}, range [{lo:.2f}, {hi:.2f}] "
          f"over {args.repeats} rounds")
    print(f"env.step (nominal): median {r['env_step_ms']:.2f} ms, kernel {r['env_step_kernel_ms']:.2f} ms, "
          f"ratio {r['env_step_over_kernel']:.3f}")
    if args.out is not None:
        atomic_write_json(args.out, r, indent=2)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
