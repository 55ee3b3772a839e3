"""gp-bo's threshold hits on the paper's stages next to the recorded MATLAB bayesopt runs'.

Run ``python -m benchmarks.gp_bo_fidelity --staged-seeds 10 --simultaneous-seeds 4 --out runs/gp_bo_fidelity``.
Each run is ``tuners.run_plan(plan, "gp-bo", seed=s)`` with the backend's defaults (or
``--options``), one JSON record per run in ``--out`` (an existing record is reused, so the
command resumes). The table pools the stages as the paper reports the MATLAB runs
(:data:`tuners.paper.MATLAB_HITS`): the attitude stages (roll, pitch, yaw of paper-staged), the
position stages (x, y, z) and the square path (paper-simultaneous). For each pool: hits / runs
with a 95 % Wilson interval, MATLAB's with its interval, and Fisher's exact test (two-sided) of
the two 2x2 counts. ``--workers`` runs plans in parallel processes (one thread each).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from scipy.stats import binomtest, fisher_exact

from tuners.paper import MATLAB_HITS, SIMULTANEOUS, STAGED

#: Which stages of which plan form each pool of MATLAB_HITS.
POOLS = {
    "attitude": (STAGED, ("roll", "pitch", "yaw")),
    "position": (STAGED, ("x", "y", "z")),
    "square": (SIMULTANEOUS, ("square",)),
}


def record_path(out: Path, plan: str, seed: int) -> Path:
    return out / f"{plan}_seed{seed}.json"


def run_one(plan: str, seed: int, options: dict, path: str) -> dict:
    """Run one plan with gp-bo and write its record (stage hits, evaluations, best costs, times)."""
    import tuners
    from tuners.runner import worker_init

    worker_init()
    t0 = time.perf_counter()
    r = tuners.run_plan(plan, "gp-bo", seed=seed, options=options or None)
    rec = {
        "plan": plan,
        "seed": seed,
        "options": options,
        "wall_s": time.perf_counter() - t0,
        "stages": [
            {
                "name": s.stage,
                "reached": bool(s.threshold_reached),
                "n": s.n_evaluations,
                "best": float(s.best_cost),
                "threshold": s.cost_threshold,
                "opt_s": s.opt_time_s,
                "sim_s": s.sim_time_s,
            }
            for s in r.stages
        ],
    }
    Path(path).write_text(json.dumps(rec, indent=1))
    return rec


def wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of k successes in n trials."""
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return float(ci.low), float(ci.high)


def hit_table(records: list[dict]) -> list[dict]:
    """One row per pool: our hits and runs, MATLAB's, Wilson intervals, Fisher's exact p."""
    rows = []
    for pool, (plan, stages) in POOLS.items():
        k = n = 0
        for rec in records:
            if rec["plan"] != plan:
                continue
            for s in rec["stages"]:
                if s["name"] in stages:
                    k += int(s["reached"])
                    n += 1
        mk, mn = MATLAB_HITS[pool]
        row = {"pool": pool, "hits": k, "runs": n, "matlab_hits": mk, "matlab_runs": mn}
        row["matlab_ci"] = wilson(mk, mn)
        if n:
            row["ci"] = wilson(k, n)
            row["fisher_p"] = float(fisher_exact([[k, n - k], [mk, mn - mk]]).pvalue)
        rows.append(row)
    return rows


def format_table(rows: list[dict]) -> str:
    lines = [
        "| stages | gp-bo hits / runs | rate [95 % Wilson] | MATLAB hits / runs | rate [95 % Wilson] | Fisher exact p |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        ml, mh = r["matlab_ci"]
        matlab = f"{r['matlab_hits']} / {r['matlab_runs']} | {r['matlab_hits'] / r['matlab_runs']:.2f} [{ml:.2f}, {mh:.2f}]"
        if r["runs"]:
            lo, hi = r["ci"]
            ours = f"{r['hits']} / {r['runs']} | {r['hits'] / r['runs']:.2f} [{lo:.2f}, {hi:.2f}]"
            p = f"{r['fisher_p']:.3g}"
        else:
            ours, p = "0 / 0 | -", "-"
        lines.append(f"| {r['pool']} | {ours} | {matlab} | {p} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.gp_bo_fidelity", description=__doc__.splitlines()[0])
    parser.add_argument("--staged-seeds", type=int, default=10, help="paper-staged seeds 0..k-1 (default 10)")
    parser.add_argument("--simultaneous-seeds", type=int, default=4, help="paper-simultaneous seeds 0..k-1 (default 4)")
    parser.add_argument("--options", default="{}", help="gp-bo options as JSON (default: the backend's defaults)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("runs/gp_bo_fidelity"))
    parser.add_argument("--report-only", action="store_true", help="tabulate the records in --out, run nothing")
    args = parser.parse_args(argv)
    if args.staged_seeds < 0 or args.simultaneous_seeds < 0 or args.workers < 1:
        parser.error("--staged-seeds and --simultaneous-seeds must be >= 0, --workers >= 1.")
    try:
        options = json.loads(args.options)
    except json.JSONDecodeError as exc:
        parser.error(f"--options must be a JSON object. Got {args.options!r} ({exc.msg}).")
    if not isinstance(options, dict):
        parser.error(f"--options must be a JSON object. Got {args.options!r}.")
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = [(STAGED, s) for s in range(args.staged_seeds)] + [(SIMULTANEOUS, s) for s in range(args.simultaneous_seeds)]
    todo = [(p, s) for p, s in jobs if not record_path(args.out, p, s).exists()]
    if todo and not args.report_only:
        print(f"running {len(todo)} plans ({len(jobs) - len(todo)} records reused) in {args.out}", flush=True)
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            futures = [pool.submit(run_one, p, s, options, str(record_path(args.out, p, s))) for p, s in todo]
            for f in futures:
                rec = f.result()
                hits = sum(s["reached"] for s in rec["stages"])
                print(f"  {rec['plan']} seed {rec['seed']}: {hits} of {len(rec['stages'])} thresholds, {rec['wall_s']:.0f} s")
    records = [
        json.loads(record_path(args.out, p, s).read_text()) for p, s in jobs if record_path(args.out, p, s).exists()
    ]
    print(format_table(hit_table(records)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
