"""The Lipschitz constants ``safe-bo`` assumes on the step stages: measured slopes of the envelope metrics.

One command makes the table shipped in ``tuners/data/lipschitz.json``::

    python -m benchmarks.studies.lipschitz_table

For every shipped vehicle and every step loop, the loop's step stage of the vehicle's staged plan
(the loops it inherits flown at the manual gains, :func:`tuners.problems.instances.stage_instance`)
is flown at ``--n-box`` (1,024) scrambled Sobol points of the vehicle's search box and ``--n-corner``
(2,048) more in its lower ``--corner`` (0.3) of every gain, where the small-gain faces are and the
envelope metrics are steepest. Each envelope metric is taken as ``safe-bo``'s model sees it (the
transform of :meth:`tuners.gp.columns.Column.to_model`, a crash at the cap of
:func:`tuners.gp.safe_set.metric_targets`), and its slope measured from every safe point to its
``--neighbours`` (8) nearest neighbours, in the L-infinity distance of the unit cube of the
vehicle's box: ``|t(x) - t(p)| / |x - p|_inf``. The table keeps, per vehicle, loop and metric, the
largest such slope (``max_slope``) and the constant ``safe-bo`` uses, ``margin x max_slope``
(``--margin`` 2: a slope measured between sample points is a lower bound of the true constant; the
margin covers the sample's spacing, docs/decisions/safe-bo.md). Units: transformed metric per
width of the vehicle's search box.

``--out PATH`` writes elsewhere (default: the shipped file); ``--vehicles`` and ``--loops``
restrict it. The command and the provenance (versions, CPU, BLAS) are recorded in the file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree
from scipy.stats import qmc

from benchmarks.studies.shipped_table import recorded_command, write_table
from tuners.constraints import told_constraints
from tuners.gp.columns import parse_columns
from tuners.gp.lipschitz import TABLE_PATH
from tuners.gp.safe_set import metric_targets
from tuners.loop import StageContext
from tuners.plans.catalogue import builder
from tuners.problems.instances import stage_instance
from tuners.provenance import run_provenance
from uuv_envs.gains import DOFS
from uuv_envs.vehicles import VEHICLE_NAMES

__all__ = ["measure_stage", "measure", "main"]


def measure_stage(vehicle: str, loop: str, *, n_box: int = 1024, n_corner: int = 2048, corner: float = 0.3,
                  neighbours: int = 8, seed: int = 0) -> dict[str, Any]:
    """The largest slope of each envelope metric of ``vehicle``'s ``loop`` step stage (module docstring).

    Returns
    -------
    dict
        ``box`` (the three [low, high] rows), ``n`` (points flown), ``safe_share`` and
        ``metrics``: metric -> ``{"bound", "max_slope", "p99_slope"}`` (transformed units per
        box width; the 99th percentile over safe points of each point's largest slope).
    """
    stage = stage_instance(builder("staged")(vehicle), loop)
    ctx = StageContext.build(stage)
    d = ctx.dim
    u = np.vstack([qmc.Sobol(d, scramble=True, seed=seed).random(n_box),
                   corner * qmc.Sobol(d, scramble=True, seed=seed + 1).random(n_corner)])
    batch = ctx.evaluate(ctx.space.to_physical(u))
    names, kinds, values = told_constraints(ctx.env.cost_function, batch)
    cols = parse_columns(names, kinds)
    envelope = [c for c in cols if c.kind == "envelope"]
    crash = [c.index for c in envelope if c.crash]
    crashed = np.any(~(values[:, crash] <= 0.0), axis=1) if crash else np.zeros(len(u), bool)
    safe = np.all(values[:, [c.index for c in envelope]] <= 0.0, axis=1)
    dist, nb = cKDTree(u).query(u, k=neighbours + 1, p=np.inf)
    dist, nb = dist[:, 1:], nb[:, 1:]
    metrics = {}
    for c in envelope:
        if c.crash:
            continue
        t = metric_targets([c], values, crashed)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(dist > 0, np.abs(t[nb] - t[:, None]) / dist, 0.0)
        per_point = s[safe].max(axis=1) if safe.any() else np.zeros(1)
        metrics[c.metric] = {"bound": c.bound, "max_slope": float(per_point.max()),
                             "p99_slope": float(np.percentile(per_point, 99))}
    lo, hi = np.asarray(ctx.space.low), np.asarray(ctx.space.high)
    return {"box": [[float(a), float(b)] for a, b in zip(lo, hi)], "n": int(len(u)),
            "safe_share": float(safe.mean()), "metrics": metrics}


def measure(vehicles: tuple[str, ...] = VEHICLE_NAMES, loops: tuple[str, ...] = DOFS, *, margin: float = 2.0,
            **kwargs: Any) -> dict[str, Any]:
    """:func:`measure_stage` of every vehicle and loop, with each metric's ``constant = margin x max_slope``."""
    table: dict[str, Any] = {}
    for v in vehicles:
        for loop in loops:
            m = measure_stage(v, loop, **kwargs)
            for rec in m["metrics"].values():
                rec["constant"] = margin * rec["max_slope"]
            table.setdefault(v, {})[loop] = m
            print(f"{v} {loop}: safe {m['safe_share']:.3f}; "
                  + "; ".join(f"{k} max {r['max_slope']:.3g} -> L {r['constant']:.3g}" for k, r in m["metrics"].items()),
                  file=sys.stderr, flush=True)
    return table


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.studies.lipschitz_table", description=__doc__.split("\n")[0])
    p.add_argument("--vehicles", default=",".join(VEHICLE_NAMES))
    p.add_argument("--loops", default=",".join(DOFS))
    p.add_argument("--n-box", type=int, default=1024)
    p.add_argument("--n-corner", type=int, default=2048)
    p.add_argument("--corner", type=float, default=0.3)
    p.add_argument("--neighbours", type=int, default=8)
    p.add_argument("--margin", type=float, default=2.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="default: the shipped tuners/data/lipschitz.json")
    a = p.parse_args(argv)
    vehicles = tuple(v for v in a.vehicles.split(",") if v)
    loops = tuple(v for v in a.loops.split(",") if v)
    for v in vehicles:
        if v not in VEHICLE_NAMES:
            p.error(f"--vehicles: {v!r} is not a shipped vehicle ({', '.join(VEHICLE_NAMES)})")
    for loop in loops:
        if loop not in DOFS:
            p.error(f"--loops: {loop!r} is not a loop ({', '.join(DOFS)})")
    if a.margin < 1.0:
        p.error(f"--margin must be at least 1 (a measured slope is a lower bound); got {a.margin}")
    table = measure(vehicles, loops, margin=a.margin, n_box=a.n_box, n_corner=a.n_corner, corner=a.corner,
                    neighbours=a.neighbours, seed=a.seed)
    data = {
        "description": "Lipschitz constants of the envelope metrics of the step stages (safe-bo's transform), "
                       "per vehicle and loop, per width of the vehicle's search box (L-infinity)",
        "command": recorded_command("benchmarks.studies.lipschitz_table", sys.argv[1:] if argv is None else argv),
        "settings": {"n_box": a.n_box, "n_corner": a.n_corner, "corner": a.corner, "neighbours": a.neighbours,
                     "margin": a.margin, "seed": a.seed},
        "provenance": run_provenance(),
        "vehicles": table,
    }
    out = Path(a.out) if a.out else TABLE_PATH
    write_table(out, data)
    print(out)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
