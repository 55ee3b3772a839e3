"""Search spaces: a box of physical gains outside, the unit cube inside."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SearchSpace"]


@dataclass(frozen=True)
class SearchSpace:
    """An axis-aligned box of gains.

    Optimisers work in the unit cube ``[0, 1]^d``; :meth:`to_physical` maps their points to
    gains (linear scale, as the paper's ``optimizableVariable`` with no transform).

    Parameters
    ----------
    names : tuple of str
        Gain labels, e.g. ``('kp_roll', 'ki_roll', 'kd_roll')``.
    low, high : tuple of float
        Bounds in physical units; ``low < high`` for every gain.
    """

    names: tuple[str, ...]
    low: tuple[float, ...]
    high: tuple[float, ...]

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.low, float), np.asarray(self.high, float)
        if not (len(self.names) == lo.size == hi.size) or lo.size == 0:
            raise ValueError(
                f"The 'names', 'low' and 'high' of SearchSpace must have the same non-zero length. "
                f"Got {len(self.names)}, {lo.size} and {hi.size} instead."
            )
        bad = ~(np.isfinite(lo) & np.isfinite(hi) & (lo < hi))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"The bounds of {self.names[i]!r} in SearchSpace must be finite with low < high. "
                f"Got [{lo[i]!r}, {hi[i]!r}] instead."
            )

    @classmethod
    def from_box(cls, names: tuple[str, ...], box: np.ndarray) -> SearchSpace:
        """Build from an array of shape (d, 2) of [low, high] rows."""
        box = np.asarray(box, dtype=float)
        return cls(names=tuple(names), low=tuple(box[:, 0]), high=tuple(box[:, 1]))

    @property
    def dim(self) -> int:
        """Number of gains d."""
        return len(self.names)

    @property
    def bounds(self) -> np.ndarray:
        """Bounds as an array of shape (d, 2)."""
        return np.column_stack([self.low, self.high])

    def to_physical(self, u: np.ndarray) -> np.ndarray:
        """Unit-cube points (..., d) to gains (..., d)."""
        lo, hi = np.asarray(self.low), np.asarray(self.high)
        return lo + (hi - lo) * np.asarray(u, dtype=float)

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """Gains (..., d) to unit-cube points (..., d)."""
        lo, hi = np.asarray(self.low), np.asarray(self.high)
        return (np.asarray(x, dtype=float) - lo) / (hi - lo)
