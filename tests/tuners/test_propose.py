"""tuners.plans.propose: block structure from a synthetic interaction matrix, inheritance, TOML round trip."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tuners.cli.analyze import propose_main
from tuners.plans import load_plan
from tuners.plans.propose import propose_blocks, propose_plan
from tuners.plans.toml import plan_to_toml, write_plan

X, Y, Z, ROLL, PITCH, YAW = range(6)


def _paper_like() -> np.ndarray:
    """Positions disturb attitude strongly (one way), roll and pitch coupled both ways."""
    m = np.eye(6)
    m[X, PITCH] = 2.0  # a surge step pitches the vehicle
    m[Y, ROLL] = 1.5
    m[ROLL, PITCH] = m[PITCH, ROLL] = 0.5  # mutual: one block
    m[PITCH, X] = 0.001
    return m


def test_recovers_a_known_block_structure():
    blocks, inherits = propose_blocks(_paper_like(), threshold=0.1)
    assert set(blocks) == {("roll", "pitch"), ("x",), ("y",), ("z",), ("yaw",)}
    # the disturbed (inner) block comes first and the loops that disturb it inherit it
    assert blocks.index(("roll", "pitch")) < blocks.index(("x",))
    assert inherits[("x",)] == (("roll", "pitch"),)
    assert inherits[("y",)] == (("roll", "pitch"),)
    assert inherits[("z",)] == () and inherits[("yaw",)] == ()


def test_all_loops_coupled_is_one_stage():
    plan = propose_plan(np.ones((6, 6)), budget_per_gain=10)
    assert len(plan.stages) == 1
    (st,) = plan.stages
    assert st.env_id == "UUVSquare" and st.loops == ("x", "y", "z", "roll", "pitch", "yaw")
    assert st.max_evaluations == 180


def test_uncoupled_loops_are_separate_step_stages_with_the_paper_thresholds():
    from tuners.paper import STEP_THRESHOLDS

    plan = propose_plan(np.eye(6), budget_per_gain=5)
    assert [s.env_id for s in plan.stages] == [f"UUVStep-{d}" for d in ("x", "y", "z", "roll", "pitch", "yaw")]
    assert all(s.inherit == () and s.max_evaluations == 15 for s in plan.stages)
    assert {s.name: s.cost_threshold for s in plan.stages} == dict(STEP_THRESHOLDS)


def test_written_toml_loads_unchanged(tmp_path):
    plan = propose_plan(_paper_like(), budget_per_gain=7)
    path = write_plan(plan, tmp_path / "plan.toml", header="test\nsecond line")
    back = load_plan(path)
    assert back.name == plan.name
    assert [(s.name, s.env_id, s.loops, s.inherit, s.max_evaluations, s.cost_threshold) for s in back.stages] == [
        (s.name, s.env_id, s.loops, s.inherit, s.max_evaluations, s.cost_threshold) for s in plan.stages
    ]
    assert plan_to_toml(back) == plan_to_toml(plan)


def test_bad_input():
    with pytest.raises(ValueError, match="shape"):
        propose_plan(np.eye(5))
    with pytest.raises(ValueError, match="non-negative"):
        propose_plan(-np.eye(6))
    with pytest.raises(TypeError):
        propose_plan(np.eye(6), budget_per_gain="33")
    with pytest.raises(ValueError, match=".toml"):
        write_plan(propose_plan(np.eye(6)), "plan.txt")


def test_propose_main_from_an_analysis_file(tmp_path):
    analysis = tmp_path / "analysis.json"
    analysis.write_text(json.dumps({"interaction": _paper_like().tolist()}))
    out = tmp_path / "plan.toml"
    assert propose_main(["--analysis", str(analysis), "--out", str(out)]) == 0
    assert [s.name for s in load_plan(out).stages][0] == "roll-pitch"
    assert propose_main(["--gains", "nonsense", "--out", str(out)]) == 2


def test_a_proposed_plan_runs_unchanged(tmp_path):
    """The written plan, read back, runs through tuners.run_plan (tiny budget, random search)."""
    import tuners

    plan = propose_plan(_paper_like(), budget_per_gain=1)
    back = load_plan(write_plan(plan, tmp_path / "plan.toml"))
    res = tuners.run_plan(back, "random", seed=0, closing_cap_s=None)
    assert [s.stage for s in res.stages] == [s.name for s in back.stages]
    assert len(res.final_gains) == 18


@pytest.mark.slow  # builds the model-based design (about 10 s on its first call in a process)
def test_a_plan_with_local_boxes_and_initial_points_round_trips_through_toml(tmp_path):
    from tuners.plans import get_plan, load_plan
    from tuners.plans.toml import write_plan

    plan = get_plan("paper-staged-local")
    back = load_plan(write_plan(plan, tmp_path / "local.toml"))
    assert [s.name for s in back.stages] == [s.name for s in plan.stages]
    for a, b in zip(plan.stages, back.stages):
        assert b.box == a.box and b.initial_around and a.initial_around
        np.testing.assert_array_equal(b.search_box, a.search_box)
        assert b.search_scale == a.search_scale
    explicit = plan.stages[0].__class__(
        name="roll", env_id="UUVStep-roll", max_evaluations=5, initial_points=((0.1, 0.2, 0.3),)
    )
    rt = load_plan(write_plan(type(plan)(name="p", stages=(explicit,)), tmp_path / "p.toml"))
    assert rt.stages[0].initial_points == ((0.1, 0.2, 0.3),)
