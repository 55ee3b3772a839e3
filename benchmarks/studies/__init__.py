"""One-off studies, each a script run as ``python -m benchmarks.studies.<name>``.

They sit beside the grid library (:mod:`benchmarks.cli` and the modules it uses) and use it, never
the other way round, except that ``uuv-bench robustness`` runs :mod:`benchmarks.studies.robustness`
and the report shows its table.

* :mod:`~benchmarks.studies.kernel_speed`: ms per episode of the compiled kernel, single and batched.
* :mod:`~benchmarks.studies.scenario_speed`: the batch speed-up over a scenario set.
* :mod:`~benchmarks.studies.gp_overhead`: the GP backends' own time per iteration.
* :mod:`~benchmarks.studies.plan_time`: end-to-end wall time of whole tuning plans.
* :mod:`~benchmarks.studies.stage_table`: optimisers on the attitude stages, per stage.
* :mod:`~benchmarks.studies.gp_bo_fidelity`: gp-bo's threshold hits beside the recorded MATLAB runs'.
* :mod:`~benchmarks.studies.fidelity_errors`: the simulator's errors against the recorded Simulink runs.
* :mod:`~benchmarks.studies.robustness`: nominal-tuned against robust-tuned gains on held-out scenarios.
* :mod:`~benchmarks.studies.square_landscape`: how rare completing gains are on the square.

The studies that keep per-run records (stage_table, robustness) write them through
:mod:`benchmarks.studies.records`.
"""
