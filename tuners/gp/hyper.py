"""GP hyperparameters by type-II maximum likelihood, with scikit-learn's kernels and fitting.

Kernel (TUNERS.md 1.2): ``ConstantKernel * Matern(ARD, nu=2.5) + WhiteKernel`` on standardised
targets, the noise standard deviation floored at 1e-2 of the target's (MATLAB's
``SigmaLowerBound``). The fit is warm-started from the previous one and, when asked, also
started afresh from a neutral point; the start with the higher marginal likelihood wins, so an
early poor fit (say, a noise-only model on five points) is not carried through a whole run.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

__all__ = ["Hyper", "fit_hyper", "neutral_hyper"]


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


def _fit_from(x: np.ndarray, y: np.ndarray, start: Hyper, noise_floor: float, maxiter: int) -> Hyper:
    d = x.shape[1]
    kernel = ConstantKernel(float(np.clip(start.signal_var, 1e-3, 1e3)), (1e-3, 1e3)) * Matern(
        length_scale=np.clip(start.length_scale, 1e-3, 1e3), length_scale_bounds=(1e-3, 1e3), nu=2.5
    ) + WhiteKernel(float(np.clip(start.noise_var, noise_floor, 1.0)), (noise_floor, 1.0))

    def optimizer(obj_func, theta0, bounds):
        res = minimize(obj_func, theta0, method="L-BFGS-B", jac=True, bounds=bounds, options={"maxiter": maxiter})
        return res.x, res.fun

    gpr = GaussianProcessRegressor(kernel, optimizer=optimizer, normalize_y=False, copy_X_train=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gpr.fit(x, y)
    k = gpr.kernel_
    return Hyper(
        signal_var=float(k.k1.k1.constant_value),
        length_scale=np.broadcast_to(np.asarray(k.k1.k2.length_scale, dtype=float), (d,)).copy(),
        noise_var=float(k.k2.noise_level),
        log_likelihood=float(gpr.log_marginal_likelihood_value_),
    )


def fit_hyper(
    x: np.ndarray,
    y: np.ndarray,
    *,
    init: Hyper | None = None,
    fresh: bool = True,
    noise_floor: float = 1e-4,
    maxiter: int = 100,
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
    """
    starts = [init] if init is not None else []
    if fresh or init is None:
        starts.append(neutral_hyper(x.shape[1], noise_floor))
    fits = [_fit_from(x, y, s, noise_floor, maxiter) for s in starts]
    return max(fits, key=lambda h: h.log_likelihood if np.isfinite(h.log_likelihood) else -np.inf)
