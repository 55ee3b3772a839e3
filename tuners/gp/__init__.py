"""Gaussian-process numerics for the GP backends (no framework imports).

:mod:`tuners.gp.posterior`: the vectorised ARD Matern 5/2 posterior and expected improvement;
:mod:`tuners.gp.hyper`: hyperparameters by type-II maximum likelihood (closed-form gradient).
"""

from tuners.gp.hyper import Hyper, fit_hyper, log_marginal_likelihood
from tuners.gp.posterior import Posterior, expected_improvement, matern52

__all__ = ["Posterior", "expected_improvement", "matern52", "Hyper", "fit_hyper", "log_marginal_likelihood"]
