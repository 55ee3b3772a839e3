"""Uniform random search: the baseline every benchmark normalises against."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["RandomSearch"]


class RandomSearch:
    """Independent uniform points in the unit cube; batch-capable.

    Parameters
    ----------
    context : OptimizerContext
        The stage (only ``dim`` is used).
    seed : int
        Seed of the generator.
    """

    @dataclass(frozen=True, kw_only=True)
    class Options:
        """Random search has no options."""

    def __init__(self, *, context, seed: int, **options: Any) -> None:
        self.options = self.Options(**options)
        self._dim = int(context.dim)
        self._rng = np.random.default_rng(seed)

    def ask(self, n: int) -> np.ndarray:
        return self._rng.random((int(n), self._dim))

    def tell(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray) -> None:
        pass

    def close(self) -> None:
        pass
