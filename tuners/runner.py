"""Run a whole plan: stages in dependency order (concurrently where allowed), then the closing tests.

The closing tests fly the final and the manual gains on the square: once on the nominal plant
(the paper's performance table) and, when asked, over a held-out scenario set
(:mod:`tuners.closing`).
"""

from __future__ import annotations

import math
import os
import signal
import time
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any

import numpy as np

from tuners.catalogue import get_plan
from tuners.checkpoint import StageStore, stage_fingerprint
from tuners.closing import check_closing_scenarios, closing_evaluation, closing_over_scenarios
from tuners.loop import run_stage
from tuners.optimizer import check_optimizer_name, check_options
from tuners.plan_model import Plan, Stage, check_plan
from tuners.pools import terminate_workers
from tuners.results import ClosingEvaluation, PlanResult, ScenarioClosing, StageResult
from uuv_envs.gains import loop_slice

__all__ = ["run_plan", "closing_evaluation", "assemble_gains", "single_thread_env", "worker_init"]

_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


@contextmanager
def single_thread_env():
    """Environment for worker processes: one thread each for numba, BLAS and torch."""
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    os.environ.update({k: "1" for k in _THREAD_VARS})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def worker_init() -> None:
    """Initialiser of a worker process: one thread for numba, BLAS and torch, for its whole life."""
    import numba
    from threadpoolctl import threadpool_limits

    os.environ.update({k: "1" for k in _THREAD_VARS})
    numba.set_num_threads(1)
    threadpool_limits(limits=1)
    try:  # torch, if the RL extra is installed
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


def _stage_worker_init() -> None:
    """Initialiser of run_plan's workers: :func:`worker_init`, and SIGINT left to the parent.

    A terminal's Ctrl-C reaches every process of the group; the parent ends the workers itself
    (see :func:`_pool_closer`), so they ignore it rather than print tracebacks of their own.
    """
    worker_init()
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def _pool_closer():
    """Yields ``register(pool) -> pool``; shuts the registered pools down on exit.

    On an exception (a KeyboardInterrupt included) the workers are terminated first, so that
    the exit does not wait for the stages they are running.
    """
    pools: list[ProcessPoolExecutor] = []

    def register(pool: ProcessPoolExecutor) -> ProcessPoolExecutor:
        pools.append(pool)
        return pool

    try:
        yield register
    except BaseException:
        for p in pools:
            terminate_workers(p)
            p.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        for p in pools:
            p.shutdown(cancel_futures=True)


