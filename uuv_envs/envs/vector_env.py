"""Vector versions of the tuning environments: N gain sets, one batched kernel call."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from uuv_envs.validation import as_gain_array
from uuv_envs.envs.tuning_env import GainTuningEnv, UUVSquareEnv, UUVStepEnv
from uuv_envs.simulation import simulate_batch

__all__ = ["GainTuningVectorEnv", "UUVStepVectorEnv", "UUVSquareVectorEnv"]


class GainTuningVectorEnv(VectorEnv):
    """``num_envs`` copies of a one-step tuning environment, simulated in one batched call.

    ``step(actions)`` takes actions of shape ``(num_envs, d)``, runs every episode across cores
    (:func:`~uuv_envs.simulation.simulate_batch`) and returns the batched observations, rewards
    (``-cost`` or ``-log_cost``), ``terminated`` all True, ``truncated`` all False and an ``info``
    dict of arrays (with the usual ``"_key"`` masks). Results agree bit for bit with the single
    environment. Each step is a whole episode, so the autoreset mode is ``SAME_STEP``.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, template: GainTuningEnv, num_envs: int) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(
                f"The 'num_envs' parameter of {type(self).__name__} must be an int >= 1. Got {num_envs!r} instead."
            )
        self.template = template
        self.num_envs = int(num_envs)
        self.single_action_space = template.action_space
        self.single_observation_space = template.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.render_mode = None

    def _observations(self) -> np.ndarray:
        return np.tile(self.template.base_gains, (self.num_envs, 1))

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        """Reset all sub-environments; the observations are the constant contexts."""
        super().reset(seed=seed if not isinstance(seed, list) else seed[0])
        return self._observations(), {}

    def step(self, actions: object):
        """Simulate ``num_envs`` episodes, one per row of ``actions``."""
        t = self.template
        arr = np.array(actions, dtype=np.float64)
        d = t.action_space.shape[0]
        if arr.shape != (self.num_envs, d):
            raise ValueError(
                f"The 'actions' of {type(self).__name__} must be an array of shape ({self.num_envs}, {d}). "
                f"Got an array of shape {arr.shape} instead."
            )
        gains = np.stack([t.gains(as_gain_array(row, t.action_labels, f"{t._name} (row {i})")) for i, row in enumerate(arr)])
        b = simulate_batch(gains, t.task, t.plant, dt=t.dt)
        rewards = -b.log_cost if t._log_reward else -b.cost
        n = self.num_envs
        info: dict[str, Any] = {
            "cost": b.cost,
            "log_cost": b.log_cost,
            "completed": b.completed,
            "completion_time": b.completion_time_s,
            "crashed": b.crashed,
            "duration": b.duration_s,
            "thrust_effort": b.thrust_effort_ns,
            "path_iae": b.path_iae,
            "waypoints_reached": b.waypoints_reached,
            "switch_times": b.switch_times_s,
            "wall_time": np.full(n, b.wall_time_s / n),
            "gains": gains,
        }
        if b.step_metrics is not None:
            info.update(b.step_metrics)
        for key in list(info):
            info["_" + key] = np.ones(n, dtype=bool)
        return (
            self._observations(),
            rewards.astype(np.float64),
            np.ones(n, dtype=bool),
            np.zeros(n, dtype=bool),
            info,
        )


def UUVStepVectorEnv(num_envs: int = 1, **kwargs: Any) -> GainTuningVectorEnv:
    """Vector entry point of ``UUVStep-*``: the kwargs of :class:`UUVStepEnv`."""
    return GainTuningVectorEnv(UUVStepEnv(**kwargs), num_envs)


def UUVSquareVectorEnv(num_envs: int = 1, **kwargs: Any) -> GainTuningVectorEnv:
    """Vector entry point of ``UUVSquare``: the kwargs of :class:`UUVSquareEnv`."""
    return GainTuningVectorEnv(UUVSquareEnv(**kwargs), num_envs)
