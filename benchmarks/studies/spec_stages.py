"""Optimisers on the attitude stages with a specification: best feasible IAE and unsafe evaluations.

One command makes the table::

    python -m benchmarks.studies.spec_stages --optimizers bo,tpe,random --stages roll,pitch,yaw --seeds 10 --budget 200

Each cell is one :func:`tuners.run_stage` of a paper-staged attitude stage (the paper's box) with
the specification ``--constraints`` (default ``["overshoot <= 10"]``, in ``env_kwargs``) or, with
``--plan``, the stage of that plan with its own specification (any stage, the loops it inherits
at the vehicle's manual gains), no
threshold stop (``cost_threshold`` None) and ``--budget`` evaluations, for run seeds
``0 .. seeds-1`` (the stage seed derived from each), in a process pool of ``--workers`` (2)
processes with one thread each (:func:`tuners.runner.worker_init`). It prints, per stage x
optimiser:

* the median best feasible IAE (deg s) over the runs that found a feasible evaluation, with
  its min-max;
* the runs that found a feasible evaluation, of the seeds;
* the first feasible evaluation (1-based index), median over those runs;
* unsafe evaluations per run (outside the vehicle's envelope, ``StageResult.n_unsafe``):
  median and max;
* the share of all the cell's evaluations that were unsafe.

``--json PATH`` also writes the per-run records. The functions are importable:
:func:`run_cell` runs one stage x optimiser x seed and returns its record, :func:`summarise`
reduces records to rows, :func:`format_table` prints them.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import warnings
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

__all__ = ["DEFAULT_CONSTRAINTS", "spec_stage", "run_cell", "run_grid", "summarise", "format_table", "main"]

#: The specification of the attitude stages in this study.
DEFAULT_CONSTRAINTS = ("overshoot <= 10",)


def spec_stage(stage: str, constraints: Sequence[str] = DEFAULT_CONSTRAINTS, budget: int = 200, plan: str | None = None):
    """The paper-staged stage ``stage`` with the specification ``constraints``, no threshold, ``budget`` evaluations.

    With ``plan`` (a plan name), the stage is that plan's, with its own specification (``constraints``
    unused) and the loops it inherits at the vehicle's manual gains
    (:func:`tuners.problems.instances.stage_instance`).
    """
    from tuners.plans.catalogue import get_plan, staged_plan

    if plan is not None:
        from tuners.problems.instances import stage_instance

        st = stage_instance(get_plan(plan), stage)
        return dataclasses.replace(st, cost_threshold=None, max_evaluations=int(budget))
    st = {s.name: s for s in staged_plan().stages}[stage]
    kwargs = {**st.env_kwargs, "constraints": list(constraints)}
    return dataclasses.replace(st, env_kwargs=kwargs, cost_threshold=None, max_evaluations=int(budget))


def run_cell(
    stage: str,
    optimizer: str,
    seed: int,
    *,
    budget: int = 200,
    constraints: Sequence[str] = DEFAULT_CONSTRAINTS,
    options: dict[str, Any] | None = None,
    plan: str | None = None,
) -> dict[str, Any]:
    """Run one stage x optimiser x seed; return its record (JSON-able). ``plan``: as :func:`spec_stage`.

    Returns
    -------
    dict
        ``stage, optimizer, seed, budget, evaluations, n_feasible, first_feasible`` (1-based,
        None if none), ``best_feasible`` (IAE, deg s; None if none), ``best_gains``,
        ``best_overshoot`` (%), ``n_unsafe``, ``opt_time_s``, ``wall_time_s``.
    """
    from tuners.loop import run_stage

    st = spec_stage(stage, constraints, budget, plan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = run_stage(st, optimizer, seed=int(seed), options=options)
    evals = r.evaluations
    feas = [e for e in evals if e.feasible]
    best = min(feas, key=lambda e: e.log_cost) if feas else None
    first = next((i + 1 for i, e in enumerate(evals) if e.feasible), None)
    over = best.constraints.get("overshoot<=10") if best is not None and best.constraints else None
    return {
        "stage": stage,
        "optimizer": optimizer,
        "seed": int(seed),
        "budget": int(budget),
        "evaluations": len(evals),
        "n_feasible": len(feas),
        "first_feasible": first,
        "best_feasible": None if best is None else float(best.cost),
        "best_gains": None if best is None else [float(g) for g in best.gains],
        "best_overshoot": None if over is None else float(over) + 10.0,
        "n_unsafe": int(r.n_unsafe),
        "opt_time_s": float(r.opt_time_s),
        "wall_time_s": float(r.wall_time_s),
    }


def _worker_init() -> None:
    from tuners.runner import worker_init

    warnings.simplefilter("ignore")
    worker_init()


def _cell(args: tuple) -> dict[str, Any]:
    stage, optimizer, seed, budget, constraints, options, plan = args
    return run_cell(stage, optimizer, seed, budget=budget, constraints=constraints, options=options, plan=plan)


def run_grid(
    stages: Sequence[str],
    optimizers: Sequence[str],
    seeds: Sequence[int],
    *,
    budget: int = 200,
    constraints: Sequence[str] = DEFAULT_CONSTRAINTS,
    workers: int = 2,
    options: dict[str, dict[str, Any]] | None = None,
    plan: str | None = None,
) -> list[dict[str, Any]]:
    """Every stage x optimiser x seed by :func:`run_cell`, in a pool of ``workers`` one-thread processes.

    ``options`` maps an optimiser name to its backend options; ``plan`` is :func:`spec_stage`'s.
    """
    jobs = [
        (st, opt, int(s), budget, tuple(constraints), (options or {}).get(opt), plan)
        for st in stages
        for opt in optimizers
        for s in seeds
    ]
    if workers <= 1:
        _worker_init()
        return [_cell(j) for j in jobs]
    with ProcessPoolExecutor(max_workers=workers, initializer=_worker_init) as pool:
        return list(pool.map(_cell, jobs))


def summarise(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (stage, optimizer), in the records' order, with the figures the module docstring lists."""
    keys = list(dict.fromkeys((r["stage"], r["optimizer"]) for r in records))
    rows = []
    for st, opt in keys:
        rs = [r for r in records if r["stage"] == st and r["optimizer"] == opt]
        best = [r["best_feasible"] for r in rs if r["best_feasible"] is not None]
        first = [r["first_feasible"] for r in rs if r["first_feasible"] is not None]
        unsafe = [r["n_unsafe"] for r in rs]
        n_eval = sum(r["evaluations"] for r in rs)
        rows.append(
            {
                "stage": st,
                "optimizer": opt,
                "runs": len(rs),
                "found": len(best),
                "median_best": float(np.median(best)) if best else None,
                "min_best": min(best) if best else None,
                "max_best": max(best) if best else None,
                "median_first": float(np.median(first)) if first else None,
                "median_unsafe": float(np.median(unsafe)),
                "max_unsafe": max(unsafe),
                "unsafe_share": sum(unsafe) / max(n_eval, 1),
                "opt_ms_per_eval": 1e3 * sum(r["opt_time_s"] for r in rs) / max(n_eval, 1),
            }
        )
    return rows


