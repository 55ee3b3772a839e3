"""Gaussian-process numerics for the GP-BO backend (no framework imports)."""

from tuners.gp.posterior import Posterior, expected_improvement, matern52

__all__ = ["Posterior", "expected_improvement", "matern52"]
