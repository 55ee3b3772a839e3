"""The robustness table: nominal-tuned against robust-tuned gains over the same held-out scenarios.

Run ``nice -n 10 python -m benchmarks.robustness --seeds 10`` (``--help`` for the options). For
each optimiser (default ``tpe`` and ``cmaes``) and seed it runs

* ``paper-staged`` (tuned on the nominal plant) and
* ``paper-staged-robust`` (:func:`tuners.robust.paper_staged_robust`: every stage on ``--train-n``
  training scenarios of ``--scenarios``, costed by ``--aggregate``, training seed 0),

and flies both final gain sets, and the manual gains, on the square (300 s cap) over the same
``--heldout-n`` held-out scenarios (sampling seed ``--heldout-seed``, default 1000, disjoint from
the training seed) with :func:`tuners.robust.closing_over_scenarios`. It writes
``<out>/robustness.csv`` (one row per gain set) and ``<out>/robustness.md`` (the table per plan
and optimiser: the mean completion rate over the seeds, the median of the per-run median
completion times and the worst completion time of any run); each run is stored in
``<out>/runs/`` as it finishes, and a rerun skips the runs already there.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from tuners.paper import STAGED
from tuners.plans import PLANS
from tuners.robust import ROBUST_STAGED, closing_over_scenarios, paper_staged_robust, run_robust_plan
from tuners.runner import closing_evaluation
from uuv_envs import MANUAL_GAINS

__all__ = ["run", "main", "COLUMNS"]

COLUMNS = (
    "plan", "optimizer", "seed", "completion_rate", "median_completion_s", "worst_completion_s", "q90_completion_s",
    "n_crashed", "nominal_completion_s", "evaluations", "tuning_wall_s", "gains",
)  # fmt: skip


def _num(v: float) -> float | str:
    return float(v) if math.isfinite(v) else "inf"


def _row(plan: str, optimizer: str, seed: int | str, gains: np.ndarray, heldout: dict[str, Any], n_evals: int,
         wall: float) -> dict[str, Any]:
    c = closing_over_scenarios(gains, heldout["name"], heldout["n"], heldout["seed"], label=plan)
    nominal = closing_evaluation(gains, plan)
    return {
        "plan": plan,
        "optimizer": optimizer,
        "seed": seed,
        "completion_rate": c.completion_rate,
        "median_completion_s": _num(c.median_completion_s),
        "worst_completion_s": _num(c.worst_completion_s),
        "q90_completion_s": _num(c.quantiles_s["q90"]),
        "n_crashed": c.n_crashed,
        "nominal_completion_s": _num(nominal.completion_time_s),
        "evaluations": n_evals,
        "tuning_wall_s": round(wall, 1),
        "gains": " ".join(f"{v:.6g}" for v in gains),
    }


def run(
    *,
    seeds: int = 10,
    optimizers: tuple[str, ...] = ("tpe", "cmaes"),
    budget_scale: float = 1.0,
    scenarios: str = "all",
    aggregate: str = "cvar:0.9",
    train_n: int = 16,
    heldout_n: int = 200,
    heldout_seed: int = 1000,
    out: Path = Path("robustness"),
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run (or resume) the grid and write the CSV and markdown; returns the rows."""
    out = Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    heldout = {"name": scenarios, "n": heldout_n, "seed": heldout_seed}
    plans = {
        STAGED: PLANS[STAGED],
        ROBUST_STAGED: paper_staged_robust(scenarios, train_n, 0, aggregate),
    }
    tag = f"scale{budget_scale:g}_{scenarios}_{aggregate.replace(':', '')}_n{train_n}_h{heldout_n}s{heldout_seed}"
    rows = []
    path = out / "runs" / f"manual_{scenarios}_h{heldout_n}s{heldout_seed}.json"
    if not path.exists():
        path.write_text(json.dumps(_row("manual", "-", "-", np.asarray(MANUAL_GAINS), heldout, 0, 0.0)))
    rows.append(json.loads(path.read_text()))
    for opt in optimizers:
        for seed in range(seeds):
            for name, plan in plans.items():
                path = out / "runs" / f"{name}_{opt}_{seed}_{tag}.json"
                if not path.exists():
                    t0 = time.perf_counter()
                    p = plan.with_budget_scale(budget_scale) if budget_scale != 1.0 else plan
                    res = run_robust_plan(p, opt, seed=seed, closing_cap_s=None)
                    wall = time.perf_counter() - t0
                    row = _row(name, opt, seed, np.asarray(res.final_gains), heldout, res.n_evaluations, wall)
                    path.write_text(json.dumps(row))
                    if progress:
                        print(f"{name:>20} {opt:>6} seed {seed}: completion {row['completion_rate']:.3f}, "
                              f"median {row['median_completion_s']}, worst {row['worst_completion_s']} "
                              f"({wall:.0f} s tuning)", flush=True)
                rows.append(json.loads(path.read_text()))
    with open(out / "robustness.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    (out / "robustness.md").write_text(markdown(rows, heldout=heldout, train=(scenarios, train_n, aggregate),
                                                budget_scale=budget_scale))
    return rows


def markdown(rows: list[dict[str, Any]], *, heldout: dict[str, Any], train: tuple[str, int, str], budget_scale: float) -> str:
    """The summary table per (plan, optimiser)."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["plan"], r["optimizer"]), []).append(r)
    lines = [
        f"Held-out set: {heldout['n']} scenarios of '{heldout['name']}' (seed {heldout['seed']}), square path, 300 s cap. "
        f"Robust training: {train[1]} scenarios of '{train[0]}' (seed 0), {train[2]}; budget scale {budget_scale:g}.",
        "",
        "| plan | optimizer | runs | completion rate (mean [min, max]) | median completion, s (median of runs) "
        "| worst completion, s (worst run) | nominal completion, s (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    for (plan, opt), rs in groups.items():
        rate = np.array([r["completion_rate"] for r in rs], dtype=float)
        med = np.array([float(r["median_completion_s"]) for r in rs])
        worst = np.array([float(r["worst_completion_s"]) for r in rs])
        nom = np.array([float(r["nominal_completion_s"]) for r in rs])
        lines.append(
            f"| {plan} | {opt} | {len(rs)} | {rate.mean():.3f} [{rate.min():.3f}, {rate.max():.3f}] | "
            f"{np.median(med):.1f} | {worst.max():.1f} | {np.median(nom):.1f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.robustness", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds per optimiser and plan (default 10)")
    parser.add_argument("--optimizers", nargs="+", default=["tpe", "cmaes"], help="default: tpe cmaes")
    parser.add_argument("--budget-scale", type=float, default=1.0, help="scale every stage budget (default 1)")
    parser.add_argument("--scenarios", default="all", help="training and held-out set name (default 'all')")
    parser.add_argument("--aggregate", default="cvar:0.9", help="robust cost (default cvar:0.9)")
    parser.add_argument("--train-n", type=int, default=16, help="training scenarios (default 16)")
    parser.add_argument("--heldout-n", type=int, default=200, help="held-out scenarios (default 200)")
    parser.add_argument("--heldout-seed", type=int, default=1000, help="held-out sampling seed (default 1000)")
    parser.add_argument("--out", type=Path, default=Path("robustness"), help="output folder (default ./robustness)")
    a = parser.parse_args(argv)
    run(seeds=a.seeds, optimizers=tuple(a.optimizers), budget_scale=a.budget_scale, scenarios=a.scenarios,
        aggregate=a.aggregate, train_n=a.train_n, heldout_n=a.heldout_n, heldout_seed=a.heldout_seed, out=a.out)
    print((a.out / "robustness.md").read_text())
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
