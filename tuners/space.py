"""Search spaces: a box of physical gains outside, the unit cube inside."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["SearchSpace", "SCALES"]

#: How the unit cube maps to a gain's interval: ``'linear'`` (the paper's) or ``'log'``.
SCALES = ("linear", "log")


@dataclass(frozen=True)
class SearchSpace:
    """An axis-aligned box of gains.

    Optimisers work in the unit cube ``[0, 1]^d``; :meth:`to_physical` maps their points to
    gains: linearly, ``low + u (high - low)`` (the paper's ``optimizableVariable`` with no
    transform), or logarithmically per gain, ``low (high / low)^u`` (``scale = 'log'``, which
    needs ``low > 0``; the cube's centre is then the geometric mean of the bounds).

    Parameters
    ----------
    names : tuple of str
        Gain labels, e.g. ``('kp_roll', 'ki_roll', 'kd_roll')``.
    low, high : tuple of float
        Bounds in physical units; ``low < high`` for every gain.
    scale : tuple of str or None
        One of :data:`SCALES` per gain; None (the default) is linear for every gain, and the
        map is then exactly the linear one above.
    """

    names: tuple[str, ...]
    low: tuple[float, ...]
    high: tuple[float, ...]
    scale: tuple[str, ...] | None = None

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
        if self.scale is None:
            return
        if isinstance(self.scale, str) or not isinstance(self.scale, Sequence) or len(self.scale) != lo.size:
            raise ValueError(
                f"The 'scale' parameter of SearchSpace must be None or one of {SCALES} per gain ({lo.size}). "
                f"Got {self.scale!r} instead."
            )
        from uuv_envs.validation import check_choice

        for name, s, a in zip(self.names, self.scale, lo.tolist()):
            check_choice(s, f"scale of {name}", "SearchSpace", SCALES)
            if s == "log" and not a > 0:
                raise ValueError(
                    f"The 'scale' of {name!r} in SearchSpace is 'log', which needs a low bound > 0. Got {a!r} instead."
                )
        object.__setattr__(self, "scale", tuple(self.scale))

    @classmethod
    def from_box(cls, names: tuple[str, ...], box: np.ndarray, scale: Sequence[str] | None = None) -> SearchSpace:
        """Build from an array of shape (d, 2) of [low, high] rows (and optionally a scale per gain)."""
        box = np.asarray(box, dtype=float)
        return cls(names=tuple(names), low=tuple(box[:, 0]), high=tuple(box[:, 1]), scale=None if scale is None else tuple(scale))

    @property
    def dim(self) -> int:
        """Number of gains d."""
        return len(self.names)

    @property
    def bounds(self) -> np.ndarray:
        """Bounds as an array of shape (d, 2)."""
        return np.column_stack([self.low, self.high])

    @property
    def log_mask(self) -> np.ndarray:
        """Boolean mask (d,) of the gains on a log scale (all False for a linear space)."""
        if self.scale is None:
            return np.zeros(self.dim, dtype=bool)
        return np.array([s == "log" for s in self.scale], dtype=bool)

    def to_physical(self, u: np.ndarray) -> np.ndarray:
        """Unit-cube points (..., d) to gains (..., d)."""
        lo, hi = np.asarray(self.low), np.asarray(self.high)
        u = np.asarray(u, dtype=float)
        x = lo + (hi - lo) * u
        log = self.log_mask
        if log.any():
            llo, lhi = np.log(lo[log]), np.log(hi[log])
            x = np.array(x, dtype=float, copy=True)
            x[..., log] = np.clip(np.exp(llo + (lhi - llo) * u[..., log]), lo[log], hi[log])
        return x

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """Gains (..., d) to unit-cube points (..., d)."""
        lo, hi = np.asarray(self.low), np.asarray(self.high)
        x = np.asarray(x, dtype=float)
        u = (x - lo) / (hi - lo)
        log = self.log_mask
        if log.any():
            llo, lhi = np.log(lo[log]), np.log(hi[log])
            u = np.array(u, dtype=float, copy=True)
            with np.errstate(divide="ignore", invalid="ignore"):
                xl = x[..., log]
                u[..., log] = (np.log(np.where(xl > 0, xl, 0.0)) - llo) / (lhi - llo)  # x <= 0 gives -inf
        return u
