"""benchmarks.square_landscape: the crossover operator of its recombination probe, and a small run."""

from __future__ import annotations

import numpy as np

from benchmarks.square_landscape import run, two_point_crossovers


def test_two_point_crossover_takes_one_cyclic_segment_from_the_second_parent():
    rng = np.random.default_rng(0)
    pool = np.arange(5 * 18, dtype=float).reshape(5, 18)  # every value names its parent and slot
    kids = two_point_crossovers(pool, 500, rng)
    assert kids.shape == (500, 18)
    for kid in kids:
        parents = (kid // 18).astype(int)
        assert np.all(kid % 18 == np.arange(18))  # every gain stays in its slot
        assert len(set(parents)) == 2  # two different parents, each giving at least one gain
        # the second parent's gains form one contiguous run on the cycle: two changes of parent
        assert int((parents != np.roll(parents, 1)).sum()) == 2


def test_small_run_counts_add_up():
    r = run(n=200, seed=3, children=10)
    assert sum(r["waypoints_passed_counts"]) == 200
    assert r["waypoints_passed_counts"][8] >= r["completed"]  # completing episodes pass all 8
    pr = r["recombination_probe"]
    assert pr["blocks"] == 1 and pr["children_per_block"] == 10
    assert 0 <= pr["completed"] <= 10
    lo, hi = pr["completed_interval"]
    assert 0.0 <= lo <= pr["completed_fraction"] <= hi <= 1.0
    assert -1.0 <= r["spearman_waypoints_ln_cost_unfinished"] <= 1.0