def _f(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a Markdown table."""
    lines = [
        "| stage | optimizer | median best feasible IAE [min-max] | runs feasible | first feasible (median) "
        "| unsafe / run (median, max) | unsafe share | opt ms / eval |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['stage']} | {r['optimizer']} | {_f(r['median_best'], '.3f')} "
            f"[{_f(r['min_best'], '.3f')}-{_f(r['max_best'], '.3f')}] | {r['found']}/{r['runs']} "
            f"| {_f(r['median_first'], '.0f')} | {r['median_unsafe']:.0f}, {r['max_unsafe']} "
            f"| {100 * r['unsafe_share']:.1f} % | {r['opt_ms_per_eval']:.1f} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: run the grid, print the table (and write the records with ``--json``)."""
    p = argparse.ArgumentParser(prog="python -m benchmarks.studies.spec_stages", description=__doc__.splitlines()[0])
    p.add_argument("--optimizers", default="bo,tpe,random", help="comma-separated backend names")
    p.add_argument("--stages", default="roll,pitch,yaw", help="comma-separated attitude stages of paper-staged")
    p.add_argument("--seeds", type=int, default=10, help="run seeds 0 .. seeds-1")
    p.add_argument("--first-seed", type=int, default=0)
    p.add_argument("--budget", type=int, default=200)
    p.add_argument("--constraints", default=";".join(DEFAULT_CONSTRAINTS), help="';'-separated constraints")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--options", default="{}", help='JSON: optimiser -> options, e.g. {"bo": {"safe_start": false}}')
    p.add_argument("--plan", default=None,
                   help="take the stages from this plan, with its specification (--constraints unused) and the "
                        "inherited loops at the manual gains")
    p.add_argument("--json", default=None, help="write the per-run records here")
    a = p.parse_args(argv)
    records = run_grid(
        [s for s in a.stages.split(",") if s],
        [o for o in a.optimizers.split(",") if o],
        range(a.first_seed, a.first_seed + a.seeds),
        budget=a.budget,
        constraints=[c for c in a.constraints.split(";") if c.strip()],
        workers=a.workers,
        options=json.loads(a.options),
        plan=a.plan,
    )
    if a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump(records, f, indent=1)
    print(format_table(summarise(records)))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
