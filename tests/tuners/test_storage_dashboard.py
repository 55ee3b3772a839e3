"""optuna-dashboard reads the studies of ``--storage``: history, a shared search space, parameter importances.

Through the dashboard's own WSGI application (``optuna_dashboard.wsgi``), the API its pages call, so
that what ``optuna-dashboard sqlite:///tune.db`` would show is checked without a browser.
"""

from __future__ import annotations

import json
from wsgiref.util import setup_testing_defaults

import pytest

dashboard = pytest.importorskip("optuna_dashboard")


def _get(app, path: str) -> dict:
    env: dict = {}
    setup_testing_defaults(env)
    env["PATH_INFO"], env["REQUEST_METHOD"] = path, "GET"
    status: list[str] = []
    body = b"".join(app(env, lambda s, h, exc_info=None: status.append(s)))
    assert status == ["200 OK"], (path, status, body[:300])
    return json.loads(body)


def test_dashboard_shows_every_stage_with_its_trials_and_importances(tmp_path):
    from tuners import run_plan
    from tuners.plans import get_plan
    from tuners.storage import write_run

    plan = get_plan("paper-staged").with_budget_scale(0.04)
    result = run_plan(plan, "random", seed=0, closing_cap_s=None)
    url = f"sqlite:///{tmp_path / 'tune.db'}"
    write_run(url, "paper-staged_random_seed0", result, plan=plan)
    app = dashboard.wsgi(url)
    summaries = _get(app, "/api/studies")["study_summaries"]
    assert sorted(s["study_name"] for s in summaries) == sorted(f"paper-staged_random_seed0/{s.stage}"
                                                                for s in result.stages)
    by_name = {s["study_name"]: s["study_id"] for s in summaries}
    for st in result.stages:
        detail = _get(app, f"/api/studies/{by_name[f'paper-staged_random_seed0/{st.stage}']}")
        assert len(detail["trials"]) == st.n_evaluations  # the history
        space = {p["name"] for p in detail["intersection_search_space"]}
        assert space == {f"{t}_{st.stage}" for t in ("kp", "ki", "kd")}  # parallel coordinates over the gains
        (importances,) = _get(app, f"/api/studies/{by_name[f'paper-staged_random_seed0/{st.stage}']}"
                                   "/param_importances")["param_importances"]
        assert {i["name"] for i in importances} == space
