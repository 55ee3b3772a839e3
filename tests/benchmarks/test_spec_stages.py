"""``benchmarks.studies.spec_stages``: a plan's stage with its own specification (``--plan``), and safe-bo on a position stage.

The position stage is where one Lipschitz constant for every box stopped ``safe-bo``: from the
manual x gains (never settled within the 8 s the specification asks) a step of margin / 250 box
widths never reached a feasible gain in 100 evaluations (docs/decisions/safe-bo.md). With the
constants measured on the x box (``tuners/data/lipschitz.json``) it reached one in every seed
measured (first feasible evaluation 13-44, seeds 200-205, 100 evaluations), none unsafe. Bar: a
feasible evaluation within 80 in each of seeds 0 and 1, and no unsafe one (the x box is all
inside the envelope: a Sobol sample of 3,072 points found no unsafe gain).
"""

from __future__ import annotations

import pytest

from benchmarks.studies import spec_stages


def test_a_plan_stage_keeps_its_specification_and_inherits_manual_gains():
    st = spec_stages.spec_stage("x", budget=30, plan="paper-staged-spec")
    assert st.cost_threshold is None and st.max_evaluations == 30
    assert st.inherit == ()
    assert "overshoot <= 10" in st.specification.texts and len(st.specification.texts) >= 2


def test_without_a_plan_the_constraints_are_the_given_ones():
    st = spec_stages.spec_stage("roll", ["overshoot <= 20"], budget=10)
    assert st.specification.texts == ("overshoot <= 20",) and st.max_evaluations == 10


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_safe_bo_reaches_the_x_stages_feasible_set_without_an_unsafe_evaluation(seed):
    rec = spec_stages.run_cell("x", "safe-bo", seed, budget=80, plan="paper-staged-spec")
    assert rec["n_unsafe"] == 0
    assert rec["first_feasible"] is not None and rec["first_feasible"] <= 80
