"""GP hyperparameters by type-II maximum likelihood, with scikit-learn's kernels and fitting.

Kernel (TUNERS.md 1.2): ``ConstantKernel * Matern(ARD, nu=2.5) + WhiteKernel`` on standardised
targets, the noise standard deviation floored at 1e-2 of the target's (MATLAB's
``SigmaLowerBound``), warm-started from the previous fit.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

__all__ = ["Hyper", "fit_hyper"]


@dataclass(frozen=True)
class Hyper:
    """Signal variance, ARD length scales (unit cube) and noise variance (standardised units)."""

    signal_var: float
    length_scale: np.ndarray
    noise_var: float


def fit_hyper(
    x: np.ndarray,
    y: np.ndarray,
    *,
    init: Hyper | None = None,
    noise_floor: float = 1e-4,
    maxiter: int = 100,
    restarts: int = 0,
    seed: int = 0,
) -> Hyper:
    """Maximise the log marginal likelihood of standardised ``y`` at ``x``.

    Parameters
    ----------
    x : ndarray, shape (n, d)
    y : ndarray, shape (n,)
        Standardised targets.
    init : Hyper, optional
        Warm start (the previous fit).
    noise_floor : float
        Lower bound of the noise variance (1e-4 = (1e-2 std)^2).
    maxiter : int
        L-BFGS-B iterations per start.
    restarts : int
        Extra random restarts (scikit-learn's ``n_restarts_optimizer``).
    seed : int
        Seed of the restarts.
    """
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    d = x.shape[1]
    if init is None:
        init = Hyper(signal_var=1.0, length_scale=np.full(d, 0.5), noise_var=max(1e-2, noise_floor))
    kernel = ConstantKernel(init.signal_var, (1e-3, 1e3)) * Matern(
        length_scale=np.clip(init.length_scale, 1e-3, 1e3), length_scale_bounds=(1e-3, 1e3), nu=2.5
    ) + WhiteKernel(np.clip(init.noise_var, noise_floor, 1.0), (noise_floor, 1.0))

    def optimizer(obj_func, theta0, bounds):
        res = minimize(obj_func, theta0, method="L-BFGS-B", jac=True, bounds=bounds, options={"maxiter": maxiter})
        return res.x, res.fun

    gpr = GaussianProcessRegressor(
        kernel, optimizer=optimizer, normalize_y=False, n_restarts_optimizer=restarts, random_state=seed, copy_X_train=False
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gpr.fit(x, y)
    k = gpr.kernel_
    return Hyper(
        signal_var=float(k.k1.k1.constant_value),
        length_scale=np.broadcast_to(np.asarray(k.k1.k2.length_scale, dtype=float), (d,)).copy(),
        noise_var=float(k.k2.noise_level),
    )
