"""StepTask and SquareTask: defaults, validation and their effect on episodes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from uuv_envs import DOFS, MANUAL_GAINS, PAPER_WAYPOINTS, SquareTask, StepTask, simulate
from uuv_envs.tasks import STEP_AMPLITUDES


@pytest.mark.parametrize("dof", DOFS)
def test_step_defaults(dof):
    t = StepTask(dof=dof)
    assert t.amplitude is None and t.step_size == (3.0 if dof in ("x", "y", "z") else 5.0) == STEP_AMPLITUDES[dof]
    assert t.t_step_s == 1.0 and t.duration_s == 20.0
    assert t.dof_index == DOFS.index(dof)


def test_step_is_frozen_keyword_only():
    t = StepTask(dof="x", amplitude=-2.0)
    assert t.amplitude == -2.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        t.dof = "y"
    with pytest.raises(TypeError):
        StepTask("x")  # type: ignore[misc]


def test_square_defaults():
    t = SquareTask()
    assert t.waypoints == PAPER_WAYPOINTS
    assert t.waypoint_array.shape == (8, 6)
    assert np.array_equal(t.waypoint_array[-1], np.zeros(6))  # back to the start
    assert (t.switch_radius, t.final_radius, t.max_duration_s) == (0.2, 0.1, 100.0)
    assert t.distance_weights == (1.0,) * 6 and t.check_interval_s == 1e-4
    assert t.duration_s == t.max_duration_s
    # the diamond: every leg is 1.5 m in x and y
    legs = np.diff(np.vstack([np.zeros(6), t.waypoint_array]), axis=0)
    assert np.allclose(np.abs(legs[:, :2]), 1.5) and np.all(legs[:, 2:] == 0)


def test_square_accepts_arrays_and_normalises_to_tuples():
    t = SquareTask(waypoints=np.array([[1, 2, 0, 0, 0, 0]]), distance_weights=np.ones(6))
    assert t.waypoints == ((1.0, 2.0, 0.0, 0.0, 0.0, 0.0),)
    assert isinstance(t.distance_weights, tuple)
    hash(t)  # usable as a key


def test_step_amplitude_and_time_shape_the_episode():
    g = MANUAL_GAINS
    base = simulate(g, StepTask(dof="yaw"), record_trail=True)
    twice = simulate(g, StepTask(dof="yaw", amplitude=10.0))
    assert twice.cost > base.cost
    neg = simulate(g, StepTask(dof="yaw", amplitude=-5.0), record_trail=True)
    assert neg.trail.reference[-1, 5] == -5.0
    assert neg.step_metrics.peak < 0 and neg.step_metrics.overshoot_pct >= 0
    late = simulate(g, StepTask(dof="yaw", t_step_s=5.0), record_trail=True)
    assert np.all(late.trail.reference[late.trail.t_s < 5.0 - 1e-9, 5] == 0.0)
    assert late.cost < base.cost  # less time after the step to accumulate error
    short = simulate(g, StepTask(dof="yaw", duration_s=5.0))
    assert short.duration_s == 5.0 and short.cost < base.cost


def test_zero_amplitude_step_has_defined_metrics():
    ep = simulate(MANUAL_GAINS, StepTask(dof="roll", amplitude=0.0))
    m = ep.step_metrics
    assert m.overshoot_pct == 0.0 and m.peak == 0.0
    assert m.rise_time_s == math.inf and m.settling_time_s == math.inf
    for v in (ep.cost, ep.log_cost, m.steady_state_error):
        assert not math.isnan(v)


def test_custom_waypoints_and_radii():
    g = MANUAL_GAINS
    one = SquareTask(waypoints=((1.0, 0.0, 0.0, 0.0, 0.0, 0.0),), max_duration_s=60.0)
    ep = simulate(g, one)
    assert ep.completed and ep.waypoints_reached == 1 and len(ep.switch_times_s) == 1
    loose = simulate(g, dataclasses.replace(one, final_radius=0.5))
    assert loose.completed and loose.completion_time_s < ep.completion_time_s
    # weights of zero on everything but x: only the x error counts, in the distance and the cost
    wx = dataclasses.replace(one, distance_weights=(1.0, 0, 0, 0, 0, 0))
    ex = simulate(g, wx)
    assert ex.completed and ex.path_iae < ep.path_iae


def test_start_at_the_only_waypoint_completes_immediately():
    ep = simulate(MANUAL_GAINS, SquareTask(waypoints=((0.0,) * 6,)))
    assert ep.completed and ep.completion_time_s == 0.0 and ep.waypoints_reached == 1
    assert ep.cost == 0.0 and ep.log_cost == -math.inf and not math.isnan(ep.cost)


def test_dense_waypoint_checks_catch_brief_passes():
    """Between samples the distance is tested on a 1e-4 s grid, so switch times are not quantised."""
    g = MANUAL_GAINS
    dense = simulate(g, SquareTask(max_duration_s=60.0))
    coarse = simulate(g, SquareTask(max_duration_s=60.0, check_interval_s=None))
    ts = np.array([t for t in dense.switch_times_s if math.isfinite(t)])
    tc = np.array([t for t in coarse.switch_times_s if math.isfinite(t)])
    assert len(ts) >= 3 and len(tc) == len(ts)
    assert np.allclose(tc / 2.5e-3, np.round(tc / 2.5e-3), atol=1e-6)  # on the control grid
    assert not np.allclose(ts / 2.5e-3, np.round(ts / 2.5e-3), atol=1e-6)  # between samples
    assert np.all(ts <= tc + 1e-12) and np.all(tc - ts < 2.5e-3)
