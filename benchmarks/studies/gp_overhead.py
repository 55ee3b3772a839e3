"""Optimiser overhead per iteration of the GP-based backends at n observations, in 3-D and 18-D.

Run ``python -m benchmarks.studies.gp_overhead``. Two cases on the real problems: the roll step stage
(3-D, IAE, the paper's box, other loops 0) with ``--n3`` = 200 points, and the square path (18-D,
log eTxIAE) with ``--n`` = 1000 points, gains uniform in the paper's box. Each backend is told
the same ``n`` evaluated points, then proposes points one at a time; every proposal is evaluated
and told before the next. The time per iteration is everything but the simulation (``ask`` plus
``tell``: for ``gp-bo`` the hyperparameter refit, the posterior, the lowest-mean search, the EI
maximisation and the plus rule). Backends, all in the same run:

* ``gp-bo`` in both refit modes (``refit="every"``, the default, and ``"schedule"``), told the
  cost in 3-D and (``transform="log"``) the log cost in 18-D;
* ``bo`` (skipped with a note when :mod:`tuners.backends.bo` does not import), and beside it
  ``bo`` with ``n_rescore=0``, which scores every candidate in double precision;
* ``botorch`` (skipped without torch and botorch);
* Optuna's ``GPSampler`` (needs torch; greenlet for its parallel L-BFGS), told the log cost.

Prints one table (median, and mean including the refits and the first cold fit, in ms; wall
time and the process's CPU time, which stays meaningful on a shared, oversubscribed machine) and
optionally writes it to JSON. Set ``OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1``; BLAS and torch run
on one thread here.
"""

from __future__ import annotations

import argparse
import time
import types
from collections.abc import Callable
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from uuv_envs import SEARCH_BOX, SquareTask, StepTask, simulate_batch
from uuv_envs.fileio import atomic_write_json

#: The roll loop's slots in the 18 gains (x, y, z, roll, pitch, yaw; kp, ki, kd each).
_ROLL = slice(9, 12)


