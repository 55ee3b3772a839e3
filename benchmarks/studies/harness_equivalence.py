"""Does an Optuna sampler on the OptunaHub problem see what it sees through ``uuv-tune``, evaluation for evaluation?

Run ``python -m benchmarks.studies.harness_equivalence`` (``--samplers``, ``--instances``,
``--seeds``, ``--trials``). For each instance, sampler and seed it runs the sampler twice:

* through the tuning loop, as ``uuv-tune`` does (:func:`tuners.loop.run_stage` with
  ``optuna:<Sampler>`` on the instance's stage, its stop threshold removed so both runs have the
  same number of trials);
* through the repository's OptunaHub package (``optunahub.load_local_module``), with the
  sampler seeded as the loop seeds it (:func:`tuners.loop.stage_seed`) and
  ``study.optimize(problem, n_trials=...)``.

It prints, per run, how many leading evaluations ask the same gains (equal to 1e-9 of the box),
how many also have the same value (to a relative 1e-9), the largest relative difference of
gains over those, and the best value of each run.
The two runs differ in one thing: the loop hands the sampler the unit cube (each gain a
``FloatDistribution(0, 1)`` scaled to its box), the problem hands it the box in physical units
(``FloatDistribution(low, high)``), so a sampler's arithmetic on the parameters is carried out in
other units: the gains of a trial can differ in their last bits, which a flight that diverges
can amplify into another value. ``--unit-cube`` removes that difference (a third run, an Optuna
objective over the unit cube mapped onto the box by the loop's own ``SearchSpace``) and counts
the leading trials whose values equal the loop's bit for bit (docs/problems.md section 3).
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from tuners.loop import run_stage, stage_seed
from tuners.problems import get

__all__ = ["Comparison", "compare", "main"]

#: The OptunaHub registry of the repository (its ``benchmarks/uuv_pid_tuning`` package).
REGISTRY = Path(__file__).resolve().parents[2] / "optunahub"


@dataclass(frozen=True)
class Comparison:
    """One sampler, instance and seed, run both ways."""

    instance: str
    sampler: str
    seed: int
    trials: int
    agree_gains: int
    agree: int
    max_gain_rel_diff: float
    best_loop: float
    best_hub: float
    seconds: float
    #: leading trials equal bit for bit to the loop's when the sampler is given the unit cube instead (None: not run)
    agree_unit: int | None = None


def _hub_module():
    import optunahub

    return optunahub.load_local_module("benchmarks/uuv_pid_tuning", registry_root=str(REGISTRY))


def _unit_cube_run(instance_id: str, sampler: str, seed: int, trials: int) -> np.ndarray:
    """The values of a study whose parameters are the unit cube, mapped onto the box as the loop maps them."""
    import optuna

    from tuners.loop import StageContext

    inst = get(instance_id)
    space = StageContext.build(inst.stage).space
    fn = inst.function()

    def objective(trial):
        u = np.array([[trial.suggest_float(n, 0.0, 1.0) for n in inst.names]])
        return fn(space.to_physical(u)[0])

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        smp = getattr(optuna.samplers, sampler)(seed=stage_seed(seed, inst.stage.name))
    study = optuna.create_study(sampler=smp)
    study.optimize(objective, n_trials=trials)
    return np.array([t.value for t in study.trials])


def _leading(same: np.ndarray) -> int:
    return int(np.argmin(same)) if not same.all() else len(same)


def compare(instance_id: str, sampler: str, seed: int, trials: int, unit_cube: bool = False) -> Comparison:
    """Run ``optuna:<sampler>`` on ``instance_id`` both ways, ``trials`` evaluations each (and on the unit cube)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    t0 = time.perf_counter()
    inst = get(instance_id)
    stage = replace(inst.stage, cost_threshold=None, max_evaluations=trials)
    res = run_stage(stage, f"optuna:{sampler}", seed=seed)
    loop_x = np.array([e.gains for e in res.evaluations])
    loop_y = np.array([e.log_cost if e.objective_log_cost is None else e.objective_log_cost for e in res.evaluations])

    problem = _hub_module().Problem(instance_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the samplers' experimental warnings
        smp = getattr(optuna.samplers, sampler)(seed=stage_seed(seed, stage.name))
    study = optuna.create_study(directions=problem.directions, sampler=smp)
    study.optimize(problem, n_trials=trials)
    hub_x = np.array([[t.params[n] for n in inst.names] for t in study.trials])
    hub_y = np.array([t.value for t in study.trials])

    rel = np.abs(loop_x - hub_x) / np.maximum(1e-300, np.abs(inst.bounds[:, 1] - inst.bounds[:, 0]))
    same_x = np.all(rel <= 1e-9, axis=1)
    same = same_x & (np.abs(loop_y - hub_y) <= 1e-9 * np.maximum(1.0, np.abs(loop_y)))
    agree, agree_x = _leading(same), _leading(same_x)
    agree_unit = _leading(_unit_cube_run(instance_id, sampler, seed, trials) == loop_y) if unit_cube else None
    return Comparison(
        instance=instance_id, sampler=sampler, seed=seed, trials=trials, agree_gains=agree_x, agree=agree,
        max_gain_rel_diff=float(rel[:agree].max()) if agree else math.nan,
        best_loop=float(loop_y.min()), best_hub=float(hub_y.min()), seconds=time.perf_counter() - t0, agree_unit=agree_unit,
    )


def main(argv: list[str] | None = None) -> None:
    """The command line: the comparisons as a Markdown table."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.studies.harness_equivalence", description=__doc__.split("\n")[0])
    ap.add_argument("--samplers", default="TPESampler,GPSampler,CmaEsSampler")
    ap.add_argument("--instances", default="vita1/paper-staged/roll,vita1/paper-simultaneous-progress/square")
    ap.add_argument("--seeds", type=int, default=2, help="seeds 0..n-1 (default 2)")
    ap.add_argument("--trials", default="200,200", help="trials per instance, in the order of --instances")
    ap.add_argument("--gp-trials", type=int, default=100, help="GPSampler's trials on an 18-D instance (default 100)")
    ap.add_argument("--unit-cube", action="store_true",
                    help="also run each sampler on the unit cube mapped as the loop maps it (the only difference removed)")
    args = ap.parse_args(argv)
    instances = args.instances.split(",")
    trials = [int(t) for t in args.trials.split(",")]
    if len(trials) != len(instances):
        raise SystemExit(f"--trials needs one count per instance ({len(instances)}). Got {args.trials!r} instead.")
    print("| instance | sampler | seed | trials | leading gains equal | leading evaluations equal "
          "| max gain rel. diff over them | best (uuv-tune) | best (OptunaHub) | unit cube: values equal | s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for iid, n in zip(instances, trials):
        for sampler in args.samplers.split(","):
            m = args.gp_trials if sampler == "GPSampler" and get(iid).dimension > 3 else n
            for seed in range(args.seeds):
                c = compare(iid, sampler, seed, m, args.unit_cube)
                print(f"| {c.instance} | {c.sampler} | {c.seed} | {c.trials} | {c.agree_gains} | {c.agree} "
                      f"| {c.max_gain_rel_diff:.2g} "
                      f"| {c.best_loop:.6f} | {c.best_hub:.6f} | {'-' if c.agree_unit is None else c.agree_unit} "
                      f"| {c.seconds:.0f} |", flush=True)


if __name__ == "__main__":
    main()
