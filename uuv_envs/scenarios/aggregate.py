"""Aggregates of per-scenario costs: the mean, the worst case and the conditional value at risk.

``"cvar:a"`` is the CVaR at level ``a`` of the empirical distribution of the ``n`` scenario
costs (each of probability ``1/n``): the mean of the worst fraction ``1 - a`` of the
probability mass (Rockafellar and Uryasev, 2002). When ``n (1 - a)`` is not a whole number, the
boundary scenario counts with the fractional weight that completes the mass; ``"cvar:0.9"`` of
10 costs is the worst one, of 20 the mean of the worst two. Every aggregate also has a log-space
form for costs given by their logarithms (the square's eTxIAE overflows ``float``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uuv_envs.validation import did_you_mean

__all__ = ["Aggregate", "parse_aggregate", "AGGREGATES"]

#: The aggregate names (``"cvar:<level>"`` takes a level in (0, 1)).
AGGREGATES: tuple[str, ...] = ("mean", "worst", "cvar:<level>")


@dataclass(frozen=True, kw_only=True)
class Aggregate:
    """How per-scenario costs become one cost.

    Parameters
    ----------
    kind : {"mean", "worst", "cvar"}
    level : float
        The CVaR level in (0, 1) (only for ``kind="cvar"``).
    """

    kind: str
    level: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("mean", "worst", "cvar"):
            raise ValueError(
                f"The 'aggregate' parameter must be one of 'mean', 'worst', 'cvar:<level>'. Got {self.kind!r} instead."
                + did_you_mean(self.kind, ("mean", "worst", "cvar"))
            )
        if self.kind == "cvar" and not (isinstance(self.level, float) and 0.0 < self.level < 1.0):
            raise ValueError(
                f"The CVaR level of the 'aggregate' parameter must be a float in the range (0, 1). Got {self.level!r} instead."
            )

    @property
    def label(self) -> str:
        """The string form (``"mean"``, ``"worst"``, ``"cvar:0.9"``)."""
        return f"cvar:{self.level:g}" if self.kind == "cvar" else self.kind

    def weights(self, values: np.ndarray) -> np.ndarray:
        """Probability weights over the last axis of ``values`` (summing to 1 per row).

        ``mean``: 1/n each; ``worst``: 1 on the (first) largest; ``cvar``: ``1/(n (1-a))`` on the
        worst scenarios and the fractional remainder on the boundary one.
        """
        v = np.asarray(values, dtype=float)
        n = v.shape[-1]
        if n == 0:
            raise ValueError("An aggregate needs at least one scenario cost.")
        if self.kind == "mean":
            return np.full(v.shape, 1.0 / n)
        order = np.argsort(-v, axis=-1, kind="stable")  # worst first; NaN never occurs
        w_sorted = np.zeros(v.shape)
        if self.kind == "worst":
            w_sorted[..., 0] = 1.0
        else:
            tail = n * (1.0 - self.level)  # number of worst scenarios, possibly fractional
            if abs(tail - round(tail)) < 1e-9:
                tail = float(round(tail))
            full = int(math.floor(tail))
            w_sorted[..., :full] = 1.0
            if full < n and tail > full:
                w_sorted[..., full] = tail - full
            w_sorted /= tail
        w = np.zeros(v.shape)
        np.put_along_axis(w, order, w_sorted, axis=-1)
        return w

    def __call__(self, values: object) -> np.ndarray | float:
        """The aggregate over the last axis (a float for a 1-D input)."""
        v = np.asarray(values, dtype=float)
        if self.kind == "mean":
            out = np.mean(v, axis=-1)
        elif self.kind == "worst":
            out = np.max(v, axis=-1)
        else:
            w = self.weights(v)
            out = np.sum(np.where(w > 0, w * v, 0.0), axis=-1)
        return float(out) if np.ndim(out) == 0 else out

    def of_logs(self, log_values: object) -> np.ndarray | float:
        """``log`` of the aggregate of ``exp(log_values)``, computed in log space (last axis)."""
        lv = np.asarray(log_values, dtype=float)
        if self.kind == "worst":
            out = np.max(lv, axis=-1)
        else:
            w = self.weights(lv)  # the order of the logs is the order of the costs
            with np.errstate(divide="ignore"):
                lw = np.where(w > 0, np.log(np.where(w > 0, w, 1.0)) + lv, -np.inf)
            m = np.max(lw, axis=-1, keepdims=True)
            out = (m + np.log(np.sum(np.exp(lw - m), axis=-1, keepdims=True)))[..., 0]
            if self.kind == "mean" and lv.shape[-1] == 1:
                out = lv[..., 0]  # exactly the one value (bit for bit with no scenarios)
        return float(out) if np.ndim(out) == 0 else out


def parse_aggregate(value: object, owner: str = "aggregate") -> Aggregate:
    """An :class:`Aggregate` from ``"mean"``, ``"worst"``, ``"cvar:0.9"`` or an Aggregate.

    Raises
    ------
    TypeError
        If ``value`` is not a string or an Aggregate.
    ValueError
        For an unknown name or a CVaR level outside (0, 1).
    """
    if isinstance(value, Aggregate):
        return value
    if not isinstance(value, str):
        raise TypeError(
            f"The 'aggregate' parameter of {owner} must be a str ('mean', 'worst' or 'cvar:<level>'). Got {value!r} instead."
        )
    if value.startswith("cvar:"):
        text = value.split(":", 1)[1]
        try:
            level = float(text)
        except ValueError:
            raise ValueError(
                f"The 'aggregate' parameter of {owner} must be 'cvar:<level>' with a level in (0, 1). Got {value!r} instead."
            ) from None
        if not (math.isfinite(level) and 0.0 < level < 1.0):
            raise ValueError(
                f"The CVaR level of the 'aggregate' parameter of {owner} must be a float in the range (0, 1). "
                f"Got {value!r} instead."
            )
        return Aggregate(kind="cvar", level=level)
    if value not in ("mean", "worst"):
        raise ValueError(
            f"The 'aggregate' parameter of {owner} must be one of 'mean', 'worst', 'cvar:<level>'. Got {value!r} instead."
            + did_you_mean(value, ("mean", "worst", "cvar:0.9"))
        )
    return Aggregate(kind=value)
