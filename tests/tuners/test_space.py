"""SearchSpace: the paper's linear map (unchanged, bit for bit) and the per-gain log scale."""

from __future__ import annotations

import numpy as np
import pytest

from tuners import SearchSpace

NAMES = ("kp_roll", "ki_roll", "kd_roll")


def test_log_map_sends_0_half_1_to_g0_over_f_g0_g0_times_f():
    g0, f = np.array([0.05, 0.5, 0.1]), 4.0
    space = SearchSpace(names=NAMES, low=tuple(g0 / f), high=tuple(g0 * f), scale=("log",) * 3)
    x = space.to_physical(np.array([[0.0] * 3, [0.5] * 3, [1.0] * 3]))
    np.testing.assert_allclose(x, [g0 / f, g0, g0 * f], rtol=1e-13)
    # equal factors get equal shares of the cube: u = 0.25 is g0 / sqrt(f)
    np.testing.assert_allclose(space.to_physical(np.full(3, 0.25)), g0 / 2.0, rtol=1e-13)


def test_log_to_unit_inverts_to_physical_and_stays_in_the_box():
    space = SearchSpace(names=NAMES, low=(0.01, 1.0, 2.0), high=(0.16, 16.0, 32.0), scale=("log", "linear", "log"))
    u = np.random.default_rng(0).random((50, 3))
    x = space.to_physical(u)
    assert np.all(x >= space.bounds[:, 0]) and np.all(x <= space.bounds[:, 1])
    np.testing.assert_allclose(space.to_unit(x), u, atol=1e-12)
    # the linear gain maps linearly: u = 0.5 is the midpoint 8.5
    assert space.to_physical(np.full(3, 0.5))[1] == pytest.approx(8.5)
    # a non-positive gain is below every log box: -inf in the cube (clipped to 0 by the loop's users)
    assert space.to_unit(np.array([0.0, 1.0, 2.0]))[0] == -np.inf


def test_linear_space_is_the_papers_map_bit_for_bit():
    lo, hi = np.array([150.0, 0.0, 75.0]), np.array([250.0, 10.0, 150.0])
    u = np.random.default_rng(1).random((20, 3))
    expected = lo + (hi - lo) * u  # the paper's optimizableVariable without a transform
    default = SearchSpace(names=NAMES, low=tuple(lo), high=tuple(hi))
    explicit = SearchSpace(names=NAMES, low=tuple(lo), high=tuple(hi), scale=("linear",) * 3)
    assert default.scale is None
    assert np.array_equal(default.to_physical(u), expected)
    assert np.array_equal(explicit.to_physical(u), expected)
    assert np.array_equal(default.to_unit(expected), (expected - lo) / (hi - lo))


def test_bad_scales_are_clear_errors():
    with pytest.raises(ValueError, match=r"'scale of kp_roll'.*Got 'logg'.*Did you mean 'log'"):
        SearchSpace(names=NAMES, low=(1.0,) * 3, high=(2.0,) * 3, scale=("logg", "log", "log"))
    with pytest.raises(ValueError, match=r"'ki_roll'.*'log', which needs a low bound > 0\. Got 0\.0"):
        SearchSpace(names=NAMES, low=(1.0, 0.0, 1.0), high=(2.0,) * 3, scale=("log",) * 3)
    with pytest.raises(ValueError, match=r"one of .* per gain \(3\)"):
        SearchSpace(names=NAMES, low=(1.0,) * 3, high=(2.0,) * 3, scale="log")
    with pytest.raises(ValueError, match=r"per gain \(3\)"):
        SearchSpace(names=NAMES, low=(1.0,) * 3, high=(2.0,) * 3, scale=("log",))


def test_from_box_carries_the_scale():
    s = SearchSpace.from_box(NAMES, np.array([[1.0, 4.0]] * 3), ("log", "linear", "log"))
    assert s.scale == ("log", "linear", "log")
    assert s.log_mask.tolist() == [True, False, True]
    assert SearchSpace.from_box(NAMES, np.array([[1.0, 4.0]] * 3)).scale is None
