"""Two optimisers on every 3-D instance through IOHprofiler, logged for IOHanalyzer, and the log read back.

Run ``python -m benchmarks.studies.ioh_run --out ioh_data`` (``--budget`` evaluations per run,
default 100; ``--runs`` per instance and optimiser, default 2; ``--instances`` a shell pattern).
Each instance is :func:`tuners.problems.to_ioh`; each optimiser's runs are logged by one
``ioh.logger.Analyzer`` into ``<out>/<optimiser>/``, the folder IOHanalyzer opens (zip it and
upload it, or point a local IOHanalyzer at it: docs/problems.md section 5). The optimisers are
uniform random search and CMA-ES (the ``cmaes`` package's ``CMA`` with the box as its bounds,
sigma a quarter of the box, restarted from the centre when it stops).

After the runs, :func:`read_back` parses what IOH wrote, as IOHanalyzer reads it: per problem, a
JSON meta file naming the function, its dimension, and per run its evaluations and best
``(evals, y, x)``, and a ``.dat`` file of space-separated ``evaluations raw_y`` rows, one block per
run, each row an improvement. It checks each run has ``--budget`` evaluations, its rows strictly
improve, and its last row and the meta file's best agree, and prints the counts and the size.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from tuners.problems import get, instance_ids, to_ioh

__all__ = ["random_search", "cma_es", "run", "read_back", "main"]


def random_search(problem, budget: int, rng: np.random.Generator) -> None:
    """Uniform points in ``problem.bounds``."""
    lb, ub = np.asarray(problem.bounds.lb), np.asarray(problem.bounds.ub)
    for _ in range(budget):
        problem(rng.uniform(lb, ub))


def cma_es(problem, budget: int, rng: np.random.Generator) -> None:
    """CMA-ES in the box (``cmaes.CMA`` with bounds), restarted from the centre when it stops."""
    from cmaes import CMA

    lb, ub = np.asarray(problem.bounds.lb), np.asarray(problem.bounds.ub)
    n = 0
    while n < budget:
        opt = CMA(mean=(lb + ub) / 2, sigma=float(np.min(ub - lb)) / 4, bounds=np.column_stack([lb, ub]),
                  seed=int(rng.integers(2**31)))
        while n < budget and not opt.should_stop():
            sols = []
            for _ in range(opt.population_size):
                if n == budget:
                    break
                x = opt.ask()
                sols.append((x, problem(x)))
                n += 1
            if len(sols) < opt.population_size:
                break
            opt.tell(sols)


OPTIMIZERS = {"random": random_search, "cmaes": cma_es}


def run(out: Path, ids: list[str], budget: int, runs: int) -> None:
    """Every optimiser's runs on every instance of ``ids``, logged under ``out/<optimiser>``."""
    import ioh

    for name, algo in OPTIMIZERS.items():
        logger = ioh.logger.Analyzer(root=str(out), folder_name=name, algorithm_name=name,
                                     algorithm_info=algo.__doc__.split("\n")[0])
        for iid in ids:
            problem = to_ioh(iid)
            problem.attach_logger(logger)
            for r in range(runs):
                algo(problem, budget, np.random.default_rng([r, list(OPTIMIZERS).index(name)]))
                problem.reset()
            problem.detach_logger()
        logger.close()


def read_back(out: Path, budget: int) -> dict[str, int]:
    """Parse and check the Analyzer files under ``out`` (see the module docstring); returns the counts."""
    metas = sorted(out.rglob("IOHprofiler_f*.json"))
    n_runs = n_rows = 0
    for meta_path in metas:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
        for scen in meta["scenarios"]:
            dat = (meta_path.parent / scen["path"]).read_text(encoding="utf-8").splitlines()
            blocks, cur = [], None
            for line in dat:
                if line.startswith("evaluations"):
                    cur = []
                    blocks.append(cur)
                else:
                    e, y = line.split()[:2]
                    cur.append((int(e), float(y)))
            if len(blocks) != len(scen["runs"]):
                raise AssertionError(f"{meta_path}: {len(blocks)} blocks, {len(scen['runs'])} runs")
            for block, r in zip(blocks, scen["runs"]):
                if r["evals"] != budget:
                    raise AssertionError(f"{meta_path}: a run of {r['evals']} evaluations, not {budget}")
                ys = [y for _, y in block]
                # every row an improvement, but the last, which IOH writes at the run's end in any case
                last_improves = len(ys) == 1 or ys[-1] < min(ys[:-1])
                if any(b >= a for a, b in zip(ys[:-1], ys[1:-1])) or not (last_improves or block[-1][0] == budget):
                    raise AssertionError(f"{meta_path}: rows that do not improve")
                if not np.isclose(min(ys), r["best"]["y"], rtol=1e-9, atol=0):
                    raise AssertionError(f"{meta_path}: best {r['best']['y']} but rows reach {min(ys)}")
                n_runs += 1
                n_rows += len(block)
    size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    return {"meta_files": len(metas), "runs": n_runs, "rows": n_rows, "bytes": size}


def main(argv: list[str] | None = None) -> None:
    """The command line."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.studies.ioh_run", description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--budget", type=int, default=100)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--instances", default=None, help="shell pattern over the ids (default: every 3-D instance)")
    args = ap.parse_args(argv)
    if args.out.exists() and any(args.out.iterdir()):
        raise SystemExit(f"--out {str(args.out)!r} is not empty: IOH would add numbered folders beside what is there.")
    ids = [i for i in instance_ids(args.instances) if get(i).dimension == 3]
    run(args.out, ids, args.budget, args.runs)
    counts = read_back(args.out, args.budget)
    print(f"{len(ids)} instances x {len(OPTIMIZERS)} optimisers x {args.runs} runs of {args.budget} evaluations: "
          f"{counts['meta_files']} meta files, {counts['runs']} runs, {counts['rows']} rows, "
          f"{counts['bytes'] / 1e6:.2f} MB in {args.out}")


if __name__ == "__main__":
    main()
