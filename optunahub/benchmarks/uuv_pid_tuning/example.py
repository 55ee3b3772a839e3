"""Run TPE on the roll stage and on the 18-D progress square through OptunaHub (from the repository root)."""

import optuna

import optunahub

uuv = optunahub.load_local_module("benchmarks/uuv_pid_tuning", registry_root="optunahub")

for instance_id, n_trials in (("vita1/paper-staged/roll", 50), ("vita1/paper-simultaneous-progress/square", 100)):
    problem = uuv.Problem(instance_id)
    study = optuna.create_study(directions=problem.directions, sampler=optuna.samplers.TPESampler(seed=0))
    study.optimize(problem, n_trials=n_trials)
    print(instance_id, "best log cost", round(study.best_value, 4), "target", problem.target)
