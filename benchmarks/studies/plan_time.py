"""End-to-end wall time of whole tuning plans (the paper's 8.41 h staged and 61.46 h simultaneous).

Run ``python -m benchmarks.studies.plan_time`` (defaults: ``gp-bo`` on both paper plans, seed 0, one
process). Prints per plan: evaluations, wall time, simulation and optimiser time, and the
closing square evaluation; ``--optimizers`` and ``--seeds`` widen the grid.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from tuners import run_plan
from tuners.optimizer import check_optimizer_name
from tuners.paper import REPORTED
from tuners.plans import get_plan
from uuv_envs.fileio import atomic_write_json


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.studies.plan_time", description=__doc__.splitlines()[0])
    parser.add_argument("--optimizers", default="gp-bo", help="comma-separated backends (default gp-bo)")
    parser.add_argument("--plans", default="paper-staged,paper-simultaneous")
    parser.add_argument("--seeds", type=int, default=1, help="seeds 0..n-1 (default 1)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None, help="also write the rows to this JSON file")
    args = parser.parse_args(argv)
    try:
        optimizers = [check_optimizer_name(o.strip()) for o in args.optimizers.split(",")]
        plans = [get_plan(p.strip()) for p in args.plans.split(",")]
    except ValueError as exc:
        parser.error(str(exc))
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1. Got {args.seeds} instead.")
    rows = []
    head = (
        f"{'plan':<20} {'optimizer':<8} {'seed':>4} {'evals':>6} {'wall [s]':>9} {'sim [s]':>8} {'opt [s]':>8} "
        f"{'closing T [s]':>13} {'ln eTxIAE':>10} {'paper [h]':>9}"
    )
    print(head)
    print("-" * len(head))
    for plan in plans:
        for opt in optimizers:
            for seed in range(args.seeds):
                r = run_plan(plan, opt, seed=seed, workers=args.workers)
                c = r.closing_of("tuned")
                row = {
                    "plan": plan.name,
                    "optimizer": opt,
                    "seed": seed,
                    "evaluations": r.n_evaluations,
                    "wall_s": r.wall_time_s,
                    "sim_s": r.sim_time_s,
                    "opt_s": r.opt_time_s,
                    "closing_completion_s": c.completion_time_s,
                    "closing_log_cost": c.log_cost,
                }
                rows.append(row)
                ct = f"{c.completion_time_s:.2f}" if math.isfinite(c.completion_time_s) else "-"
                paper_h = REPORTED[plan.name]["hours"][0] if plan.name in REPORTED else math.nan
                print(
                    f"{plan.name:<20} {opt:<8} {seed:>4} {r.n_evaluations:>6} {r.wall_time_s:>9.1f} {r.sim_time_s:>8.1f} "
                    f"{r.opt_time_s:>8.1f} {ct:>13} {c.log_cost:>10.2f} {paper_h:>9.2f}"
                )
    if len(rows) > 1:
        for plan in plans:
            w = [r["wall_s"] for r in rows if r["plan"] == plan.name]
            print(f"{plan.name}: median wall {np.median(w):.1f} s over {len(w)} runs")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(args.out, rows, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
