"""benchmarks.square_landscape: the crossover operator of its recombination probe, and a small run."""

from __future__ import annotations

import numpy as np
import pytest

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


def test_cliff_probe_counts_are_consistent_and_match_a_direct_flight():
    from benchmarks.square_landscape import _square_task, cliff_probe
    from uuv_envs import SEARCH_BOX, simulate

    rng = np.random.default_rng(11)
    pts = rng.random((3, 18))
    task = _square_task()
    cl = cliff_probe(pts, task, gain="ki_z", steps=4)
    k = cl["points"]
    assert k == 3 and len(cl["own_log_costs"]) == 3 and len(cl["max_waypoints_on_slice"]) == 3
    # the cheapest value sitting just before the first pass implies that the pass costs more
    assert 0 <= cl["cheapest_just_before_first_pass"] <= cl["first_pass_raises_cost"]
    assert cl["first_pass_raises_cost"] <= cl["raising_passes_a_waypoint"] <= k
    assert cl["slices_that_complete"] <= k
    # one slice value flown directly (the top of the box in ki_z), and the point itself
    lo, hi = SEARCH_BOX[:, 0], SEARCH_BOX[:, 1]
    top = pts[0].copy()
    top[7] = 1.0
    ep = simulate(lo + (hi - lo) * top, task)
    assert cl["slice_values"][0][-1] == 1.0
    assert ep.waypoints_reached == cl["slice_waypoints"][0][-1] <= cl["max_waypoints_on_slice"][0]
    assert abs(ep.log_cost - cl["slice_log_costs"][0][-1]) < 1e-3
    own = simulate(lo + (hi - lo) * pts[0], task, record_trail=True)
    assert abs(own.log_cost - cl["own_log_costs"][0]) < 1e-3
    assert cl["own_waypoints_passed"][0] == own.waypoints_reached
    tr = own.trail
    z_err = np.abs(tr.reference[:, 2] - tr.measurement[:, 2])
    assert cl["sink_m"][0] == pytest.approx(z_err[tr.t_s <= 10.0].max(), abs=1e-3)
    err = cl["final_second_abs_error"]
    assert all(a <= m <= b for a, m, b in zip(err["min"], err["median"], err["max"]))


def test_run_bests_names_what_is_missing(tmp_path):
    from benchmarks.square_landscape import run_bests

    with pytest.raises(ValueError, match="'bo'"):
        run_bests(tmp_path, "bo")
