"""GP hyperparameters by maximum a posteriori: bounded length scales and a log-normal prior.

The model is the ARD Matern 5/2 kernel of :mod:`tuners.gp.posterior` (the same covariance as
scikit-learn's ``ConstantKernel * Matern(nu=2.5) + WhiteKernel``) on standardised (warped)
targets in the unit cube. Its log marginal likelihood and gradient are computed here in closed
form, O(n^3 + n^2 d) per evaluation (scikit-learn's generic gradient builds an n x n x (d+2)
tensor and was about 10 times slower at n = 200), and maximised with a log-normal prior on each
length scale by L-BFGS-B over the log hyperparameters.

The length scales are bounded at a few box widths (default ``[0.01, 4]``) rather than at 1e3:
a length scale of 1000 box widths switches a gain off for the rest of the run (measured on the
attitude stages), while 4 box widths already means "nearly linear across the box",
and the prior pulls such a gain back as soon as the data show structure along it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_solve, cholesky, lapack
from scipy.optimize import minimize

from tuners.gp.hyper import Hyper

__all__ = ["HyperPrior", "log_marginal_likelihood", "fit_map_hyper"]

_SQRT5 = math.sqrt(5.0)
_LOG_2PI = math.log(2.0 * math.pi)


@dataclass(frozen=True, kw_only=True)
class HyperPrior:
    """Bounds and priors of the GP hyperparameters (unit cube, standardised targets).

    Attributes
    ----------
    length_scale_bounds : (float, float)
        Box widths.
    length_scale_median, length_scale_log_sd : float
        Log-normal prior on each length scale (``log_sd = 0`` disables it).
    signal_var_bounds, noise_var_bounds : (float, float)
        Standardised units.
    """

    length_scale_bounds: tuple[float, float] = (0.01, 4.0)
    length_scale_median: float = 0.5
    length_scale_log_sd: float = 1.5
    signal_var_bounds: tuple[float, float] = (0.05, 20.0)
    noise_var_bounds: tuple[float, float] = (1e-6, 0.5)


def log_marginal_likelihood(theta: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray]:
    """Log marginal likelihood of ``y`` and its gradient in ``theta = log [s2, l_1..l_d, noise]``.

    Parameters
    ----------
    theta : ndarray, shape (d + 2,)
    x : ndarray, shape (n, d)
    y : ndarray, shape (n,)

    Returns
    -------
    (float, ndarray of shape (d + 2,))
        ``-inf`` and zeros if the kernel matrix is not positive definite.
    """
    n, d = x.shape
    s2, ls, noise = math.exp(theta[0]), np.exp(theta[1 : 1 + d]), math.exp(theta[-1])
    xs = x / ls
    sq = (xs * xs).sum(1)
    r2 = sq[:, None] + sq[None, :] - 2.0 * (xs @ xs.T)
    np.maximum(r2, 0.0, out=r2)
    r = np.sqrt(r2)
    e = np.exp(-_SQRT5 * r)
    kf = s2 * (1.0 + _SQRT5 * r + (5.0 / 3.0) * r2) * e
    k = kf.copy()
    k[np.diag_indices(n)] += noise
    try:
        chol = cholesky(k, lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        return -math.inf, np.zeros(d + 2)
    alpha = cho_solve((chol, True), y, check_finite=False)
    lml = -0.5 * float(y @ alpha) - float(np.log(np.diag(chol)).sum()) - 0.5 * n * _LOG_2PI
    kinv, _ = lapack.dpotri(chol, lower=1)
    kinv = np.tril(kinv) + np.tril(kinv, -1).T
    w = np.outer(alpha, alpha) - kinv  # d lml / d K = W / 2
    grad = np.empty(d + 2)
    grad[0] = 0.5 * float((w * kf).sum())
    grad[-1] = 0.5 * noise * float(np.trace(w))
    # dK/dlog l_j = s2 (5/3) (1 + sqrt5 r) exp(-sqrt5 r) (x_aj - x_bj)^2 / l_j^2
    wm = w * (s2 * (5.0 / 3.0) * (1.0 + _SQRT5 * r) * e)
    rows = wm.sum(1)
    grad[1 : 1 + d] = ((xs * xs).T @ rows - np.einsum("aj,ab,bj->j", xs, wm, xs, optimize=True))
    return lml, grad


def _start(dim: int, prior: HyperPrior) -> Hyper:
    ls = float(np.clip(prior.length_scale_median, *prior.length_scale_bounds))
    return Hyper(signal_var=1.0, length_scale=np.full(dim, ls), noise_var=float(np.clip(1e-2, *prior.noise_var_bounds)))


def fit_map_hyper(
    x: np.ndarray,
    y: np.ndarray,
    *,
    prior: HyperPrior,
    init: Hyper | None = None,
    fresh: bool = True,
    maxiter: int = 60,
) -> Hyper:
    """Maximise ``log p(y | theta) + log p(theta)`` over signal, length scales and noise.

    Parameters
    ----------
    x : ndarray, shape (n, d)
        Inputs in the unit cube.
    y : ndarray, shape (n,)
        Standardised targets.
    prior : HyperPrior
    init : Hyper, optional
        Warm start (the previous fit).
    fresh : bool
        Also start from the prior's neutral point and keep the better fit (always when ``init`` is None).
    maxiter : int
        L-BFGS-B iterations per start.

    Returns
    -------
    Hyper
        ``log_likelihood`` holds the log posterior (up to a constant) of the returned fit.
    """
    d = x.shape[1]
    mu = math.log(prior.length_scale_median)
    s2 = prior.length_scale_log_sd**2
    bounds = [tuple(np.log(prior.signal_var_bounds))] + [tuple(np.log(prior.length_scale_bounds))] * d
    bounds += [tuple(np.log(prior.noise_var_bounds))]

    def neg_log_post(theta: np.ndarray) -> tuple[float, np.ndarray]:
        lml, g = log_marginal_likelihood(theta, x, y)
        if not math.isfinite(lml):
            return 1e25, np.zeros_like(theta)
        v, g = -lml, -g
        if s2 > 0:
            t = theta[1 : 1 + d] - mu
            v += 0.5 * float(t @ t) / s2
            g[1 : 1 + d] += t / s2
        return v, g

    starts = [init] if init is not None else []
    if fresh or init is None:
        starts.append(_start(d, prior))
    best: Hyper | None = None
    for s in starts:
        theta0 = np.concatenate([[math.log(s.signal_var)], np.log(s.length_scale), [math.log(s.noise_var)]])
        theta0 = np.clip(theta0, [b[0] for b in bounds], [b[1] for b in bounds])
        res = minimize(neg_log_post, theta0, jac=True, method="L-BFGS-B", bounds=bounds, options={"maxiter": maxiter})
        th = res.x
        h = Hyper(
            signal_var=math.exp(th[0]),
            length_scale=np.exp(th[1 : 1 + d]),
            noise_var=math.exp(th[-1]),
            log_likelihood=-float(res.fun),
        )
        if best is None or h.log_likelihood > best.log_likelihood:
            best = h
    return best  # type: ignore[return-value]  (starts is never empty)
