"""The square's progress cost: the paper's eTxIAE where the square is completed, progress elsewhere."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.studies.fidelity_errors import full_gains
from uuv_envs import MANUAL_GAINS, PlantConfig, SquareTask, simulate_batch
from uuv_envs.episode import EpisodeBatch
from uuv_envs.objectives import as_objective
from uuv_envs.progress import WAYPOINT_STEP, ceiling, leg_lengths, progress_log_cost

STILL = PlantConfig(current_mps=(0.0, 0.0, 0.0))  # a neutral vehicle at rest in still water
TASK = SquareTask()
W = len(TASK.waypoints)


def _both(gains: np.ndarray, task: SquareTask = TASK, plant: PlantConfig | None = None):
    plant = plant or PlantConfig()
    b = simulate_batch(gains, task, plant)
    cost, log_cost = as_objective("progress", task).evaluate(b, task, plant)
    return b, cost, log_cost


# about 9-16 s (120 square episodes, 60 of them on the 300 s cap): the quick subset keeps the same
# property through test_random_gains_completed_rows_are_the_papers_and_the_rest_lie_above
@pytest.mark.slow
def test_completed_squares_keep_the_papers_cost_bit_for_bit(square_run):
    # the recorded simultaneous run (the original model's gains, many of which complete) and the
    # manual gains on the 300 s closing cap (completes at 158.9 s in the paper)
    rec = full_gains(square_run)[-60:]  # where the original's optimiser had converged
    closing = SquareTask(max_duration_s=300.0)
    for task, least in ((TASK, 1), (closing, 10)):
        b, cost, log_cost = _both(rec, task)
        done = b.completed & ~b.crashed
        assert done.sum() >= least, "the recorded run must hold completed squares for this test to mean anything"
        assert np.array_equal(cost[done], b.cost[done]) and np.array_equal(log_cost[done], b.log_cost[done])
        # unfinished ones are above every completed one, and above the paper's own value
        assert np.all(log_cost[~done] > ceiling(task, PlantConfig()))
        assert np.all(log_cost[~done] > b.log_cost[~done])
    bm, cm, lm = _both(np.asarray(MANUAL_GAINS)[None, :], closing)
    assert bm.completed[0] and cm[0] == bm.cost[0] and lm[0] == bm.log_cost[0]


def test_random_gains_completed_rows_are_the_papers_and_the_rest_lie_above():
    rng = np.random.default_rng(7)
    env = gym.make("UUVSquare", max_duration_s=40.0).unwrapped
    lo, hi = env.action_space.low, env.action_space.high
    a = lo + (hi - lo) * rng.random((64, 18))
    # half of them near the manual gains, which fly the square (most complete within 300 s)
    a[32:] = np.asarray(MANUAL_GAINS) * rng.uniform(0.8, 1.6, (32, 18))
    task = SquareTask(max_duration_s=300.0)
    b, cost, log_cost = _both(a, task)
    done = b.completed & ~b.crashed
    assert 0 < done.sum() < len(done)
    assert np.array_equal(log_cost[done], b.log_cost[done]) and np.array_equal(cost[done], b.cost[done])
    assert log_cost[~done].min() > log_cost[done].max()


def test_a_vehicle_that_never_moves_gets_the_analytic_progress_cost():
    # zero gains in still water: the vehicle stays at the origin, reaches no waypoint, closest
    # approach = the first leg, whose L1 error is 1.5 + 1.5 m all along
    task = SquareTask(max_duration_s=20.0)
    b, _, log_cost = _both(np.zeros((1, 18)), task, STILL)
    assert b.waypoints_reached[0] == 0 and not b.completed[0] and not b.crashed[0]
    assert b.waypoint_distance[0] == pytest.approx(math.hypot(1.5, 1.5), rel=1e-12)
    assert leg_lengths(task)[0] == pytest.approx(math.hypot(1.5, 1.5), rel=1e-12)
    m = b.path_iae[0] / 20.0
    assert m == pytest.approx(3.0, rel=0.01)  # 1.5 + 1.5 m, plus the little it sinks (not exactly neutral)
    expected = ceiling(task, STILL) + WAYPOINT_STEP * W + 0.25 * WAYPOINT_STEP * m / (1 + m)  # covered 0
    assert log_cost[0] == pytest.approx(expected, rel=1e-12)


def test_closest_approach_is_zero_when_completed_and_within_the_leg_otherwise(square_run):
    b = simulate_batch(full_gains(square_run)[:100], TASK)
    assert np.all(b.waypoint_distance[b.completed] == 0.0)
    open_ = ~b.completed & ~b.crashed
    # never closer than the switching radius to a waypoint it has not reached (else it would have switched)
    assert np.all(b.waypoint_distance[open_] > TASK.switch_radius - 1e-9)


# ------------------------------------------------------------------ ordering, on any episode
TOP = ceiling(TASK, PlantConfig())


@st.composite
def episodes(draw):
    """A synthetic batch row: any outcome, any progress, any tracking error."""
    kind = draw(st.sampled_from(["completed", "unfinished", "crashed"]))
    reached = W if kind == "completed" else draw(st.integers(0, W - 1))
    return {
        "completed": kind == "completed",
        "crashed": kind == "crashed",
        "reached": reached,
        "distance": 0.0 if kind == "completed" else draw(st.floats(0.0, 50.0)),
        "path_iae": draw(st.floats(0.0, 1e6)),
        "log_cost": draw(st.floats(-50.0, TOP - 1e-9)) if kind == "completed" else draw(st.floats(90.0, TOP)),
    }


def _batch(rows: list[dict]) -> EpisodeBatch:
    n = len(rows)
    col = lambda k: np.array([r[k] for r in rows])  # noqa: E731
    return EpisodeBatch(
        cost=np.exp(col("log_cost")), log_cost=col("log_cost"), completed=col("completed"),
        completion_time_s=np.where(col("completed"), 50.0, np.inf), crashed=col("crashed"),
        duration_s=np.full(n, TASK.max_duration_s), thrust_effort_ns=np.zeros(n), path_iae=col("path_iae"),
        ise=np.zeros(n), itae=np.zeros(n), waypoints_reached=col("reached"), waypoint_distance=col("distance"),
        switch_times_s=np.zeros((n, W)), step_metrics=None,
    )


RANK = {"completed": 0, "unfinished": 1, "crashed": 2}


def _kind(r: dict) -> str:
    return "crashed" if r["crashed"] else ("completed" if r["completed"] else "unfinished")


@settings(max_examples=300, deadline=None)
@given(a=episodes(), b=episodes())
def test_crashed_above_unfinished_above_completed_and_more_waypoints_always_lower(a, b):
    ja, jb = progress_log_cost(_batch([a, b]), TASK, PlantConfig())
    assert np.isfinite(ja) and np.isfinite(jb)
    ka, kb = RANK[_kind(a)], RANK[_kind(b)]
    if ka != kb:
        assert (ja < jb) == (ka < kb)
    elif ka == 1 and a["reached"] != b["reached"]:
        assert (ja < jb) == (a["reached"] > b["reached"])
    elif ka == 0:
        assert (ja, jb) == (a["log_cost"], b["log_cost"])  # the paper's, untouched


@settings(max_examples=100, deadline=None)
@given(a=episodes(), closer=st.floats(0.0, 1.0))
def test_within_a_leg_closer_is_lower(a, closer):
    if _kind(a) != "unfinished":
        return
    b = dict(a, distance=a["distance"] * closer)
    ja, jb = progress_log_cost(_batch([a, b]), TASK, PlantConfig())
    assert jb <= ja


def test_progress_is_a_whole_objective():
    with pytest.raises(ValueError, match="mixes with nothing"):
        as_objective({"progress": 1.0, "energy": 1.0}, TASK)
    with pytest.raises(ValueError, match="square"):
        as_objective("progress", gym.make("UUVStep-x").unwrapped.task)
    assert as_objective("progress", TASK).progress and not as_objective("progress", TASK).native


def test_the_env_reports_both_costs_and_scenarios_aggregate_the_papers():
    kw = dict(max_duration_s=20.0, scenarios={"name": "all", "n": 4, "seed": 0}, aggregate="cvar:0.5")
    paper = gym.make("UUVSquare", **kw).unwrapped
    prog = gym.make("UUVSquare", objective="progress", **kw).unwrapped
    a = np.tile(np.asarray(MANUAL_GAINS), (3, 1)) * np.array([[1.0], [1.3], [0.7]])
    paper.reset(seed=3)
    prog.reset(seed=3)
    bp, bg = paper.evaluate(a), prog.evaluate(a)
    assert np.array_equal(bg.task_cost, bp.cost) and np.array_equal(bg.task_log_cost, bp.log_cost)
    assert np.all(bg.log_cost > bp.log_cost)  # nothing completes in 20 s: progress is above the paper's
    assert bp.task_cost is bp.cost  # the paper's objective: one cost
