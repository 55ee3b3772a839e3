"""Multi-objective stages: the Pareto front, the knee and the figure (issue 9)."""

from __future__ import annotations

import numpy as np
import pytest

from tuners.multi_objective import knee_point, pareto_front, run_multi_objective_stage, save_front_figure
from tuners.plans import Stage


def test_pareto_front_by_hand():
    c = np.array([[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [5.0, 1.0], [2.0, 2.0], [4.0, 1.0]])
    # (3,3) is dominated by (2,2); (5,1) by (4,1); the second (2,2) is a duplicate
    assert pareto_front(c).tolist() == [0, 1, 5]


def test_knee_by_hand():
    # front (0, 10), (1, 1), (10, 0): scaled to (0, 1), (0.1, 0.1), (1, 0): the knee is the middle
    c = np.array([[0.0, 10.0], [10.0, 0.0], [1.0, 1.0], [5.0, 5.0]])
    assert knee_point(c) == 2
    assert knee_point(np.array([[1.0, 1.0], [1.0, 1.0]])) == 0  # one distinct point


@pytest.mark.parametrize("sampler", ["nsga2", "tpe"])
def test_multi_objective_stage_front_is_non_dominated_and_holds_the_knee(sampler, tmp_path):
    stage = Stage(name="yaw", env_id="UUVStep-yaw", env_kwargs={"duration_s": 5.0}, max_evaluations=24,
                  initial_points=((2.0, 0.1, 1.0),))
    r = run_multi_objective_stage(stage, (None, "effort"), sampler, seed=0, population_size=8)
    assert len(r.evaluations) == 24  # the budget, exactly
    assert r.evaluations[0].gains == (2.0, 0.1, 1.0)  # initial points first
    c = r.costs
    front = list(r.front)
    assert r.knee_index in front
    for i in front:  # nothing dominates a front point
        dominated = np.all(c <= c[i], axis=1) & np.any(c < c[i], axis=1)
        assert not dominated.any()
    for j in set(range(len(c))) - set(front):  # everything else is dominated or a duplicate
        assert any(np.all(c[i] <= c[j]) for i in front)
    assert r.objectives == ("iae", "effort")
    # the knee's cost vector is what its gains give
    import gymnasium as gym

    env = gym.make("UUVStep-yaw", duration_s=5.0)
    env.reset()
    info = env.step(np.asarray(r.knee.gains))[-1]
    assert r.knee.costs == (info["cost"], info["thrust_effort"])
    assert np.asarray(r.knee_gains)[15:18].tolist() == list(r.knee.gains)
    path = save_front_figure(r, tmp_path / "front.png")
    assert path.stat().st_size > 1000
    # reproducible
    r2 = run_multi_objective_stage(stage, (None, "effort"), sampler, seed=0, population_size=8)
    assert r2.costs.tolist() == c.tolist()


def test_bad_multi_objective_arguments():
    stage = Stage(name="yaw", env_id="UUVStep-yaw", max_evaluations=4)
    with pytest.raises(ValueError, match="Did you mean 'nsga2'"):
        run_multi_objective_stage(stage, sampler="nsga")
    with pytest.raises(ValueError, match="at least 2"):
        run_multi_objective_stage(stage, ("iae",))
    with pytest.raises(ValueError, match="Did you mean 'itae'"):
        run_multi_objective_stage(stage, ("iae", "itea"))
