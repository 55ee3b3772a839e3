"""A vectorised GP posterior with an ARD Matern 5/2 kernel, and expected improvement.

The hyperparameters (signal variance, length scales, noise variance) come from
scikit-learn's marginal-likelihood fit (:mod:`tuners.gp.hyper`); this module computes the
posterior for given hyperparameters, fast enough to score thousands of candidates per
iteration, with analytic gradients for local polishing. All quantities are in the unit cube
and in standardised objective units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_solve, cholesky, lapack
from scipy.special import ndtr

__all__ = ["matern52", "Posterior", "expected_improvement", "expected_improvement_grad"]

_SQRT5 = math.sqrt(5.0)
_BLOCK = 256  # candidates per block in Posterior.predict
_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)


def _scaled_sqdist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared distances between rows of already-scaled ``a`` (m, d) and ``b`` (n, d)."""
    d2 = a @ b.T
    d2 *= -2.0
    d2 += (a * a).sum(1)[:, None]
    d2 += (b * b).sum(1)[None, :]
    np.maximum(d2, 0.0, out=d2)
    return d2


def _matern_from_sqdist(d2: np.ndarray, signal_var: float) -> np.ndarray:
    """Matern 5/2 values from squared scaled distances, computed in place (d2 is consumed)."""
    t = np.sqrt(d2, out=d2)
    t *= _SQRT5  # t = sqrt5 r
    e = np.exp(-t)
    k = t * t
    k *= 1.0 / 3.0
    k += t
    k += 1.0
    k *= e
    k *= signal_var
    return k


def matern52(x1: np.ndarray, x2: np.ndarray, length_scale: np.ndarray, signal_var: float) -> np.ndarray:
    """ARD Matern 5/2 kernel matrix, shape (len(x1), len(x2)).

    ``k = s2 (1 + sqrt5 r + 5 r^2 / 3) exp(-sqrt5 r)`` with ``r^2 = sum_m (x_m - x'_m)^2 / l_m^2``.
    """
    return _matern_from_sqdist(_scaled_sqdist(x1 / length_scale, x2 / length_scale), signal_var)


@dataclass
class Posterior:
    """GP posterior on training data for fixed hyperparameters.

    Attributes
    ----------
    x : ndarray, shape (n, d)
        Training inputs (unit cube).
    y : ndarray, shape (n,)
        Standardised training targets.
    length_scale : ndarray, shape (d,)
    signal_var : float
        Latent signal variance sigma_f^2.
    noise_var : float
        Observation-noise variance sigma^2.
    mean : float
        Constant prior mean (0 for standardised targets).
    """

    x: np.ndarray
    y: np.ndarray
    length_scale: np.ndarray
    signal_var: float
    noise_var: float
    mean: float = 0.0

    def __post_init__(self) -> None:
        k = matern52(self.x, self.x, self.length_scale, self.signal_var)
        k[np.diag_indices_from(k)] += self.noise_var
        jitter = 0.0
        for _ in range(6):
            try:
                self._chol = cholesky(k + jitter * np.eye(len(k)), lower=True, check_finite=False)
                break
            except np.linalg.LinAlgError:
                jitter = max(1e-10, 10 * jitter) * self.signal_var
        else:  # pragma: no cover - K + 1e-4 s2 I is always positive definite
            raise np.linalg.LinAlgError("GP kernel matrix is not positive definite")
        self._alpha = cho_solve((self._chol, True), self.y - self.mean, check_finite=False)
        # K^-1 from the Cholesky factor (LAPACK potri), for the many one-point queries of the polishing
        kinv, info = lapack.dpotri(self._chol, lower=1)
        self._kinv = np.tril(kinv) + np.tril(kinv, -1).T
        self._xs = self.x / self.length_scale

    def with_length_scale(self, length_scale: np.ndarray) -> Posterior:
        """The same data and variances with other length scales (no refit)."""
        return Posterior(self.x, self.y, np.asarray(length_scale, float), self.signal_var, self.noise_var, self.mean)

    def predict(self, xc: np.ndarray, return_var: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Posterior mean and latent variance at candidates ``xc`` (m, d).

        Works in blocks of candidates so that the temporaries stay in cache; the variance is
        ``s2 - k^T K^-1 k`` through one matrix product per block.
        """
        m = xc.shape[0]
        mu = np.empty(m)
        var = np.empty(m) if return_var else None
        xcs = xc / self.length_scale
        for start in range(0, m, _BLOCK):
            stop = min(m, start + _BLOCK)
            ks = _matern_from_sqdist(_scaled_sqdist(xcs[start:stop], self._xs), self.signal_var)
            mu[start:stop] = ks @ self._alpha
            if var is not None:
                q = ks @ self._kinv
                q *= ks
                var[start:stop] = self.signal_var - q.sum(1)
        mu += self.mean
        if var is not None:
            np.maximum(var, 0.0, out=var)
        return mu, var

    def _k_and_grad(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Kernel vector k(x, X) (n,) and its gradient with respect to x (n, d)."""
        delta = (x / self.length_scale)[None, :] - self._xs  # (n, d), scaled differences
        r = np.sqrt((delta * delta).sum(1))
        diff = delta / self.length_scale
        e = np.exp(-_SQRT5 * r)
        k = self.signal_var * (1.0 + _SQRT5 * r + (5.0 / 3.0) * r * r) * e
        dk_dr_over_r = -self.signal_var * (5.0 / 3.0) * (1.0 + _SQRT5 * r) * e  # (dk/dr) / r, finite at r = 0
        return k, dk_dr_over_r[:, None] * diff

    def mean_grad(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """Posterior mean at one point and its gradient."""
        k, dk = self._k_and_grad(x)
        return float(self.mean + k @ self._alpha), dk.T @ self._alpha

    def mean_var_grad(self, x: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
        """Mean, latent variance and their gradients at one point."""
        k, dk = self._k_and_grad(x)
        mu = float(self.mean + k @ self._alpha)
        w = self._kinv @ k  # K^-1 k
        var = max(self.signal_var - float(k @ w), 0.0)
        return mu, var, dk.T @ self._alpha, -2.0 * (dk.T @ w)


def expected_improvement(mu: np.ndarray, sigma: np.ndarray, best: float) -> np.ndarray:
    """EI for minimisation: ``(best - mu) Phi(z) + sigma phi(z)``, ``z = (best - mu) / sigma``."""
    sigma = np.maximum(sigma, 1e-300)
    imp = best - mu
    with np.errstate(over="ignore", under="ignore"):  # z -> +-inf at sigma ~ 0 is the right limit
        z = imp / sigma
        return imp * ndtr(z) + sigma * _INV_SQRT_2PI * np.exp(-0.5 * z * z)


def expected_improvement_grad(mu: float, sigma: float, dmu: np.ndarray, dsigma: np.ndarray, best: float):
    """EI at one point and its gradient from the gradients of ``mu`` and ``sigma``."""
    sigma = max(sigma, 1e-300)
    z = (best - mu) / sigma
    cdf = float(ndtr(z))
    pdf = _INV_SQRT_2PI * math.exp(-0.5 * z * z)
    ei = (best - mu) * cdf + sigma * pdf
    return ei, -cdf * dmu + pdf * dsigma
