"""Monotone warpings of the observed costs before the GP models them.

The attitude stages' costs span a valley at about 2, a plateau at 25-35 over most of the box
and divergence spikes at 200-1600 right beside the valley (crashed episodes get a finite
penalty, the largest cost of all). A stationary GP on the raw or log cost lets the spikes set
the trend and smooths the valley away. The warpings here keep only what an optimiser needs:

* ``"rank"``: normal scores of the ranks, ``Phi^-1((r - 1/2) / n)`` with tied values sharing
  their mean rank, so the spread of the spikes no longer matters;
* ``"log"``: the log cost itself, which keeps the relative resolution near the optimum that the
  flat position stages need (their thresholds sit within 0.5 % of the best cost found).

Either is then *winsorised* from above: every value beyond the ``clip_quantile`` quantile is
set to it, so that all divergent and crashed episodes are one tied "bad" level, the worst of
the non-outlying ones, instead of a cliff. The result is standardised (mean 0, std 1).
"""

from __future__ import annotations

import numpy as np
from scipy.special import ndtri
from scipy.stats import rankdata

__all__ = ["WARPINGS", "normal_scores", "winsorize_upper", "warp"]

WARPINGS = ("rank", "log")


def normal_scores(values: np.ndarray) -> np.ndarray:
    """Normal scores of the ranks of ``values`` (ties get the score of their mean rank).

    Parameters
    ----------
    values : ndarray, shape (n,)

    Returns
    -------
    ndarray, shape (n,)
        ``Phi^-1((rank - 0.5) / n)``: strictly monotone in ``values``, equal for equal values,
        symmetric about 0.
    """
    v = np.asarray(values, dtype=float)
    return ndtri((rankdata(v, method="average") - 0.5) / len(v))


def winsorize_upper(y: np.ndarray, quantile: float) -> np.ndarray:
    """``min(y, q)`` with ``q`` the ``quantile`` quantile of ``y`` (lower interpolation: an observed value)."""
    if quantile >= 1.0:
        return np.asarray(y, dtype=float).copy()
    q = float(np.quantile(y, quantile, method="lower"))
    return np.minimum(y, q)


def warp(log_cost: np.ndarray, *, method: str = "rank", clip_quantile: float = 1.0) -> np.ndarray:
    """Warp log costs for the GP: monotone, ties kept, upper tail winsorised, standardised.

    Parameters
    ----------
    log_cost : ndarray, shape (n,)
        Natural log of the observed costs (finite; crash penalties included).
    method : {"rank", "log"}
    clip_quantile : float in (0, 1]
        Values above this quantile are set to it (1 keeps every value).

    Returns
    -------
    ndarray, shape (n,)
        Non-decreasing in ``log_cost``; mean 0 and std 1 (all zeros if every value is equal).
    """
    z = np.asarray(log_cost, dtype=float)
    y = normal_scores(z) if method == "rank" else z.copy()
    y = winsorize_upper(y, clip_quantile)
    sd = float(y.std())
    y = y - y.mean()
    return y / sd if sd > 0 else y
