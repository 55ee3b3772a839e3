"""``uuv-bench --storage``: every run of a grid as Optuna studies, written once, resumable."""

from __future__ import annotations

import json

import pytest

optuna = pytest.importorskip("optuna")

ARGS = ["--optimizers", "random,cmaes", "--plans", "paper-staged,paper-simultaneous", "--seeds", "1",
        "--budget-scale", "0.02", "--workers", "1", "--no-progress"]


def _studies(url: str) -> dict[str, int]:
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return {s.study_name: s.n_trials for s in optuna.get_all_study_summaries(url)}


@pytest.mark.slow
def test_grid_studies_equal_the_records_and_resume_without_duplicates(tmp_path, capsys):
    from benchmarks.cli import main
    from tuners.results import PlanResult

    url = f"sqlite:///{tmp_path / 'grid.db'}"
    out = tmp_path / "out"
    assert main([*ARGS, "--out", str(out), "--storage", url]) == 0
    recs = [json.loads(p.read_text()) for p in (out / "records").glob("*.json")]
    assert len(recs) == 4
    expected = {}
    for rec in recs:
        res = PlanResult.from_dict(rec["result"])
        for st in res.stages:
            expected[f"{rec['key']}/{st.stage}"] = st.n_evaluations
            study = optuna.load_study(study_name=f"{rec['key']}/{st.stage}", storage=url)
            best = study.best_trial
            assert best.number == st.best_index  # the study's best is the stage's best evaluation
            assert best.user_attrs["cost"] == pytest.approx(st.best_cost, rel=1e-12)
    assert _studies(url) == expected
    assert "optuna-dashboard" in capsys.readouterr().out
    # a second call (every run finished) writes nothing twice; a lost study is written again
    optuna.delete_study(study_name=next(iter(expected)), storage=url)
    assert main([*ARGS, "--out", str(out), "--storage", url]) == 0
    assert _studies(url) == expected


def test_a_bad_storage_fails_before_any_run(tmp_path, capsys):
    from benchmarks.cli import main

    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main([*ARGS, "--out", str(out), "--storage", f"sqlite:///{tmp_path / 'missing' / 'grid.db'}"])
    assert exc.value.code == 2
    assert "--storage" in capsys.readouterr().err
    assert not list((out / "records").glob("*.json")) if (out / "records").exists() else True
