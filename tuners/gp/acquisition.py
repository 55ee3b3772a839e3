"""Log expected improvement that does not vanish (Ament et al. 2023), and its gradient.

Expected improvement for minimisation is ``EI = sigma h(z)`` with ``z = (best - mu) / sigma``
and ``h(z) = phi(z) + z Phi(z)``. Far from the incumbent (z << 0) ``h`` underflows to 0 in
double precision (below z ~ -38), so EI stops ranking candidates: the flat plateau of the
attitude stages then leaves the acquisition's maximum at the incumbent. ``log h`` is computed
here by the three-branch formula of Ament, Daulton, Eriksson, Balandat and Bakshy, "Unexpected
improvements to expected improvement for Bayesian optimization" (NeurIPS 2023, eq. 9):

* ``z > -1``: ``log(phi(z) + z Phi(z))`` directly;
* ``-1/sqrt(eps) < z <= -1``: ``-z^2/2 - log(2 pi)/2 + log1mexp(log(erfcx(-z/sqrt2) |z|) + log(pi/2)/2)``;
* below: the asymptote ``-z^2/2 - log(2 pi)/2 - 2 log|z|``.

All inputs are in the GP's (standardised, warped) objective units; no framework imports.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import erfcx, log_ndtr, ndtr

__all__ = ["log_h", "log_expected_improvement", "log_expected_improvement_grad"]

_C1 = 0.5 * math.log(2.0 * math.pi)
_C2 = 0.5 * math.log(0.5 * math.pi)
_INV_SQRT_EPS = 1.0 / math.sqrt(np.finfo(float).eps)
_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)


def _log1mexp(x: np.ndarray) -> np.ndarray:
    """``log(1 - exp(x))`` for ``x < 0``, accurate at both ends (Maechler 2012)."""
    out = np.empty_like(x)
    near = x > -math.log(2.0)
    out[near] = np.log(-np.expm1(x[near]))
    out[~near] = np.log1p(-np.exp(x[~near]))
    return out


def log_h(z: np.ndarray) -> np.ndarray:
    """``log(phi(z) + z Phi(z))``, finite for every finite ``z``.

    Parameters
    ----------
    z : ndarray
        Standardised improvement ``(best - mu) / sigma``.

    Returns
    -------
    ndarray, same shape as ``z``
    """
    z = np.asarray(z, dtype=float)
    flat = z.ravel()
    out = np.empty_like(flat)
    hi = flat > -1.0
    zh = flat[hi]
    out[hi] = np.log(np.exp(-0.5 * zh * zh) * _INV_SQRT_2PI + zh * ndtr(zh))
    mid = ~hi & (flat > -_INV_SQRT_EPS)
    zm = flat[mid]
    out[mid] = -0.5 * zm * zm - _C1 + _log1mexp(np.log(erfcx(-zm / math.sqrt(2.0)) * np.abs(zm)) + _C2)
    lo = ~hi & ~mid
    zl = flat[lo]
    out[lo] = -0.5 * zl * zl - _C1 - 2.0 * np.log(np.abs(zl))
    return out.reshape(z.shape)


def log_expected_improvement(mu: np.ndarray, sigma: np.ndarray, best: float) -> np.ndarray:
    """``log EI`` for minimisation at posterior means ``mu`` and standard deviations ``sigma``.

    Parameters
    ----------
    mu, sigma : ndarray, shape (m,)
        Posterior mean and standard deviation (objective units; sigma > 0, floored at 1e-300).
    best : float
        The incumbent value (objective units).

    Returns
    -------
    ndarray, shape (m,)
        Finite wherever ``mu`` and ``sigma`` are; monotone in EI.
    """
    sigma = np.maximum(np.asarray(sigma, dtype=float), 1e-300)
    z = (best - np.asarray(mu, dtype=float)) / sigma
    return log_h(z) + np.log(sigma)


def log_expected_improvement_grad(
    mu: float, sigma: float, dmu: np.ndarray, dsigma: np.ndarray, best: float
) -> tuple[float, np.ndarray]:
    """``log EI`` at one point and its gradient from the gradients of ``mu`` and ``sigma``.

    Uses ``d log h / dz = Phi(z) / h(z)`` (evaluated in log space) and
    ``dz = -(dmu + z dsigma) / sigma``.
    """
    sigma = max(float(sigma), 1e-300)
    z = (best - mu) / sigma
    lh = float(log_h(np.array([z]))[0])
    dlh = math.exp(float(log_ndtr(z)) - lh)
    dz = -(dmu + z * dsigma) / sigma
    return lh + math.log(sigma), dlh * dz + dsigma / sigma
