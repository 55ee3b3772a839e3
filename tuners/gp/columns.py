"""The constraint columns a constrained backend is told, as its models see them.

A constrained backend is told constraint values ``c`` (``<= 0`` met) in columns named
``<metric><op><bound>`` (:attr:`uuv_envs.constraints.Constraint.name`, e.g. ``"overshoot<=10"``)
with a kind (``"specification"`` or ``"envelope"``). A :class:`Column` is one of them: its metric,
bound and kind, and the transforms the two GP backends use (the constrained ``bo``'s probability
of feasibility, :mod:`tuners.gp.feasibility`; ``safe-bo``'s certified set, :mod:`tuners.gp.safe_set`).
Names are parsed by :func:`uuv_envs.constraints.as_specification`, the one reader of constraint text.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uuv_envs.constraints import METRICS, as_specification

__all__ = ["Column", "parse_columns"]

#: The episode metrics that are 0 or 1 (a crash, a completed square).
_BINARY = tuple(m for m, spec in METRICS.items() if spec.unit == "0 or 1")


@dataclass(frozen=True)
class Column:
    """One told constraint column: ``metric op bound``, its kind and its models' transforms.

    Attributes
    ----------
    index : int
        Its column in the told values.
    metric : str
        A key of :data:`uuv_envs.constraints.METRICS`, or ``"c<index>"`` for a column whose name
        is not a constraint (a raw ``c <= 0``).
    op : {"<=", ">="}
    bound : float
        In the metric's unit.
    kind : str
        ``"specification"`` or ``"envelope"``.
    """

    index: int
    metric: str
    op: str
    bound: float
    kind: str

    @property
    def binary(self) -> bool:
        """True for a 0-or-1 metric (``crashed``, ``completion``)."""
        return self.metric in _BINARY

    @property
    def scale(self) -> float:
        """One unit of violation: ``|bound|``, or 1 for a zero bound (as :func:`tuners.constraints.violation`)."""
        return abs(self.bound) if self.bound != 0.0 else 1.0

    def metric_values(self, values: np.ndarray) -> np.ndarray:
        """The metric from the column's constraint values."""
        return values + self.bound if self.op == "<=" else self.bound - values

    # The probability-of-feasibility model of ``bo`` (tuners.gp.feasibility).

    def threshold(self) -> float | None:
        """The bound as ``bo``'s feasibility model sees it (``log1p``, or 0.5 for a 0-or-1 metric).

        None for a bound a 0-or-1 metric always or never meets.
        """
        if self.binary:
            binding = (0.0 <= self.bound < 1.0) if self.op == "<=" else (0.0 < self.bound <= 1.0)
            return 0.5 if binding else None
        return math.log1p(max(self.bound, 0.0))

    # The certified-set models of ``safe-bo`` (tuners.gp.safe_set).

    @property
    def log(self) -> bool:
        """True if ``safe-bo``'s model sees ``log(1 + metric)`` (a ``<=`` bound >= 0 on a non-negative metric)."""
        return self.op == "<=" and self.bound >= 0 and self.metric in METRICS and not self.binary

    @property
    def key(self) -> tuple[str, bool, str]:
        """Columns with the same key share one ``safe-bo`` model."""
        return (self.metric, self.log, self.op)

    @property
    def crash(self) -> bool:
        """A crash column: not modelled, a crashed row is unsafe data for every model."""
        return self.metric == "crashed"

    def to_model(self, values: np.ndarray) -> np.ndarray:
        """``safe-bo``'s transformed metric of told ``values`` (value <= 0 met); NaN and +inf give +inf."""
        v = np.asarray(values, dtype=float)
        metric = v + self.bound if self.op == "<=" else self.bound - v
        with np.errstate(invalid="ignore"):
            t = np.log1p(np.maximum(metric, 0.0)) if self.log else (metric if self.op == "<=" else -metric)
        return np.where(np.isfinite(v), t, np.inf)

    @property
    def t_bound(self) -> float:
        """The bound in ``safe-bo``'s transformed units: met iff the transformed metric is <= it."""
        if self.log:
            return math.log1p(self.bound)
        return self.bound if self.op == "<=" else -self.bound


def parse_columns(names: Sequence[str] | None, kinds: Sequence[str] | None, m: int | None = None) -> tuple[Column, ...]:
    """The :class:`Column` of each told column.

    Parameters
    ----------
    names : sequence of str or None
        The stage's ``constraint_names`` (``"metric<=bound"``). A name that is not a constraint,
        a missing name or no names at all gives a raw ``c<j> <= 0`` column.
    kinds : sequence of str or None
        Each column's kind; missing kinds are ``"envelope"`` (a safety constraint).
    m : int, optional
        The number of told columns (default: ``len(names)``).
    """
    names = list(names) if names is not None else []
    kinds = list(kinds) if kinds is not None else []
    count = len(names) if m is None else int(m)
    cols = []
    for j in range(count):
        kind = str(kinds[j]) if j < len(kinds) else "envelope"
        try:
            c = as_specification([names[j]]).constraints[0]
            metric, op, bound = c.metric, c.op, float(c.bound)
        except (IndexError, TypeError, ValueError):
            metric, op, bound = f"c{j}", "<=", 0.0
        cols.append(Column(index=j, metric=metric, op=op, bound=bound, kind=kind))
    return tuple(cols)
