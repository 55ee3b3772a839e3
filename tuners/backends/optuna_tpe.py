"""Optuna's TPE sampler through ``study.ask()`` / ``study.tell()`` (Optuna 5 defaults)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["TPE"]


class TPE:
    """Tree-structured Parzen estimator, :class:`optuna.samplers.TPESampler`.

    Optuna 5 defaults (multivariate, constant liar, 10 random start-up trials). TPE ranks the
    observations, so it is told ``log_cost`` (same ranking as the cost, numerically tame for
    the square task's 1e43-scale eTxIAE).

    Parameters
    ----------
    context : OptimizerContext
    seed : int
    batch_size : int
        Points per ask (>1 uses the constant liar for the pending ones); 1 by default.
    **sampler_options
        Passed to ``TPESampler``.
    """

    def __init__(self, *, context, seed: int, batch_size: int = 1, **sampler_options: Any) -> None:
        import optuna
        from optuna.distributions import FloatDistribution

        if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
            raise ValueError(f"The 'batch_size' option of TPE must be an int >= 1. Got {batch_size!r} instead.")
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self._optuna = optuna
        self._names = list(context.space.names)
        self._dists = {n: FloatDistribution(0.0, 1.0) for n in self._names}
        sampler = optuna.samplers.TPESampler(seed=seed, **sampler_options)
        self.study = optuna.create_study(direction="minimize", sampler=sampler)
        self._batch = batch_size
        self._pending: list = []

    def ask(self, n: int) -> np.ndarray:
        trials = [self.study.ask(self._dists) for _ in range(min(int(n), self._batch))]
        self._pending.extend(trials)
        return np.array([[t.params[k] for k in self._names] for t in trials])

    def tell(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray) -> None:
        for v in log_cost:
            self.study.tell(self._pending.pop(0), float(v))

    def observe(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray) -> None:
        """Add points evaluated outside the sampler (a stage's initial points)."""
        for row, v in zip(np.clip(x, 0, 1), log_cost):
            params = dict(zip(self._names, map(float, row)))
            self.study.add_trial(self._optuna.trial.create_trial(params=params, distributions=self._dists, value=float(v)))

    def close(self) -> None:
        from optuna.trial import TrialState

        for t in self._pending:  # asked but cut off by the threshold stop
            self.study.tell(t, state=TrialState.FAIL)
        self._pending.clear()
