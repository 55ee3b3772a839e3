"""Speed of the compiled episode kernel: ms per episode, single call and batched.

Run ``python -m benchmarks.studies.kernel_speed`` (or ``make bench``). It prints, for a 20 s step
episode and an unfinished 100 s square episode:

* the median wall time of one :func:`uuv_envs.simulate` call on one thread (the kernel call
  only, as ``Episode.wall_time_s`` measures it);
* the median wall time of one ``env.step`` of ``gym.make(...)`` (wrappers, action mapping,
  validation, the kernel, the ``info`` dict), and its ratio to the kernel call;
* the median per-episode time of :func:`uuv_envs.simulate_batch` over a batch, on one thread
  and on all threads, and the batched/single throughput ratio;
* integration steps per second;

next to the original Simulink model's cost per evaluation (docs/model.md section 6: about 49 s per
step evaluation and 230 s per unfinished square evaluation). Gains are drawn uniformly from
the paper's search box with a fixed seed.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np

from tuners.paper import SIMULINK_S_PER_EVAL as SIMULINK_S
from uuv_envs import SEARCH_BOX, SquareTask, StepTask, search_box, simulate, simulate_batch
from uuv_envs.envs import default_base_gains
from uuv_envs.fileio import atomic_write_json
from uuv_envs.gains import loop_slice


def _gains(kind: str, n: int, rng: np.random.Generator) -> np.ndarray:
    if kind == "square":
        lo, hi = SEARCH_BOX[:, 0], SEARCH_BOX[:, 1]
        return lo + (hi - lo) * rng.random((n, 18))
    box = search_box(("yaw",))
    g = np.tile(default_base_gains("yaw"), (n, 1))
    g[:, loop_slice("yaw")] = box[:, 0] + (box[:, 1] - box[:, 0]) * rng.random((n, 3))
    return g


def _median_single(gains: np.ndarray, task, repeats: int) -> float:
    simulate(gains[0], task)  # compile / load the cache
    times = []
    for i in range(repeats):
        times.append(simulate(gains[i % len(gains)], task).wall_time_s)
    return float(np.median(times))


def _median_env_step(gains: np.ndarray, kind: str, repeats: int) -> tuple[float, float]:
    """Median wall time of ``env.step`` and, in the same calls, of the kernel inside it, s."""
    import gymnasium as gym

    env = gym.make("UUVSquare" if kind == "square" else "UUVStep-yaw")
    env.reset(seed=0)
    base = env.unwrapped
    actions = gains[:, base.slots]
    env.step(actions[0])  # compile / load the cache
    outer, inner = [], []
    for i in range(repeats):
        t0 = time.perf_counter()
        env.step(actions[i % len(actions)])
        outer.append(time.perf_counter() - t0)
        inner.append(base.last_episode.wall_time_s)
    return float(np.median(outer)), float(np.median(inner))


def _median_batch(gains: np.ndarray, task, threads: int, repeats: int) -> float:
    numba.set_num_threads(threads)
    simulate_batch(gains[:2], task)
    per_episode = [simulate_batch(gains, task).wall_time_s / len(gains) for _ in range(repeats)]
    return float(np.median(per_episode))


def run(batch: int = 64, repeats: int = 30, seed: int = 0) -> dict:
    """Measure and return the figures as a dict (also printed by :func:`main`)."""
    rng = np.random.default_rng(seed)
    max_threads = numba.config.NUMBA_NUM_THREADS
    results = {"machine": {"cpus": os.cpu_count(), "numba_threads": max_threads, "python": platform.python_version()}}
    for kind, task in (("step", StepTask(dof="yaw")), ("square", SquareTask())):
        gains = _gains(kind, 4 * batch, rng)
        if kind == "square":  # keep the unfinished episodes: the full 100 s
            done = simulate_batch(gains, task).completed
            gains = gains[~done][:batch]
        else:
            gains = gains[:batch]
        numba.set_num_threads(1)
        single = _median_single(gains, task, repeats)
        env_step, env_kernel = _median_env_step(gains, kind, repeats)
        batch1 = _median_batch(gains, task, 1, max(3, repeats // 10))
        batchn = _median_batch(gains, task, max_threads, max(3, repeats // 10))
        steps = int(round(task.duration_s / 2.5e-3))
        results[kind] = {
            "episode_s": task.duration_s,
            "single_ms": 1e3 * single,
            "env_step_ms": 1e3 * env_step,
            "env_step_kernel_ms": 1e3 * env_kernel,
            "env_step_over_kernel": env_step / env_kernel,
            "batch_1thread_ms_per_episode": 1e3 * batch1,
            f"batch_{max_threads}threads_ms_per_episode": 1e3 * batchn,
            "batched_throughput_ratio": single / batchn,
            "steps_per_s_single": steps / single,
            "steps_per_s_batched": steps / batchn,
            "simulink_s": SIMULINK_S[kind],
            "speedup_vs_simulink": SIMULINK_S[kind] / single,
        }
    numba.set_num_threads(max_threads)
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.studies.kernel_speed", description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=64, help="episodes per batch (default 64)")
    parser.add_argument("--repeats", type=int, default=30, help="single calls timed (default 30)")
    parser.add_argument("--out", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    if args.batch < 2 or args.repeats < 3:
        parser.error(f"--batch must be >= 2 and --repeats >= 3. Got {args.batch} and {args.repeats} instead.")
    t0 = time.perf_counter()
    r = run(batch=args.batch, repeats=args.repeats)
    nt = r["machine"]["numba_threads"]
    print(f"kernel speed, {r['machine']['cpus']} CPUs, {nt} numba threads, dt = 2.5 ms (medians)")
    head = (
        f"{'episode':<20} {'single [ms]':>11} {'env.step':>9} {'/kernel':>7} {'batch 1 thr':>11} "
        f"{f'batch {nt} thr':>11} {'ratio':>6} "
        f"{'steps/s':>10} {'Simulink [s]':>12} {'speed-up':>9}"
    )
    print(head)
    print("-" * len(head))
    for kind, label in (("step", "step, 20 s"), ("square", "square, 100 s unfin.")):
        f = r[kind]
        print(
            f"{label:<20} {f['single_ms']:>11.2f} {f['env_step_ms']:>9.2f} {f['env_step_over_kernel']:>7.3f} "
            f"{f['batch_1thread_ms_per_episode']:>11.2f} "
            f"{f[f'batch_{nt}threads_ms_per_episode']:>11.2f} {f['batched_throughput_ratio']:>6.2f} "
            f"{f['steps_per_s_batched']:>10.3g} {f['simulink_s']:>12.0f} {f['speedup_vs_simulink']:>9.3g}"
        )
    print(
        "single: the kernel call of uuv_envs.simulate; env.step: one step of gym.make(id) with its wrappers, "
        "and /kernel its ratio to the kernel call inside it; batch: simulate_batch per episode; ratio: single / "
        "batch on all threads"
    )
    print(f"(measured in {time.perf_counter() - t0:.1f} s)")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(args.out, r, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
