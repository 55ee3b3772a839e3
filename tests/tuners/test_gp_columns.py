"""The told constraint columns (tuners.gp.columns): one parser and one meaning for both GP backends."""

from __future__ import annotations

import numpy as np
import pytest

from tuners.gp.columns import Column, parse_columns
from uuv_envs.constraints import METRICS, as_specification


def test_a_column_is_the_constraint_its_name_writes():
    cols = parse_columns(["overshoot<=10", "completion>=1", "settling_time<=8"], ["specification", "specification", "envelope"])
    assert [(c.index, c.metric, c.op, c.bound, c.kind) for c in cols] == [
        (0, "overshoot", "<=", 10.0, "specification"),
        (1, "completion", ">=", 1.0, "specification"),
        (2, "settling_time", "<=", 8.0, "envelope"),
    ]
    assert [c.binary for c in cols] == [False, True, False]


@pytest.mark.parametrize("name", ["not a constraint", "bogus<=3", "overshoot<=inf", None, 7])
def test_a_name_that_is_no_constraint_gives_a_raw_column(name):
    (c,) = parse_columns([name], None)
    assert (c.metric, c.op, c.bound, c.kind) == ("c0", "<=", 0.0, "envelope")
    values = np.array([-1.0, 0.0, 2.0])
    assert np.array_equal(c.to_model(values) <= c.t_bound, values <= 0.0)


def test_missing_names_and_kinds_fill_to_the_told_width():
    cols = parse_columns(["overshoot<=50"], ["envelope"], 3)
    assert [c.metric for c in cols] == ["overshoot", "c1", "c2"]
    assert [c.kind for c in cols] == ["envelope"] * 3


@pytest.mark.parametrize("text", ["overshoot <= 10", "overshoot <= 0", "completion >= 1", "crashed <= 0",
                                  "peak_roll <= 15", "steady_state_error <= 0.05", "saturation <= 0.2"])
def test_both_transforms_meet_the_bound_exactly_where_the_constraint_is_met(text):
    c = as_specification([text]).constraints[0]
    (col,) = parse_columns([c.name], ["specification"])
    rng = np.random.default_rng(0)
    metric = rng.uniform(0.0, 3.0 * max(c.bound, 1.0), 2000)
    if col.binary:
        metric = np.round(metric / metric.max())
    metric = np.concatenate([metric, [c.bound]])
    values = metric - c.bound if c.op == "<=" else c.bound - metric
    met = values <= 0.0
    assert np.allclose(col.metric_values(values), metric)
    assert np.array_equal(col.to_model(values) <= col.t_bound + 1e-12, met)
    threshold = col.threshold()
    if threshold is not None:
        seen = col.metric_values(values) if col.binary else np.log1p(np.maximum(col.metric_values(values), 0.0))
        ok = seen <= threshold + 1e-12 if c.op == "<=" else seen >= threshold - 1e-12
        assert np.array_equal(ok, met)


def test_log_transform_only_for_nonnegative_magnitudes():
    magnitudes = [m for m, spec in METRICS.items() if spec.unit != "0 or 1"]
    for m in magnitudes:
        (col,) = parse_columns([f"{m}<=1"], None)
        assert col.log
    assert not Column(0, "crashed", "<=", 0.0, "envelope").log
    assert not Column(0, "completion", ">=", 1.0, "specification").log
    assert Column(0, "crashed", "<=", 0.0, "envelope").crash
    assert Column(0, "overshoot", "<=", 0.0, "envelope").scale == 1.0
    assert Column(0, "overshoot", "<=", -4.0, "envelope").scale == 4.0
