"""Optimiser backends: one small adapter per library (see :mod:`tuners.optimizer`)."""
