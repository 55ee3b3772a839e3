"""Optimiser-agnostic staged tuning (see issue: tuners)."""
