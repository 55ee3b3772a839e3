"""Optimiser overhead per iteration of ``gp-bo`` at n observations in 18-D, against Optuna's GPSampler.

Run ``python -m benchmarks.gp_overhead``. Both samplers are given the same ``n`` (default
1000) evaluated points of the real 18-gain problem (``UUVSquare``, log eTxIAE, gains uniform in
the paper's box), then each proposes points one at a time; every proposal is evaluated and
told before the next. The time per iteration is everything but the simulation: for ``gp-bo``
the hyperparameter refits (on their schedule), the posterior, the lowest-mean search, the EI
maximisation and the plus rule; for GPSampler its ``ask`` (refit on all trials plus logEI
optimisation; it needs torch, the ``rl`` extra, and uses greenlet, in the ``dev`` extra, for its
parallel L-BFGS). Prints medians (and means) and their ratio.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from uuv_envs import GAIN_LABELS, SEARCH_BOX, SquareTask, simulate_batch


class _Ctx:
    def __init__(self, dim: int) -> None:
        self.dim = dim


def _problem(n: int, seed: int):
    rng = np.random.default_rng(seed)
    u = rng.random((n, 18))
    lo, hi = SEARCH_BOX[:, 0], SEARCH_BOX[:, 1]
    b = simulate_batch(lo + (hi - lo) * u, SquareTask())
    return u, b.cost, b.log_cost

def _evaluate(u: np.ndarray):
    lo, hi = SEARCH_BOX[:, 0], SEARCH_BOX[:, 1]
    b = simulate_batch(lo + (hi - lo) * u[None, :], SquareTask())
    return b.cost, b.log_cost


def time_gp_bo(u, cost, log_cost, iterations: int, seed: int) -> list[float]:
    from tuners.backends.gp_bo import GPBO

    opt = GPBO(context=_Ctx(18), seed=seed, transform="log")
    opt.tell(u, cost, log_cost)
    times = []
    for _ in range(iterations):
        t0 = time.perf_counter()
        x = opt.ask(1)
        times.append(time.perf_counter() - t0)
        c, lc = _evaluate(x[0])
        t0 = time.perf_counter()
        opt.tell(x, c, lc)
        times[-1] += time.perf_counter() - t0
    return times


def time_optuna_gp(u, log_cost, iterations: int, seed: int) -> list[float]:
    import optuna
    from optuna.distributions import FloatDistribution

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    dists = {k: FloatDistribution(0.0, 1.0) for k in GAIN_LABELS}
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.GPSampler(seed=seed))
    study.add_trials(
        [optuna.trial.create_trial(params=dict(zip(GAIN_LABELS, map(float, row))), distributions=dists, value=float(v))
         for row, v in zip(u, log_cost)]
    )
    times = []
    for _ in range(iterations):
        t0 = time.perf_counter()
        trial = study.ask(dists)
        times.append(time.perf_counter() - t0)
        x = np.array([trial.params[k] for k in GAIN_LABELS])
        _, lc = _evaluate(x)
        t0 = time.perf_counter()
        study.tell(trial, float(lc[0]))
        times[-1] += time.perf_counter() - t0
    return times


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.gp_overhead", description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="observations before timing (default 1000)")
    parser.add_argument("--iterations", type=int, default=40, help="timed gp-bo iterations (default 40)")
    parser.add_argument("--optuna-iterations", type=int, default=5, help="timed GPSampler iterations (default 5; 0 skips)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    if args.n < 10 or args.iterations < 1 or args.optuna_iterations < 0:
        parser.error("--n must be >= 10, --iterations >= 1 and --optuna-iterations >= 0.")
    u, cost, log_cost = _problem(args.n, args.seed)
    with threadpool_limits(limits=1):
        ours = time_gp_bo(u, cost, log_cost, args.iterations, args.seed)
        theirs = time_optuna_gp(u, log_cost, args.optuna_iterations, args.seed) if args.optuna_iterations else []
    res = {
        "n": args.n,
        "dim": 18,
        "gp_bo_ms_median": 1e3 * float(np.median(ours)),
        "gp_bo_ms_mean": 1e3 * float(np.mean(ours)),
        "gp_bo_ms_max": 1e3 * float(np.max(ours)),
        "gp_bo_iterations": len(ours),
    }
    print(f"optimiser overhead per iteration at n = {args.n} observations, 18-D, one thread")
    print(f"  gp-bo (EI-plus, active set 300): median {res['gp_bo_ms_median']:.1f} ms, mean {res['gp_bo_ms_mean']:.1f} ms, "
          f"max {res['gp_bo_ms_max']:.0f} ms over {len(ours)} iterations")
    if theirs:
        res.update(
            optuna_gp_ms_median=1e3 * float(np.median(theirs)),
            optuna_gp_ms_mean=1e3 * float(np.mean(theirs)),
            optuna_gp_iterations=len(theirs),
            ratio_median=float(np.median(theirs) / np.median(ours)),
        )
        print(f"  Optuna GPSampler:              median {res['optuna_gp_ms_median']:.0f} ms over {len(theirs)} iterations")
        print(f"  ratio (GPSampler / gp-bo, medians): {res['ratio_median']:.0f}x")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