def _inherited(stage: Stage, done: Mapping[str, StageResult]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for dep in stage.inherit:
        r = done[dep]
        full = np.asarray(r.full_gains)
        for loop in r.loops:
            out[loop] = full[loop_slice(loop)]
    return out


def assemble_gains(plan: Plan, results: Mapping[str, StageResult]) -> np.ndarray:
    """The final 18 gains: each stage's best gains in the loops it tuned, later stages last.

    Loops no stage tuned keep the first stage's base gains.
    """
    g = np.array(plan.stages[0].base_gains, dtype=float)
    for st in plan.stages:
        full = np.asarray(results[st.name].full_gains)
        for loop in st.loops:
            g[loop_slice(loop)] = full[loop_slice(loop)]
    return g


def run_plan(
    plan: Plan | str,
    optimizer: str = "gp-bo",
    *,
    seed: int = 0,
    workers: int = 1,
    options: Mapping[str, Any] | None = None,
    progress: bool = False,
    closing_cap_s: float | None = 300.0,
    checkpoint: str | Path | None = None,
    on_stage: Callable[[StageResult, bool], None] | None = None,
    closing_scenarios: str | None = None,
    closing_n: int | None = None,
    closing_seed: int | None = None,
) -> PlanResult:
    """Run every stage of ``plan`` with ``optimizer`` and evaluate the final gains.

    Parameters
    ----------
    plan : Plan or str
        A plan, a built-in plan name (``'paper-staged'``, ``'paper-simultaneous'``) or a TOML path.
    optimizer : str
        A backend name (:func:`tuners.optimizer_names`: ``'gp-bo'``, ``'bo'``, ``'tpe'``, ``'cmaes'``,
        ``'random'``, ``'rl'``, ``'optuna:<Sampler>'``, ...) or a user's ``'module:attribute'``.
    seed : int
        Run seed (each stage derives its own, see :func:`tuners.loop.stage_seed`).
    workers : int
        Processes for stages that do not depend on each other (the three attitude stages, then
        the three position stages of ``paper-staged``); each worker runs one thread. The result
        is identical to ``workers=1``.
    options : mapping, optional
        Keyword options of the backend.
    progress : bool
        tqdm bars per stage.
    closing_cap_s : float or None
        Cap of the closing square evaluation of the final gains and of the manual gains;
        None skips it.
    checkpoint : path, optional
        A run folder: each stage is written to ``<checkpoint>/stages/<stage>.json`` as soon as
        it finishes, and a stage already stored there by the same definition, optimiser,
        options, seed and inherited gains is loaded instead of run (:mod:`tuners.checkpoint`).
        An interrupted run called again resumes, with the result of an uninterrupted run.
    on_stage : callable, optional
        Called as ``on_stage(result, resumed)`` for every stage when it is done (``resumed``:
        loaded from ``checkpoint``).
    closing_scenarios : str, optional
        A scenario set name (:data:`uuv_envs.scenarios.SET_NAMES`, e.g. ``'all'``): the final and
        the manual gains are also flown on the square over ``closing_n`` scenarios of it, sampled
        with ``closing_seed``, in one batched call each (:func:`tuners.closing.closing_over_scenarios`),
        into :attr:`PlanResult.scenario_closing`. None (default): no scenario closing. The cap
        is ``closing_cap_s`` (300 s when that is None).
    closing_n : int, optional
        Held-out scenarios (default 200); only with ``closing_scenarios``.
    closing_seed : int, optional
        Their sampling seed (default 1000, not the training seed 0 of the robust plans); only
        with ``closing_scenarios``.

    Returns
    -------
    PlanResult

    Raises
    ------
    TypeError, ValueError
        For bad arguments, bad backend options (:func:`tuners.optimizer.check_options`) or
        stage environments that cannot be built (:func:`tuners.plans.check_plan`), before any
        stage runs.
    """
    if isinstance(plan, str):
        plan = get_plan(plan)
    if not isinstance(plan, Plan):
        raise TypeError(f"The 'plan' parameter of run_plan must be a Plan or a plan name. Got {plan!r} instead.")
    check_optimizer_name(optimizer)
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"The 'workers' parameter of run_plan must be an int >= 1. Got {workers!r} instead.")
    if closing_cap_s is not None and not (math.isfinite(closing_cap_s) and closing_cap_s > 0):
        raise ValueError(f"The 'closing_cap_s' parameter of run_plan must be a float > 0 or None. Got {closing_cap_s!r} instead.")
    heldout = check_closing_scenarios(closing_scenarios, closing_n, closing_seed, "run_plan")
    options = dict(options or {})
    check_options(optimizer, options)
    check_plan(plan)
    t0 = time.perf_counter()
    done: dict[str, StageResult] = {}
    store = StageStore(checkpoint) if checkpoint is not None else None
    pool = None

    def finish(st: Stage, result: StageResult, fingerprint: str, resumed: bool) -> None:
        if store is not None and not resumed:
            store.save(result, fingerprint)
        done[st.name] = result
        if on_stage is not None:
            on_stage(result, resumed)

    # worker processes start lazily (at submit) and must inherit one-thread settings
    with single_thread_env() if workers > 1 else nullcontext(), _pool_closer() as closer:
        for wave in plan.waves():
            todo: list[tuple[Stage, dict[str, np.ndarray], str]] = []
            for st in wave:
                inherited = _inherited(st, done)
                fp = stage_fingerprint(st, optimizer, seed, options, inherited)
                stored = store.load(st.name, fp) if store is not None else None
                if stored is not None:
                    finish(st, stored, fp, True)
                else:
                    todo.append((st, inherited, fp))
            if workers > 1 and len(todo) > 1:
                if pool is None:
                    import multiprocessing as mp

                    pool = closer(
                        ProcessPoolExecutor(
                            max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_stage_worker_init
                        )
                    )
                running = {
                    pool.submit(
                        run_stage, st, optimizer, seed=seed, inherited=inh, options=options, progress=progress, position=i
                    ): (st, fp)
                    for i, (st, inh, fp) in enumerate(todo)
                }
                while running:  # each stage is stored as soon as it finishes
                    finished, _ = wait(running, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        st, fp = running.pop(fut)
                        finish(st, fut.result(), fp, False)
            else:
                for st, inh, fp in todo:
                    r = run_stage(st, optimizer, seed=seed, inherited=inh, options=options, progress=progress)
                    finish(st, r, fp, False)
    final = assemble_gains(plan, done)
    vehicle = plan.vehicle_spec
    manual = plan.vehicle.manual()
    closing: tuple[ClosingEvaluation, ...] = ()
    if closing_cap_s is not None:
        closing = (
            closing_evaluation(final, "tuned", cap_s=closing_cap_s, vehicle=vehicle),
            closing_evaluation(manual, "manual", cap_s=closing_cap_s, vehicle=vehicle),
        )
    scenario_closing: tuple[ScenarioClosing, ...] | None = None
    if heldout is not None:
        cap = 300.0 if closing_cap_s is None else closing_cap_s
        scenario_closing = tuple(
            closing_over_scenarios(g, heldout["name"], heldout["n"], heldout["seed"], cap_s=cap, label=label,
                                   vehicle=vehicle)
            for g, label in ((final, "tuned"), (manual, "manual"))
        )
    return PlanResult(
        plan=plan.name,
        optimizer=optimizer,
        seed=int(seed),
        stages=tuple(done[s.name] for s in plan.stages),
        final_gains=tuple(float(v) for v in final),
        closing=closing,
        wall_time_s=time.perf_counter() - t0,
        options=options,
        scenario_closing=scenario_closing,
        vehicle=plan.vehicle.name,
    )
