"""A test optimiser factory (``tests.tuners.pausing_optimizer:PausingCMAES``) that lets a test interrupt a stage on cue.

``PausingCMAES`` is the ``cmaes`` backend, delegated to call for call, so a run with it follows
cmaes's own trajectory. Only when the environment variables :data:`STAGE_VAR` and :data:`FILE_VAR`
are both set does the first ``ask`` of the stage named by :data:`STAGE_VAR` create the file named
by :data:`FILE_VAR` and then wait for a signal (SIGINT or SIGTERM reach the main thread during
``time.sleep``). A test waits for the file, sends the signal, and knows the stage was running.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

import tuners

#: Name of the stage whose first ``ask`` pauses.
STAGE_VAR = "UUV_TUNE_TEST_PAUSE_STAGE"
#: Path of the file created when the pause begins.
FILE_VAR = "UUV_TUNE_TEST_PAUSE_FILE"
#: Longest pause, s: a signal that never comes fails the run instead of hanging it.
MAX_PAUSE_S = 600.0


class PausingCMAES:
    """``cmaes`` with an optional pause on the first ``ask`` of one stage (see the module docstring)."""

    def __init__(self, *, context: Any, seed: int, **options: Any) -> None:
        self._inner = tuners.make_optimizer("cmaes", context=context, seed=seed, **options)
        stage = getattr(getattr(context, "stage", None), "name", None)
        self._pause = bool(os.environ.get(FILE_VAR)) and stage is not None and stage == os.environ.get(STAGE_VAR)

    def ask(self, n: int) -> np.ndarray:
        if self._pause:
            self._pause = False
            Path(os.environ[FILE_VAR]).touch()
            t0 = time.monotonic()
            while time.monotonic() - t0 < MAX_PAUSE_S:
                time.sleep(0.01)
            raise RuntimeError(f"PausingCMAES: no signal within {MAX_PAUSE_S} s")
        return self._inner.ask(n)

    def tell(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray) -> None:
        self._inner.tell(x, cost, log_cost)

    def observe(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray) -> None:
        self._inner.observe(x, cost, log_cost)

    def close(self) -> None:
        close = getattr(self._inner, "close", None)
        if close is not None:
            close()

    def __getattr__(self, name: str) -> Any:  # e.g. the backend's stats
        if name == "_inner":
            raise AttributeError(name)
        return getattr(self._inner, name)
