"""The one loop every optimiser runs through: budget, threshold stop, timing and the record.

Backends only propose points (``ask``) and learn from results (``tell``); this loop maps their
unit-cube points to gains, evaluates them through the batched compiled kernel, keeps the
simulation time and the optimiser time apart, records every evaluation and stops exactly at
the budget or as soon as the best cost is strictly below the stage's threshold (SPEC 4.4).
"""

from __future__ import annotations

import math
import time
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from threadpoolctl import threadpool_limits

import uuv_envs  # noqa: F401  (registers the environments)
from tuners.optimizer import Optimizer, check_optimizer_name, load_factory, validate_options
from tuners.plans import Stage
from tuners.results import Evaluation, StageResult
from tuners.space import SearchSpace
from uuv_envs.envs import GainTuningEnv
from uuv_envs.gains import loop_slice
from uuv_envs.simulation import EpisodeBatch

__all__ = ["StageContext", "run_stage", "stage_seed"]


def stage_seed(seed: int, stage_name: str) -> int:
    """A 32-bit seed for one stage, derived from the run seed and the stage name.

    Stages get independent streams, and a stage's stream does not depend on which other
    stages run or in which order (so concurrent and sequential runs agree).
    """
    ss = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, zlib.crc32(stage_name.encode())])
    return int(ss.generate_state(1)[0])


@dataclass(frozen=True)
class StageContext:
    """A stage ready to run: its search space, its resolved base gains and its environment.

    Attributes
    ----------
    stage : Stage
    space : SearchSpace
        The box of the tuned gains (physical outside, unit cube for the optimiser).
    base_gains : ndarray, shape (18,)
        ``stage.base_gains`` with the inherited loops filled in.
    env : GainTuningEnv
        The environment that defines the task, the plant and the action-to-gains mapping.
    """

    stage: Stage
    space: SearchSpace
    base_gains: np.ndarray
    env: GainTuningEnv

    @classmethod
    def build(cls, stage: Stage, inherited: Mapping[str, np.ndarray] | None = None) -> StageContext:
        """Resolve ``stage`` with the gains of the loops it inherits (loop name -> [kp, ki, kd])."""
        base = np.array(stage.base_gains, dtype=float)
        for loop, g in (inherited or {}).items():
            base[loop_slice(loop)] = g
        env = gym.make(stage.env_id, loops=stage.loops, base_gains=base, **stage.env_kwargs).unwrapped
        space = SearchSpace.from_box(env.action_labels, stage.search_box, stage.search_scale)
        return cls(stage=stage, space=space, base_gains=env.base_gains, env=env)

    @property
    def dim(self) -> int:
        """Number of tuned gains."""
        return self.space.dim

    @property
    def budget(self) -> int:
        """Evaluation budget of the stage."""
        return self.stage.max_evaluations

    @property
    def observation(self) -> np.ndarray:
        """The environment's (constant) observation: the context gains."""
        return self.env.base_gains.copy()

    @property
    def log_reward(self) -> bool:
        """True if the environment's reward is ``-log_cost`` (square) rather than ``-cost``."""
        return bool(self.env.log_reward)

    def evaluate(self, gains: np.ndarray) -> EpisodeBatch:
        """Simulate tuned gains of shape (k, d) (physical units) in one batched call.

        Through the env's own :meth:`~uuv_envs.envs.GainTuningEnv.evaluate_gains`, so a stage's
        ``scenarios``, ``aggregate`` and ``objective`` (in ``env_kwargs``) are what it is tuned on;
        for a nominal env this is :func:`uuv_envs.simulate_batch` bit for bit.
        """
        full = np.tile(self.base_gains, (gains.shape[0], 1))
        full[:, self.stage.slots] = gains
        return self.env.evaluate_gains(full)


def _check_points(u: object, dim: int, name: str) -> np.ndarray:
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[1] != dim or u.shape[0] < 1:
        raise RuntimeError(f"Optimizer {name!r} asked for points of shape {u.shape}; the contract is (k >= 1, {dim}).")
    if not np.all(np.isfinite(u)) or u.min() < -1e-9 or u.max() > 1 + 1e-9:
        bad = u[~np.isfinite(u) | (u < 0) | (u > 1)][:3]
        raise RuntimeError(f"Optimizer {name!r} asked for points outside the unit cube: {bad}.")
    return np.clip(u, 0.0, 1.0)


