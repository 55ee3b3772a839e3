"""How much of each stage's box meets its specification and stays inside the safety envelope.

Run ``python -m benchmarks.studies.feasible_share --plan paper-staged-spec`` (any plan name or
``.toml`` path). Each stage's box is sampled by a scrambled Sobol sequence (``--n`` points,
default 1,024, ``--seed`` 0) and every point is flown once by the stage's own environment (its
``env_kwargs``: vehicle, specification, objective), in one batched kernel call. The loops a
stage inherits fly the vehicle's manual gains, the context the position stages have before any
tuning (the staged plan hands them tuned attitude gains instead). Prints, per stage:

* the share of the box inside the vehicle's safety envelope (``safe``), that meets the
  specification (``feasible``), and both, with their counts;
* the best cost over the sample, and the best feasible cost;
* and, for the square, the share that completes the path.

A specification that leaves a feasible share of 0 or 1 is no specification: the first cannot be
met, the second constrains nothing (docs/constraints.md section 5). With ``--markdown`` the table
is printed as Markdown (what docs/constraints.md quotes).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from tuners.loop import StageContext
from tuners.plans.catalogue import get_plan
from tuners.plans.model import Plan, Stage
from tuners.problems.instances import stage_instance

__all__ = ["StageShare", "stage_share", "plan_shares", "main"]


@dataclass(frozen=True)
class StageShare:
    """The Sobol sample of one stage's box, counted.

    Attributes
    ----------
    stage : str
    n : int
        Points flown.
    n_safe, n_feasible, n_both, n_completed : int
        Points inside the envelope, meeting the specification, both, completing the task.
    best_cost, best_feasible_cost : float
        Least cost over the sample, and over its feasible points (inf if none).
    specification : tuple of str
    """

    stage: str
    n: int
    n_safe: int
    n_feasible: int
    n_both: int
    n_completed: int
    best_cost: float
    best_feasible_cost: float
    specification: tuple[str, ...]


def stage_share(stage: Stage, n: int = 1024, seed: int = 0, inherited: dict[str, np.ndarray] | None = None) -> StageShare:
    """Fly ``n`` Sobol points of ``stage``'s box through its environment and count them (module docstring).

    ``inherited`` maps a loop the stage inherits to the gains it flies (none by default).
    """
    ctx = StageContext.build(stage, inherited)
    u = qmc.Sobol(ctx.dim, scramble=True, seed=seed).random(n)
    b = ctx.evaluate(ctx.space.to_physical(u))
    safe = b.envelope.feasible if b.envelope is not None else np.ones(n, bool)
    feas = b.constraints.feasible if b.constraints is not None else np.ones(n, bool)
    cost = np.asarray(b.task_cost, dtype=float)
    return StageShare(
        stage=stage.name,
        n=n,
        n_safe=int(safe.sum()),
        n_feasible=int(feas.sum()),
        n_both=int((safe & feas).sum()),
        n_completed=int(np.asarray(b.completed).sum()),
        best_cost=float(cost.min()),
        best_feasible_cost=float(cost[feas].min()) if feas.any() else math.inf,
        specification=stage.specification.texts,
    )


def plan_shares(plan: Plan, n: int = 1024, seed: int = 0, names: list[str] | None = None) -> list[StageShare]:
    """:func:`stage_share` of every stage of ``plan`` (of ``names`` only, if given), the loops a stage
    inherits at the vehicle's manual gains."""
    return [stage_share(stage_instance(plan, st.name), n, seed) for st in plan.stages if names is None or st.name in names]


def _pct(k: int, n: int) -> str:
    return f"{100.0 * k / n:.1f} % ({k})"


def _rows(shares: list[StageShare]) -> list[list[str]]:
    return [
        [
            s.stage,
            "; ".join(s.specification) or "none",
            _pct(s.n_safe, s.n),
            _pct(s.n_feasible, s.n),
            _pct(s.n_both, s.n),
            f"{s.best_cost:.4g}",
            f"{s.best_feasible_cost:.4g}",
        ]
        for s in shares
    ]


HEADER = ["stage", "specification", "safe", "feasible", "safe and feasible", "best cost", "best feasible cost"]


def main(argv: list[str] | None = None) -> int:
    """Print the table of the module docstring for ``--plan``."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.studies.feasible_share", description=__doc__.splitlines()[0])
    ap.add_argument("--plan", default="paper-staged", help="a plan name or a .toml path (default paper-staged)")
    ap.add_argument("--n", type=int, default=1024, help="Sobol points per stage (default 1024, a power of 2)")
    ap.add_argument("--seed", type=int, default=0, help="the Sobol scrambling seed (default 0)")
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table")
    ap.add_argument("--stages", default=None, help="comma-separated stage names (default: every stage)")
    args = ap.parse_args(argv)
    if args.n < 2 or args.n & (args.n - 1):
        ap.error(f"--n must be a power of 2 >= 2 (a balanced Sobol sample). Got {args.n} instead.")
    plan = get_plan(args.plan)
    names = None if args.stages is None else args.stages.split(",")
    unknown = sorted(set(names or ()) - {st.name for st in plan.stages})
    if unknown:
        ap.error(f"--stages must name stages of {plan.name} ({', '.join(st.name for st in plan.stages)}). Got {unknown} instead.")
    rows = _rows([s for s in plan_shares(plan, args.n, args.seed, names)])
    print(f"{plan.name}: {args.n} Sobol points per stage (seed {args.seed})")
    if args.markdown:
        print("| " + " | ".join(HEADER) + " |")
        print("|" + "---|" * len(HEADER))
        for r in rows:
            print("| " + " | ".join(r) + " |")
    else:
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(HEADER)]
        for r in [HEADER, *rows]:
            print("  ".join(c.ljust(w) for c, w in zip(r, widths)))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
