"""GP hyperparameters by type-II maximum likelihood (ARD Matern 5/2 plus white noise).

Kernel (TUNERS.md 1.2): scikit-learn's ``ConstantKernel * Matern(ARD, nu=2.5) + WhiteKernel`` on
standardised targets, in scikit-learn's parametrisation ``theta = [log s2, log l_1..l_d, log
noise]`` and with its bounds. The log marginal likelihood and its gradient are computed here in
closed form (:func:`log_marginal_likelihood`): the length-scale gradient reduces to one matrix
product, ``O(n^2 d)``, about 30 times faster than scikit-learn's ``(n, n, d)`` gradient tensor at
n = 300 in 18-D, which is what lets ``gp-bo`` refit at every iteration as MATLAB does. The tests
check it against scikit-learn's ``log_marginal_likelihood(theta, eval_gradient=True)``.

The fit is warm-started from the previous one and, when asked, also started afresh from a
neutral point; the start with the higher marginal likelihood wins, so an early poor fit (say, a
noise-only model on five points) is not carried through a whole run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_solve, lapack
from scipy.optimize import minimize

__all__ = ["Hyper", "fit_hyper", "neutral_hyper", "log_marginal_likelihood", "SIGNAL_BOUNDS", "LENGTH_BOUNDS"]

#: Bounds of the signal variance (standardised units) and of the length scales (unit cube).
SIGNAL_BOUNDS = (1e-3, 1e3)
LENGTH_BOUNDS = (1e-3, 1e3)
_SQRT5 = math.sqrt(5.0)
_JITTER = 1e-10  # scikit-learn's default ``alpha`` on the diagonal


@dataclass(frozen=True)
class Hyper:
    """Signal variance, ARD length scales (unit cube) and noise variance (standardised units)."""

    signal_var: float
    length_scale: np.ndarray
    noise_var: float
    log_likelihood: float = float("nan")


def neutral_hyper(dim: int, noise_floor: float = 1e-4) -> Hyper:
    """The fresh starting point: unit signal, length scales 0.5 of the box, noise 1e-2."""
    return Hyper(signal_var=1.0, length_scale=np.full(dim, 0.5), noise_var=max(1e-2, noise_floor))


def log_marginal_likelihood(theta: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray]:
    """Log marginal likelihood of ``y`` at ``x`` and its gradient with respect to ``theta``.

    Parameters
    ----------
    theta : ndarray, shape (d + 2,)
        ``[log signal_var, log length_scale_1..d, log noise_var]`` (scikit-learn's ``theta`` of
        ``ConstantKernel * Matern(nu=2.5) + WhiteKernel``).
    x : ndarray, shape (n, d)
    y : ndarray, shape (n,)
        Targets (zero prior mean).

    Returns
    -------
    lml : float
        ``-inf`` when the kernel matrix is not positive definite.
    grad : ndarray, shape (d + 2,)
    """
    n, d = x.shape
    s2, ls, noise = math.exp(theta[0]), np.exp(theta[1 : d + 1]), math.exp(theta[-1])
    xs = x / ls
    sq = (xs * xs).sum(1)
    d2 = xs @ xs.T
    d2 *= -2.0
    d2 += sq[:, None]
    d2 += sq[None, :]
    np.maximum(d2, 0.0, out=d2)
    r = np.sqrt(d2)
    e = np.exp(-_SQRT5 * r)
    poly = 1.0 + _SQRT5 * r
    kf = s2 * (poly + (5.0 / 3.0) * d2) * e  # latent kernel
    k = kf.copy()
    k[np.diag_indices(n)] += noise + _JITTER
    chol, info = lapack.dpotrf(k, lower=1, clean=1)
    if info != 0:
        return -math.inf, np.zeros(d + 2)
    alpha = cho_solve((chol, True), y, check_finite=False)
    lml = -0.5 * float(y @ alpha) - float(np.log(np.diag(chol)).sum()) - 0.5 * n * math.log(2.0 * math.pi)
    kinv, _ = lapack.dpotri(chol, lower=1)
    kinv = np.tril(kinv) + np.tril(kinv, -1).T
    w = np.outer(alpha, alpha)
    w -= kinv  # dlml/dtheta = tr(W dK/dtheta) / 2
    grad = np.empty(d + 2)
    grad[0] = 0.5 * float((w * kf).sum())
    grad[-1] = 0.5 * noise * float(np.trace(w))
    # dK/dlog l_m = (5/3) s2 (1 + sqrt5 r) exp(-sqrt5 r) (xs_im - xs_jm)^2; with A = W o that factor
    # (symmetric): sum_ij A_ij (xs_im - xs_jm)^2 = 2 sum_i xs_im^2 a_i - 2 xs_m^T A xs_m
    a_mat = w * ((5.0 / 3.0) * s2 * poly * e)
    a_row = a_mat.sum(1)
    grad[1 : d + 1] = (xs * xs).T @ a_row - np.einsum("im,im->m", xs, a_mat @ xs)
    return lml, grad


def _bounds(d: int, noise_floor: float) -> np.ndarray:
    return np.log(
        np.array([SIGNAL_BOUNDS] + [LENGTH_BOUNDS] * d + [(noise_floor, 1.0)], dtype=float)
    )


def _fit_from(x: np.ndarray, y: np.ndarray, start: Hyper, noise_floor: float, maxiter: int) -> Hyper:
    d = x.shape[1]
    bounds = _bounds(d, noise_floor)
    theta0 = np.concatenate(
        [[math.log(start.signal_var)], np.log(np.broadcast_to(start.length_scale, (d,))), [math.log(start.noise_var)]]
    )
    theta0 = np.clip(theta0, bounds[:, 0], bounds[:, 1])

    def objective(theta):
        lml, grad = log_marginal_likelihood(theta, x, y)
        if not math.isfinite(lml):
            return 1e25, np.zeros_like(theta)
        return -lml, -grad

    res = minimize(objective, theta0, method="L-BFGS-B", jac=True, bounds=bounds, options={"maxiter": maxiter})
    theta = np.clip(res.x, bounds[:, 0], bounds[:, 1])
    lml, _ = log_marginal_likelihood(theta, x, y)
    return Hyper(
        signal_var=math.exp(theta[0]),
        length_scale=np.exp(theta[1 : d + 1]),
        noise_var=math.exp(theta[-1]),
        log_likelihood=float(lml),
    )


def fit_hyper(
    x: np.ndarray,
    y: np.ndarray,
    *,
    init: Hyper | None = None,
    fresh: bool = True,
    noise_floor: float = 1e-4,
    maxiter: int = 100,
    warm_maxiter: int | None = None,
) -> Hyper:
    """Maximise the log marginal likelihood of standardised ``y`` at ``x``.

    Parameters
    ----------
    x : ndarray, shape (n, d)
    y : ndarray, shape (n,)
        Standardised targets.
    init : Hyper, optional
        Warm start (the previous fit).
    fresh : bool
        Also start from :func:`neutral_hyper` and keep the better of the two fits (always done
        when there is no ``init``).
    noise_floor : float
        Lower bound of the noise variance (1e-4 = (1e-2 std)^2).
    maxiter : int
        L-BFGS-B iterations per start.
    warm_maxiter : int, optional
        L-BFGS-B iterations of the warm start (default ``maxiter``): a BO loop that refits at
        every iteration continues the previous optimisation each time, so a few suffice.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    fits = []
    if init is not None:
        fits.append(_fit_from(x, y, init, noise_floor, maxiter if warm_maxiter is None else warm_maxiter))
    if fresh or init is None:
        fits.append(_fit_from(x, y, neutral_hyper(x.shape[1], noise_floor), noise_floor, maxiter))
    return max(fits, key=lambda h: h.log_likelihood if np.isfinite(h.log_likelihood) else -np.inf)
