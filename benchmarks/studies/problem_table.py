"""The instance table: milliseconds per evaluation and the best known value of every tuning problem.

Run ``python -m benchmarks.studies.problem_table`` (``--instances`` a shell pattern over the ids,
``--optimizers``, ``--seeds``, ``--budget-scale``, ``--robust-square-budget``). For each instance
of :data:`tuners.problems.INSTANCES`:

* ``ms_per_evaluation``: the median wall time of ``--timing`` single evaluations of the box's
  centre through :class:`tuners.problems.Function` (after one to compile), on this machine;
* ``best_known``: the lowest objective of a feasible evaluation over the vehicle's manual gains
  (when they lie in the box), on a robust instance the best gains of its nominal twin, and runs
  of each optimiser and seed through the tuning loop
  (:func:`tuners.loop.run_stage`, the instance's stage with no stop threshold, at its budget
  times ``--budget-scale``; a robust square at ``--robust-square-budget``, since each of its
  evaluations flies 16 scenarios of the 18-D square; 0 runs none).

``--cross`` then flies, on each instance, the best known gains of every other instance of the same
vehicle and stage (another cost, the specification or the robust set: gains found for one are a
candidate for the others) and keeps the better.

The table is merged into ``--out`` (default ``tuners/data/problems.json``, which
:attr:`tuners.problems.Instance.best_known` reads): a best value is replaced only by a lower one,
and each entry keeps what found it and the command. With ``--markdown`` the table of
docs/problems.md section 2 is printed.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.studies.shipped_table import recorded_command, write_table
from tuners.loop import run_stage
from tuners.plans.catalogue import ROBUST_SUFFIX
from tuners.problems import INSTANCES, get, instance_ids
from tuners.problems.instances import TABLE_FILE
from tuners.provenance import run_provenance

__all__ = ["time_instance", "best_of_runs", "main", "markdown"]

DEFAULT_OUT = Path(__file__).resolve().parents[2] / "tuners" / "data" / TABLE_FILE


def time_instance(instance_id: str, n: int = 20) -> float:
    """Median wall time of ``n`` single evaluations of the box centre, ms (one more first, to compile)."""
    inst = get(instance_id)
    fn = inst.function()
    x = inst.bounds.mean(axis=1)
    fn.evaluate_batch(x)
    times = []
    for _ in range(n):
        t = time.perf_counter()
        fn.evaluate_batch(x)
        times.append(time.perf_counter() - t)
    fn.close()
    return 1e3 * float(np.median(times))


@dataclass(frozen=True)
class Source:
    """Gains found elsewhere (another instance's best known), a candidate for this instance."""

    gains: tuple[float, ...]
    found_by: str
    found_on: str
    budget: int


def _entry(value: float, gains: tuple[float, ...], found_by: str, found_on: str, budget: int) -> dict[str, Any]:
    return {"value": float(value), "gains": [float(g) for g in gains], "found_by": found_by, "found_on": found_on,
            "budget": int(budget)}


def _candidates(
    instance_id: str, optimizers: list[str], seeds: int, budget: int, others: list[Source] | None = None
) -> list[dict[str, Any]]:
    """The best feasible evaluation of each source, as table entries: the manual gains, ``others`` (each
    flown once) and a run of each optimiser and seed (none if ``budget`` is 0)."""
    inst = get(instance_id)
    box = inst.bounds
    manual = inst.stage.vehicle.manual()[inst.stage.slots]
    fixed = [Source(tuple(map(float, manual)), "manual", instance_id, 1), *(others or [])]
    out = []
    for src in fixed:
        g = np.asarray(src.gains, dtype=float)
        if g.shape == (inst.dimension,) and np.all((g >= box[:, 0]) & (g <= box[:, 1])):
            e = inst.function().evaluate(g)
            if e.feasible:
                out.append(_entry(e.value, src.gains, src.found_by, src.found_on, src.budget))
    if budget == 0:
        return out
    stage = replace(inst.stage, cost_threshold=None, max_evaluations=budget)
    for opt in optimizers:
        for seed in range(seeds):
            res = run_stage(stage, opt, seed=seed)
            feasible = [e for e in res.evaluations if e.constraints is None or all(v <= 0.0 for v in e.constraints.values())]
            if feasible:
                e = min(feasible, key=lambda e: e.log_cost if e.objective_log_cost is None else e.objective_log_cost)
                v = e.log_cost if e.objective_log_cost is None else e.objective_log_cost
                out.append(_entry(v, e.gains, f"{opt} seed {seed}", instance_id, budget))
    return out


def best_of_runs(
    instance_id: str, optimizers: list[str], seeds: int, budget: int, others: list[Source] | None = None
) -> dict[str, Any] | None:
    """The best known entry (``value``, ``gains``, ``found_by``, ``found_on``, ``budget``) of the candidates."""
    cands = _candidates(instance_id, optimizers, seeds, budget, others)
    return min(cands, key=lambda c: c["value"]) if cands else None


def _source(iid: str, entry: dict[str, Any]) -> Source:
    return Source(tuple(entry["gains"]), entry["found_by"], entry.get("found_on", iid), entry["budget"])


def _merge(row: dict[str, Any], new: dict[str, Any] | None, command: str) -> bool:
    """Put ``new`` in ``row`` if it is lower than what is there; True if it was."""
    old = row.get("best_known")
    if new is None or (old is not None and new["value"] >= old["value"]):
        return False
    row["best_known"] = {**new, "command": command}
    return True


def _cross(table: dict[str, Any], ids: tuple[str, ...], command: str) -> None:
    """On each of ``ids``, the best known gains of the other instances of its vehicle and stage, flown once each."""
    for iid in ids:
        inst = get(iid)
        others = [
            _source(other, row["best_known"]) for other, row in table.items()
            if other != iid and row.get("best_known") is not None
            and other.split("/")[0] == inst.vehicle and other.split("/")[2] == inst.stage.name
        ]
        row = table.setdefault(iid, {})
        old = (row.get("best_known") or {}).get("value")
        new = best_of_runs(iid, [], 0, 0, others)
        if _merge(row, new, command):
            print(f"{iid}: {old} -> {new['value']:.4f} ({new['found_by']} on {new['found_on']})", flush=True)


def markdown(table: dict[str, Any]) -> str:
    """docs/problems.md's table: id, dimension, target, best known, found by, ms per evaluation."""
    lines = [
        "| id | d | objective | constraints | target | best known | found by | ms / eval |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for iid in INSTANCES:
        inst = get(iid)
        row = table.get(iid, {})
        best = row.get("best_known")
        target = "-" if inst.target is None else f"{inst.target:.4f}"
        ms = row.get("ms_per_evaluation")
        value = "-" if best is None else f"{best['value']:.4f}"
        on = "" if best is None or best.get("found_on", iid) == iid else f" on `{best['found_on']}`"
        by = "-" if best is None else f"{best['found_by']}{on}, {best['budget']} evals"
        kind = inst.objective.split(" (")[0] + (" (CVaR)" if inst.robust else "")
        lines.append(
            f"| `{iid}` | {inst.dimension} | {kind} | {len(inst.constraints) or '-'} | {target} | {value} | {by} "
            f"| {'-' if ms is None else f'{ms:.1f}'} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """The command line."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.studies.problem_table", description=__doc__.split("\n")[0])
    ap.add_argument("--instances", default=None, help="shell pattern over the ids (default: all)")
    ap.add_argument("--optimizers", default="cmaes,tpe")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--budget-scale", type=float, default=1.0)
    ap.add_argument("--robust-square-budget", type=int, default=200,
                    help="evaluations of each run on a robust square (0: no runs, its nominal twin's best gains flown)")
    ap.add_argument("--skip-done", action="store_true", help="leave out the instances that have a best known value in --out")
    ap.add_argument("--cross", action="store_true",
                    help="fly, on each instance, the best known gains of every other instance of its vehicle and stage "
                         "(no runs, no timing)")
    ap.add_argument("--timing", type=int, default=20, help="evaluations timed per instance (default 20)")
    ap.add_argument("--no-best", action="store_true", help="time only")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--markdown", action="store_true", help="print the table from --out and stop")
    args = ap.parse_args(argv)
    data = json.loads(args.out.read_text(encoding="utf-8")) if args.out.is_file() else {}
    table = data.setdefault("instances", {})
    if args.markdown:
        print(markdown(table))
        return
    command = recorded_command("benchmarks.studies.problem_table", sys.argv[1:] if argv is None else argv)
    data["timing_provenance"] = run_provenance()
    optimizers = [o for o in args.optimizers.split(",") if o]
    if args.cross:
        _cross(table, instance_ids(args.instances), command)
        write_table(args.out, data)
        return
    for iid in instance_ids(args.instances):
        inst = get(iid)
        if args.skip_done and table.get(iid, {}).get("best_known") is not None:
            continue
        row = table.setdefault(iid, {})
        row["ms_per_evaluation"] = round(time_instance(iid, args.timing), 3)
        if not args.no_best:
            square_robust = inst.robust and inst.dimension == 18
            budget = args.robust_square_budget if square_robust else max(1, round(inst.budget * args.budget_scale))
            twin_id = iid.replace(ROBUST_SUFFIX + "/", "/")
            twin = table.get(twin_id, {}).get("best_known") if inst.robust else None
            others = [] if twin is None else [_source(twin_id, twin)]
            _merge(row, best_of_runs(iid, optimizers, args.seeds, budget, others), command)
        write_table(args.out, data)
        best = row.get("best_known")
        print(f"{iid}: {row['ms_per_evaluation']:.2f} ms, best {math.nan if best is None else best['value']:.4f}", flush=True)


if __name__ == "__main__":
    main()
