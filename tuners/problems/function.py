"""An instance's objective, built: gains in, the log cost and the constraint values out.

:class:`Function` builds the instance's stage as the tuning loop builds it
(:class:`tuners.loop.StageContext`): the same environment, so the same cost path, bit for bit,
as ``uuv-tune`` running that stage. It adds what a harness needs and the loop owns itself: the
box check, an evaluation counter, and a one-entry cache so that a harness asking for the
constraints and then the objective of one point (OptunaHub does) flies it once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from uuv_envs.validation import as_gain_matrix, check_int

if TYPE_CHECKING:  # pragma: no cover
    from tuners.problems.instances import Instance

__all__ = ["Function", "Evaluation"]


@dataclass(frozen=True)
class Evaluation:
    """One evaluation of an instance.

    Attributes
    ----------
    value : float
        The objective: the natural log of the cost the plan's optimiser is told.
    cost : float
        The paper's cost of the flight (IAE or eTxIAE; with scenarios, their aggregate).
    constraints : dict of str to float
        The specification's values, ``<= 0`` met (empty without a specification).
    envelope : dict of str to float
        The vehicle's safety envelope's values, ``<= 0`` inside.
    """

    value: float
    cost: float
    constraints: dict[str, float]
    envelope: dict[str, float]

    @property
    def feasible(self) -> bool:
        """True if every constraint of the specification is met."""
        return all(v <= 0.0 for v in self.constraints.values())

    @property
    def safe(self) -> bool:
        """True if the flight stayed inside the vehicle's safety envelope."""
        return all(v <= 0.0 for v in self.envelope.values())


class Function:
    """The objective of an :class:`~tuners.problems.instances.Instance`, ready to call.

    Parameters
    ----------
    instance : Instance
    seed : int
        Seeds the sensor noise of a robust instance (each evaluation draws its scenarios' noise
        seeds from the environment's generator); a nominal instance ignores it.

    Examples
    --------
    >>> from tuners.problems import get
    >>> f = get("vita1/paper-staged/roll").function()
    >>> round(f([1.0, 0.1, 0.5]), 4) > 0
    True
    """

    def __init__(self, instance: Instance, *, seed: int = 0) -> None:
        from tuners.loop import StageContext

        seed = check_int(seed, "seed", "Function", low=0)
        self.instance = instance
        self._ctx = StageContext.build(instance.stage)
        self._ctx.env.reset(seed=seed)
        self._low, self._high = instance.bounds[:, 0], instance.bounds[:, 1]
        self._last: tuple[tuple[float, ...], Evaluation] | None = None
        #: evaluations flown so far (a repeated point served from the cache is not counted)
        self.evaluations = 0

    def _rows(self, x: object) -> np.ndarray:
        """``x`` as rows of gains inside the box, shape (k, d); a ValueError names a row outside it."""
        owner = f"the function of {self.instance.id!r}"
        rows = as_gain_matrix(x, self.instance.names, owner, name="x")
        out = (rows < self._low) | (rows > self._high)
        if np.any(out):
            i, j = np.argwhere(out)[0]
            raise ValueError(
                f"The 'x' parameter of {owner} must lie in its box; gain {self.instance.names[j]!r} of row {i} is "
                f"{float(rows[i, j])!r}, outside [{float(self._low[j])!r}, {float(self._high[j])!r}]."
            )
        return rows

    def evaluate_batch(self, x: object) -> list[Evaluation]:
        """Fly rows of gains (shape (k, d), the order of ``instance.names``) in one kernel call."""
        rows = self._rows(x)
        batch = self._ctx.evaluate(rows)
        self.evaluations += len(rows)
        spec, env = batch.constraints, batch.envelope
        return [
            Evaluation(
                value=float(batch.log_cost[i]),
                cost=float(batch.task_cost[i]),
                constraints={} if spec is None else dict(zip(self.instance.constraint_names, map(float, spec.values[i]))),
                envelope={} if env is None else env.row(i),
            )
            for i in range(len(rows))
        ]

    def evaluate(self, x: object) -> Evaluation:
        """Fly one gain set (length d); the same point asked twice in a row is flown once."""
        rows = self._rows(x)
        if rows.shape[0] != 1:
            raise ValueError(
                f"The 'x' parameter of Function.evaluate must be one gain set of length {self.instance.dimension}. "
                f"Got {rows.shape[0]} rows instead; use evaluate_batch."
            )
        key = tuple(float(v) for v in rows[0])
        if self._last is None or self._last[0] != key:
            self._last = (key, self.evaluate_batch(rows)[0])
        return self._last[1]

    def __call__(self, x: object) -> float:
        """The objective of one gain set (the log cost)."""
        return self.evaluate(x).value

    def close(self) -> None:
        """Release the environment."""
        self._ctx.env.close()

    def __repr__(self) -> str:
        return f"Function({self.instance.id!r}, evaluations={self.evaluations})"
