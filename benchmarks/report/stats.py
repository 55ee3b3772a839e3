"""Statistics of the benchmark: binomial intervals, censored medians, bootstrap, rank-sum tests.

Pure functions of numbers (no records). Every interval is two-sided at ``confidence`` (95 %
by default); every bootstrap is seeded, so a report is reproducible bit for bit.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats as _st

from uuv_envs.validation import check_int, check_real

__all__ = [
    "wilson_interval",
    "bootstrap_interval",
    "censored_median",
    "censored_median_interval",
    "best_so_far_at",
    "RankSum",
    "rank_sum",
    "N_BOOT",
]

#: Bootstrap resamples of every interval in the report.
N_BOOT = 4000


def _z(confidence: float) -> float:
    c = check_real(confidence, "confidence", "the benchmark statistics", low=0.0, low_open=True, high=1.0)
    if c == 1.0:
        raise ValueError(f"The 'confidence' parameter of the benchmark statistics must be below 1. Got {confidence!r} instead.")
    return float(_st.norm.ppf(0.5 + confidence / 2))


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n`` (Wilson 1927; Newcombe 1998, method 3).

    Parameters
    ----------
    k : int
        Successes, ``0 <= k <= n``.
    n : int
        Trials, ``n >= 1``.
    confidence : float
        Two-sided coverage, in (0, 1).

    Returns
    -------
    (low, high) : tuple of float
        Bounds in [0, 1].
    """
    check_int(n, "n", "wilson_interval", low=1)
    check_int(k, "k", "wilson_interval", low=0, high=int(n))
    z = _z(confidence)
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if k == 0 else max(0.0, centre - half)  # exact bounds at the ends (no rounding below 1)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def bootstrap_interval(
    data: Sequence[float] | np.ndarray,
    statistic: Callable[[np.ndarray], np.ndarray],
    *,
    confidence: float = 0.95,
    n_boot: int = N_BOOT,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic`` over the resamples of ``data``.

    ``statistic(samples)`` takes an array of shape (n_boot, n) and returns shape (n_boot,)
    (e.g. ``lambda s: np.median(s, axis=1)``); values may be ``inf`` (a censored median).
    """
    x = np.asarray(data, float)
    if x.size == 0:
        return math.nan, math.nan
    check_int(n_boot, "n_boot", "bootstrap_interval", low=1)
    _z(confidence)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, size=(n_boot, x.size))
    vals = np.asarray(statistic(x[idx]), float)
    lo, hi = np.quantile(vals, [(1 - confidence) / 2, (1 + confidence) / 2], method="inverted_cdf")
    return float(lo), float(hi)


def _median_rows(s: np.ndarray) -> np.ndarray:
    # np.median of rows holding inf: inf where the middle falls on censored values (never nan)
    s = np.sort(s, axis=-1)
    n = s.shape[-1]
    lo, hi = s[..., (n - 1) // 2], s[..., n // 2]
    with np.errstate(invalid="ignore"):
        return np.where(np.isinf(hi), np.inf, (lo + hi) / 2)


def censored_median(evals: Sequence[float | None]) -> float:
    """Median of evaluations-to-threshold where ``None`` (not reached) is right-censored at the budget.

    Every censored run sorts above every reached one (it needed more than its budget), so the
    median is exact when it falls on reached runs, and ``inf`` ("more than the budget") when
    it falls on a censored one. Returns nan for no runs.
    """
    x = np.array([math.inf if e is None else float(e) for e in evals], float)
    if x.size == 0:
        return math.nan
    return float(_median_rows(x[None, :])[0])


def censored_median_interval(
    evals: Sequence[float | None], *, confidence: float = 0.95, n_boot: int = N_BOOT, seed: int = 0
) -> tuple[float, float]:
    """Seeded percentile-bootstrap interval of :func:`censored_median` (bounds may be ``inf``)."""
    x = [math.inf if e is None else float(e) for e in evals]
    return bootstrap_interval(x, _median_rows, confidence=confidence, n_boot=n_boot, seed=seed)


def best_so_far_at(curve: np.ndarray, k: int, budget: int) -> float:
    """Best value after ``k`` evaluations of a best-so-far ``curve``; nan if ``k > budget``.

    A run that stopped before ``k`` (it reached its threshold, or its optimiser stopped) keeps
    its last best value: it would not have got worse.
    """
    if k > budget or len(curve) == 0:
        return math.nan
    return float(curve[min(k, len(curve)) - 1])


@dataclass(frozen=True, kw_only=True)
class RankSum:
    """A two-sided Wilcoxon-Mann-Whitney rank-sum test of ``a`` against ``b`` (lower is better).

    Attributes
    ----------
    n_a, n_b : int
    median_a, median_b : float
    u : float
        Mann-Whitney U of ``a`` (the number of pairs with ``a > b``, ties counted half).
    p_value : float
        Two-sided p (``method="auto"``: scipy's exact distribution for small untied samples, else
        normal; ``"permutation"``: the exact permutation distribution given the ties).
    a_better : float
        Probability of superiority ``P(a < b) + P(a = b) / 2`` (Vargha-Delaney A of ``a``
        being better); 0.5 = no difference, 1 = every ``a`` below every ``b``.
    a_better_ci : (float, float)
        Seeded bootstrap interval of ``a_better`` (``a`` and ``b`` resampled independently).
    shift : float
        ``median_a - median_b``.
    shift_ci : (float, float)
        Seeded bootstrap interval of ``shift``.
    """

    n_a: int
    n_b: int
    median_a: float
    median_b: float
    u: float
    p_value: float
    a_better: float
    a_better_ci: tuple[float, float]
    shift: float
    shift_ci: tuple[float, float]


def _a_better(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # a: (..., n_a), b: (..., n_b) -> P(a < b) + 0.5 P(a == b) = 1 - U_a / (n_a n_b), shape (...)
    n_a, n_b = a.shape[-1], b.shape[-1]
    ranks = _st.rankdata(np.concatenate([a, b], axis=-1), axis=-1)  # ties get their mean rank
    u_a = ranks[..., :n_a].sum(axis=-1) - n_a * (n_a + 1) / 2
    return 1.0 - u_a / (n_a * n_b)


#: Above this many ways to split the pooled sample, the permutation p-value is a seeded Monte Carlo one.
EXACT_SPLITS = 200_000


def _permutation_p(x: np.ndarray, y: np.ndarray, seed: int) -> float:
    """Two-sided p of U under the permutation distribution given the pooled values (ties included).

    The p is the share of splits of the pooled sample into groups of the sizes of ``x`` and ``y``
    whose U (on the pooled mid-ranks) is at least as far from its mean ``n_x n_y / 2`` as the
    observed one: exact over every split while there are at most :data:`EXACT_SPLITS` (10 against
    10: 184,756), else over 100,000 seeded random splits.
    """
    pooled = np.concatenate([x, y])
    n, k = pooled.size, x.size
    ranks = _st.rankdata(pooled)
    centre = k * (n - k) / 2.0
    observed = abs(ranks[:k].sum() - k * (k + 1) / 2.0 - centre)
    if math.comb(n, k) <= EXACT_SPLITS:
        idx = np.fromiter(itertools.chain.from_iterable(itertools.combinations(range(n), k)), dtype=np.intp)
        idx = idx.reshape(-1, k)
    else:
        idx = np.argsort(np.random.default_rng(seed).random((100_000, n)), axis=1)[:, :k]
    u = ranks[idx].sum(axis=1) - k * (k + 1) / 2.0
    return float(np.mean(np.abs(u - centre) >= observed - 1e-9))


def rank_sum(
    a: Sequence[float],
    b: Sequence[float],
    *,
    confidence: float = 0.95,
    n_boot: int = N_BOOT,
    seed: int = 0,
    method: str = "auto",
) -> RankSum:
    """Wilcoxon-Mann-Whitney test of ``a`` against ``b`` with its effect size and bootstrap intervals.

    ``method``: ``"auto"`` is scipy's ``mannwhitneyu`` (exact for small untied samples, else the
    normal approximation with the tie correction); ``"permutation"`` is the exact permutation
    distribution of U given the pooled values, the right test for counts with many ties (the
    normal approximation calls 0, 0, ..., 0 against a single 1 significant).
    """
    x, y = np.asarray(a, float), np.asarray(b, float)
    if x.size < 1 or y.size < 1:
        raise ValueError(f"rank_sum needs at least one value in each sample. Got {x.size} and {y.size} instead.")
    if method not in ("auto", "permutation"):
        raise ValueError(f"The 'method' parameter of rank_sum must be 'auto' or 'permutation'. Got {method!r} instead.")
    res = _st.mannwhitneyu(x, y, alternative="two-sided")
    p_value = float(res.pvalue) if method == "auto" else _permutation_p(x, y, seed)
    rng = np.random.default_rng(seed)
    xa = x[rng.integers(0, x.size, size=(n_boot, x.size))]
    ya = y[rng.integers(0, y.size, size=(n_boot, y.size))]
    q = [(1 - confidence) / 2, (1 + confidence) / 2]
    ab = np.quantile(_a_better(xa, ya), q, method="inverted_cdf")
    sh = np.quantile(np.median(xa, axis=1) - np.median(ya, axis=1), q, method="inverted_cdf")
    return RankSum(
        n_a=int(x.size),
        n_b=int(y.size),
        median_a=float(np.median(x)),
        median_b=float(np.median(y)),
        u=float(res.statistic),
        p_value=p_value,
        a_better=float(_a_better(x, y)),
        a_better_ci=(float(ab[0]), float(ab[1])),
        shift=float(np.median(x) - np.median(y)),
        shift_ci=(float(sh[0]), float(sh[1])),
    )