def run_stage(
    stage: Stage,
    optimizer: str = "gp-bo",
    *,
    seed: int = 0,
    inherited: Mapping[str, np.ndarray] | None = None,
    options: Mapping[str, Any] | None = None,
    progress: bool = False,
    position: int = 0,
) -> StageResult:
    """Run one stage of a plan with one optimiser.

    Parameters
    ----------
    stage : Stage
    optimizer : str
        A backend name (``tuners.optimizer_names()``, or a ``'module:attribute'`` factory path).
    seed : int
        Run seed; the stage's own seed is :func:`stage_seed` of it.
    inherited : mapping, optional
        Loop name -> tuned ``[kp, ki, kd]`` for the loops the stage inherits.
    options : mapping, optional
        Keyword options of the backend.
    progress : bool
        Show a tqdm bar (evaluations and best cost).
    position : int
        tqdm bar position (for concurrent stages).

    Returns
    -------
    StageResult
        Every evaluation in order, the best gains and cost, the stop reason and the times.
    """
    name = check_optimizer_name(optimizer)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"The 'seed' parameter of run_stage must be an int >= 0. Got {seed!r} instead.")
    t_start = time.perf_counter()
    # the backend (and the libraries it loads) is imported before the environment is built and
    # before the thread limit below, so that the limit covers its libraries too
    factory = load_factory(name)
    options = dict(options or {})
    validate_options(factory, options, name)
    t_load = time.perf_counter() - t_start
    ctx = StageContext.build(stage, inherited)
    ctx.env.reset(seed=stage_seed(seed, stage.name))  # the scenarios' noise seeds follow the stage seed
    threshold = stage.cost_threshold
    budget = stage.max_evaluations
    sseed = stage_seed(seed, stage.name)
    evals: list[Evaluation] = []
    best = math.inf
    opt_time = t_load
    sim_time = 0.0
    stop_reason = "budget"
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=budget, desc=f"{stage.name:>6} [{name}]", position=position, leave=True, unit="eval")

    def record(u: np.ndarray, told: bool, opt: Optimizer, t_opt: float) -> bool:
        """Evaluate points u (unit cube); record them; True if the threshold was reached."""
        nonlocal best, sim_time, opt_time
        x = ctx.space.to_physical(u)
        batch = ctx.evaluate(x)
        sim_time += batch.wall_time_s
        cut = len(u)
        hit = False
        for i in range(len(u)):
            if threshold is not None and batch.cost[i] < threshold:
                cut, hit = i + 1, True
                break
        t0 = time.perf_counter()
        if told:
            opt.tell(u[:cut], batch.cost[:cut], batch.log_cost[:cut])
        else:
            observe = getattr(opt, "observe", None)
            if observe is not None:
                observe(u[:cut], batch.cost[:cut], batch.log_cost[:cut])
        t_opt += time.perf_counter() - t0
        opt_time += time.perf_counter() - t0
        for i in range(cut):
            evals.append(
                Evaluation(
                    index=len(evals),
                    gains=tuple(float(v) for v in x[i]),
                    cost=float(batch.cost[i]),
                    log_cost=float(batch.log_cost[i]),
                    crashed=bool(batch.crashed[i]),
                    completed=bool(batch.completed[i]),
                    sim_time_s=batch.wall_time_s / cut,
                    opt_time_s=t_opt / cut,
                )
            )
            best = min(best, float(batch.cost[i]))
        if bar is not None:
            bar.update(cut)
            bar.set_postfix(best=f"{best:.4g}", refresh=False)
        return hit

    # one BLAS thread: small matrices, and results that do not depend on the thread count
    t0 = time.perf_counter()
    with threadpool_limits(limits=1):
        opt = factory(context=ctx, seed=sseed, **options)
        opt_time += time.perf_counter() - t0
        try:
            hit = False
            if stage.initial_points:
                pts = ctx.space.to_unit(np.asarray(stage.initial_points)[: budget])
                hit = record(pts, False, opt, 0.0)
            while not hit and len(evals) < budget:
                t0 = time.perf_counter()
                u = opt.ask(budget - len(evals))
                t_ask = time.perf_counter() - t0
                opt_time += t_ask
                if u is None or len(u) == 0:
                    stop_reason = "optimizer"
                    break
                u = _check_points(u, ctx.dim, name)[: budget - len(evals)]
                hit = record(u, True, opt, t_ask)
            if hit:
                stop_reason = "threshold"
        finally:
            t0 = time.perf_counter()
            opt.close()
            opt_time += time.perf_counter() - t0
            if bar is not None:
                bar.close()

    costs = np.array([e.log_cost for e in evals])
    bi = int(np.argmin(costs)) if len(evals) else -1
    best_gains = evals[bi].gains if evals else tuple(ctx.base_gains[stage.slots])
    full = ctx.base_gains.copy()
    full[stage.slots] = best_gains
    best_cost = evals[bi].cost if evals else math.inf
    return StageResult(
        stage=stage.name,
        env_id=stage.env_id,
        loops=stage.loops,
        optimizer=name,
        seed=int(seed),
        evaluations=tuple(evals),
        best_index=bi,
        best_gains=tuple(best_gains),
        full_gains=tuple(float(v) for v in full),
        best_cost=float(best_cost),
        best_log_cost=float(evals[bi].log_cost) if evals else math.inf,
        cost_threshold=threshold,
        threshold_reached=bool(threshold is not None and best_cost < threshold),
        max_evaluations=budget,
        stop_reason=stop_reason,
        sim_time_s=sim_time,
        opt_time_s=opt_time,
        wall_time_s=time.perf_counter() - t_start,
    )