class _Problem:
    """A case: its dimension, evaluation function and the n bulk points."""

    def __init__(self, name: str, dim: int, n: int, seed: int) -> None:
        self.name, self.dim, self.n = name, dim, n
        rng = np.random.default_rng(seed)
        self.u = rng.random((n, dim))
        self.cost, self.log_cost = self.evaluate(self.u)

    def evaluate(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = np.atleast_2d(u)
        if self.dim == 18:
            lo, hi = SEARCH_BOX[:, 0], SEARCH_BOX[:, 1]
            b = simulate_batch(lo + (hi - lo) * u, SquareTask())
        else:
            lo, hi = SEARCH_BOX[_ROLL, 0], SEARCH_BOX[_ROLL, 1]
            g = np.zeros((len(u), 18))
            g[:, _ROLL] = lo + (hi - lo) * u
            b = simulate_batch(g, StepTask(dof="roll"))
        return np.asarray(b.cost, float), np.asarray(b.log_cost, float)

    def context(self) -> types.SimpleNamespace:
        from tuners import SearchSpace

        names = tuple(f"g{i}" for i in range(self.dim))
        return types.SimpleNamespace(
            dim=self.dim,
            budget=self.n + 1000,
            observation=np.zeros(18),
            log_reward=self.dim == 18,
            space=SearchSpace(names=names, low=(0.0,) * self.dim, high=(1.0,) * self.dim),
        )


def _clock() -> np.ndarray:
    return np.array([time.perf_counter(), time.process_time()])


def time_optimizer(make: Callable[[], object], prob: _Problem, iterations: int) -> np.ndarray:
    """Wall and CPU seconds of ask + tell per iteration of a backend, shape (iterations, 2)."""
    opt = make()
    opt.tell(prob.u, prob.cost, prob.log_cost)
    times = []
    try:
        for _ in range(iterations):
            t0 = _clock()
            x = opt.ask(1)
            times.append(_clock() - t0)
            c, lc = prob.evaluate(x)
            t0 = _clock()
            opt.tell(x, c, lc)
            times[-1] += _clock() - t0
    finally:
        opt.close()
    return np.array(times)


def time_optuna_gp(prob: _Problem, iterations: int, seed: int) -> np.ndarray:
    """Wall and CPU seconds of ask + tell per trial of Optuna's GPSampler (told the log cost)."""
    import optuna
    from optuna.distributions import FloatDistribution

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    names = [f"g{i}" for i in range(prob.dim)]
    dists = {k: FloatDistribution(0.0, 1.0) for k in names}
    study = optuna.create_study(direction="minimize", sampler=optuna.samplers.GPSampler(seed=seed))
    study.add_trials(
        [
            optuna.trial.create_trial(params=dict(zip(names, map(float, row))), distributions=dists, value=float(v))
            for row, v in zip(prob.u, prob.log_cost)
        ]
    )
    times = []
    for _ in range(iterations):
        t0 = _clock()
        trial = study.ask(dists)
        times.append(_clock() - t0)
        x = np.array([trial.params[k] for k in names])
        _, lc = prob.evaluate(x)
        t0 = _clock()
        study.tell(trial, float(lc[0]))
        times[-1] += _clock() - t0
    return np.array(times)


def _backends(prob: _Problem, seed: int, args) -> list[tuple[str, Callable[[], list[float]] | None, str]]:
    """(label, timing thunk or None, note) per backend."""
    from tuners import make_optimizer, optimizer_names

    ctx = prob.context()
    gp_opts = {"transform": "log"} if prob.dim == 18 else {}
    rows: list[tuple[str, Callable[[], list[float]] | None, str]] = []
    for mode in ("every", "schedule"):
        opts = {**gp_opts, "refit": mode}
        rows.append(
            (
                f"gp-bo (refit={mode})",
                lambda opts=opts: time_optimizer(
                    lambda: make_optimizer("gp-bo", context=ctx, seed=seed, **opts), prob, args.iterations
                ),
                "",
            )
        )
    try:
        import tuners.backends.bo  # noqa: F401

        rows.append(
            ("bo", lambda: time_optimizer(lambda: make_optimizer("bo", context=ctx, seed=seed), prob, args.iterations), "")
        )
        rows.append(
            (
                "bo (n_rescore=0: every candidate in double precision)",
                lambda: time_optimizer(
                    lambda: make_optimizer("bo", context=ctx, seed=seed, n_rescore=0), prob, args.iterations
                ),
                "",
            )
        )
    except ImportError as exc:
        rows.append(("bo", None, f"skipped: tuners.backends.bo does not import ({exc})"))
    if args.botorch_iterations == 0:
        rows.append(("botorch", None, "skipped (--botorch-iterations 0)"))
    else:
        try:
            # the backend imports these lazily at its first iteration: import them untimed
            import botorch.acquisition.logei  # noqa: F401
            import botorch.fit  # noqa: F401
            import botorch.models  # noqa: F401
            import botorch.optim  # noqa: F401
            import gpytorch.mlls  # noqa: F401

            if "botorch" not in optimizer_names():
                from tuners import register_optimizer

                register_optimizer("botorch", "tuners.backends.botorch_backend:BoTorch", overwrite=True)
            rows.append(
                (
                    "botorch",
                    lambda: time_optimizer(
                        lambda: make_optimizer("botorch", context=ctx, seed=seed), prob, args.botorch_iterations
                    ),
                    "",
                )
            )
        except ImportError:
            rows.append(("botorch", None, "skipped: torch/botorch not installed"))
    if args.optuna_iterations == 0:
        rows.append(("optuna GPSampler", None, "skipped (--optuna-iterations 0)"))
    else:
        try:
            import optuna._gp.gp  # noqa: F401  (GPSampler's torch code, imported at its first ask)
            import torch  # noqa: F401

            rows.append(("optuna GPSampler", lambda: time_optuna_gp(prob, args.optuna_iterations, seed), ""))
        except ImportError:
            rows.append(("optuna GPSampler", None, "skipped: torch not installed"))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.studies.gp_overhead", description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="observations before timing, 18-D square case (default 1000)")
    parser.add_argument("--n3", type=int, default=200, help="observations before timing, 3-D roll case (default 200; 0 skips)")
    parser.add_argument("--iterations", type=int, default=40, help="timed iterations of gp-bo and bo (default 40)")
    parser.add_argument("--optuna-iterations", type=int, default=5, help="timed GPSampler iterations (default 5; 0 skips)")
    parser.add_argument("--botorch-iterations", type=int, default=5, help="timed botorch iterations (default 5; 0 skips)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    if args.n < 10 or args.iterations < 1 or args.optuna_iterations < 0 or args.botorch_iterations < 0:
        parser.error("--n must be >= 10, --iterations >= 1, --optuna-iterations and --botorch-iterations >= 0.")
    if args.n3 != 0 and args.n3 < 10:
        parser.error("--n3 must be 0 (skip) or >= 10.")
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    cases = ([("roll step, 3-D", 3, args.n3)] if args.n3 else []) + [("square, 18-D", 18, args.n)]
    results = []
    with threadpool_limits(limits=1):
        for name, dim, n in cases:
            prob = _Problem(name, dim, n, args.seed)
            for label, thunk, note in _backends(prob, args.seed, args):
                row = {"case": name, "dim": dim, "n": n, "backend": label, "note": note}
                if thunk is not None:
                    t = np.asarray(thunk())
                    row.update(
                        iterations=len(t),
                        ms_median=1e3 * float(np.median(t[:, 0])),
                        ms_mean=1e3 * float(np.mean(t[:, 0])),
                        ms_max=1e3 * float(np.max(t[:, 0])),
                        cpu_ms_median=1e3 * float(np.median(t[:, 1])),
                        cpu_ms_mean=1e3 * float(np.mean(t[:, 1])),
                    )
                results.append(row)
                _print_row(row)
    print()
    print("optimiser overhead per iteration (ask + tell), one thread")
    print("| case | n | backend | iterations | wall median [ms] | wall mean [ms] | CPU median [ms] | CPU mean [ms] |")
    print("|---|---|---|---|---|---|---|---|")
    for r in results:
        if "ms_median" in r:
            print(
                f"| {r['case']} | {r['n']} | {r['backend']} | {r['iterations']} | {r['ms_median']:.1f} | "
                f"{r['ms_mean']:.1f} | {r['cpu_ms_median']:.1f} | {r['cpu_ms_mean']:.1f} |"
            )
        else:
            print(f"| {r['case']} | {r['n']} | {r['backend']} | - | - | - | - | {r['note']} |")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(args.out, results, indent=2)
    return 0


def _print_row(r: dict) -> None:
    if "ms_median" in r:
        print(
            f"  {r['case']}, n = {r['n']}: {r['backend']}: median {r['ms_median']:.1f} ms, mean {r['ms_mean']:.1f} ms "
            f"(CPU {r['cpu_ms_median']:.1f}, {r['cpu_ms_mean']:.1f} ms)",
            flush=True,
        )
    else:
        print(f"  {r['case']}, n = {r['n']}: {r['backend']}: {r['note']}", flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
