"""OptunaHub benchmark package: PID tuning of an underwater vehicle's six loops (the uuv-tune benchmark).

``Problem(instance_id)`` is one instance of :data:`tuners.problems.INSTANCES`: a stage of the
paper's plans (Ares-Milian et al., ECC 2025) on VITA-1 or the BlueROV2 Heavy, nominal or
robust, with or without a specification. The objective is the log cost (minimise); a
constrained instance sets its specification's values on each trial (``<= 0`` met).
"""

from __future__ import annotations

from typing import Any

import optuna

from optunahub.benchmarks import BaseProblem
from tuners.problems import INSTANCES, get

__all__ = ["Problem", "INSTANCES"]


class Problem(BaseProblem):
    """A tuning instance as an OptunaHub problem.

    Parameters
    ----------
    instance_id : str
        One of ``INSTANCES`` (``"vita1/paper-staged/roll"``, ``"vita1/paper-simultaneous-progress/square"``, ...).
    seed : int
        Seeds the sensor noise of a robust instance.
    """

    def __init__(self, instance_id: str, seed: int = 0) -> None:
        self.instance = get(instance_id)
        self.function = self.instance.function(seed)
        box = self.instance.bounds
        self._space = {
            name: optuna.distributions.FloatDistribution(float(lo), float(hi))
            for name, (lo, hi) in zip(self.instance.names, box)
        }

    @property
    def search_space(self) -> dict[str, optuna.distributions.BaseDistribution]:
        """Each gain (``kp_roll``, ``ki_roll``, ...) over its box, physical units."""
        return dict(self._space)

    @property
    def directions(self) -> list[optuna.study.StudyDirection]:
        """One objective, minimised."""
        return [optuna.study.StudyDirection.MINIMIZE]

    def _x(self, params: dict[str, Any]) -> list[float]:
        if not isinstance(params, dict):
            raise TypeError(f"The 'params' parameter of Problem.evaluate must be a dict of gains. Got {params!r} instead.")
        names = self.instance.names
        missing = [n for n in names if n not in params]
        extra = [k for k in params if k not in self._space]
        if missing or extra:
            raise ValueError(
                f"The 'params' parameter of Problem({self.instance.id!r}) must hold exactly the gains {list(names)}. "
                f"Got {sorted(params)!r} instead (missing {missing}, unknown {extra})."
            )
        return [params[n] for n in names]

    def evaluate(self, params: dict[str, Any]) -> float:
        """The log cost of the gains ``params``."""
        return self.function(self._x(params))

    def evaluate_constraints(self, params: dict[str, Any]) -> dict[str, float]:
        """The specification's values of ``params`` (``<= 0`` met); empty for an unconstrained instance.

        The flight is flown once for the pair of calls Optuna makes (constraints, then objective).
        """
        if not self.instance.constraint_names:
            return {}
        return self.function.evaluate(self._x(params)).constraints

    @property
    def target(self) -> float | None:
        """The log of the paper's stop threshold, where the objective is its cost; else None."""
        return self.instance.target
