"""Shared fixtures of the uuv_envs test suite: the recorded Simulink runs and a few helpers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data"




def full_gains(run: dict) -> np.ndarray:
    """The (n, 18) gain vectors of a recorded run: base_gains with the tuned slots replaced."""
    base = np.asarray(run["base_gains"], dtype=float)
    mask = np.asarray(run["tuned_mask"], dtype=bool)
    g = np.tile(base, (len(run["evaluations"]), 1))
    g[:, mask] = np.array([e["gains"] for e in run["evaluations"]], dtype=float)
    return g


def recorded_costs(run: dict) -> np.ndarray:
    return np.array([e["cost"] for e in run["evaluations"]], dtype=float)


@pytest.fixture
def cached_kernels() -> None:
    """Compile (or load) both episode kernels into numba's on-disk cache, or skip the test.

    The call-order dependence of ``simulate_batch`` only shows when a fresh process loads the
    cached batch kernel, so the tests of it need a usable cache.
    """
    from uuv_envs import MANUAL_GAINS, StepTask, simulate, simulate_batch
    from uuv_envs import _kernel as K

    simulate_batch(np.tile(MANUAL_GAINS, (2, 1)), StepTask(dof="yaw"))
    simulate(MANUAL_GAINS, StepTask(dof="yaw"))
    path = K.run_batch.stats.cache_path
    if not path or not any(Path(path).glob("*run_batch*.nbi")):
        pytest.skip("numba's kernel cache is not available")


@pytest.fixture(scope="session")
def simulink_runs() -> list[dict]:
    """The runs of ``tests/data/simulink_runs.json`` (1,674 evaluations of the original model)."""
    with open(DATA / "simulink_runs.json") as fh:
        return json.load(fh)["runs"]


@pytest.fixture(scope="session")
def step_runs(simulink_runs) -> list[dict]:
    return [r for r in simulink_runs if r["task"] == "step"]


@pytest.fixture(scope="session")
def square_run(simulink_runs) -> dict:
    (run,) = [r for r in simulink_runs if r["task"] == "square"]
    return run
