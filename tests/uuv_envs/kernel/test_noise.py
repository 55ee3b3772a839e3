"""The kernel's measurement-noise generator: standard normal, independent, seeded.

Bounds are five standard errors of each statistic for n = 2^20 independent N(0, 1) draws
(mean 1/sqrt(n), variance sqrt(2/n), fourth moment sqrt(96/n), a correlation 1/sqrt(n)).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest
from scipy import stats

from uuv_envs.kernel.noise import seed_state, standard_normals

N = 2**20
SE = 1.0 / math.sqrt(N)


@nb.njit
def _draws(seed, n, width):
    state = np.zeros(1, dtype=np.uint64)
    seed_state(state, seed)
    out = np.empty((n // width, width))
    row = np.empty(width)
    for k in range(n // width):
        standard_normals(state, row)
        out[k] = row
    return out


@pytest.fixture(scope="module")
def z() -> np.ndarray:
    return _draws(12345, N, 6)


@pytest.mark.slow
def test_moments_are_standard_normal(z):
    v = z.ravel()
    assert abs(v.mean()) < 5 * SE
    assert abs(v.var() - 1.0) < 5 * math.sqrt(2.0) * SE
    assert abs(np.mean(v**4) - 3.0) < 5 * math.sqrt(96.0) * SE
    assert abs(np.mean(np.abs(v) > 3.0) - 2 * stats.norm.sf(3.0)) < 5 * math.sqrt(2 * stats.norm.sf(3.0)) * SE


def test_distribution_passes_kolmogorov_smirnov(z):
    assert stats.kstest(z.ravel()[:200_000], "norm").pvalue > 1e-3


def test_channels_and_consecutive_draws_are_uncorrelated(z):
    # within a pair (channels 0-1), across pairs (1-2) and from one control sample to the next
    n = len(z)
    for a, b in ((z[:, 0], z[:, 1]), (z[:, 1], z[:, 2]), (z[:-1, 5], z[1:, 5])):
        assert abs(np.corrcoef(a, b)[0, 1]) < 5 * math.sqrt(6.0 / N) * math.sqrt(N / n)


def test_the_seed_reproduces_and_near_seeds_decorrelate():
    a = _draws(7, 60_000, 6)
    np.testing.assert_array_equal(a, _draws(7, 60_000, 6))
    b = _draws(8, 60_000, 6)
    assert abs(np.corrcoef(a.ravel(), b.ravel())[0, 1]) < 5 / math.sqrt(a.size)


def test_an_odd_width_fills_every_slot():
    z = _draws(3, 30_000, 5)
    assert np.all(np.isfinite(z)) and np.all(z != 0.0)
    assert abs(z[:, 4].var() - 1.0) < 5 * math.sqrt(2.0 / len(z))
