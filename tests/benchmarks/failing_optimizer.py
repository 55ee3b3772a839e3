"""User optimiser factories for the benchmark tests (imported as ``tests.benchmarks.failing_optimizer:...``).

``Factory`` builds an optimiser whose ``ask`` always raises. ``Flaky`` does the same only while
the file named by the environment variable ``UUV_BENCH_TEST_FAIL_FILE`` exists, and otherwise
behaves as uniform random search, so a test can make a run fail, then let its retry succeed.
"""

from __future__ import annotations

import os

import numpy as np

MESSAGE = "deliberate failure in ask (tests.benchmarks.failing_optimizer)"
FLAG_VAR = "UUV_BENCH_TEST_FAIL_FILE"


class DeliberateError(RuntimeError):
    """The error the failing optimisers raise."""


class Factory:
    """``factory(*, context, seed, **options)``: constructs fine, raises on the first ``ask``."""

    def __init__(self, *, context, seed: int, **options) -> None:
        self._dim = int(context.dim)

    def ask(self, n: int) -> np.ndarray:
        raise DeliberateError(MESSAGE)

    def observe(self, x, cost, log_cost) -> None:  # pragma: no cover - no initial points here
        pass

    def tell(self, x, cost, log_cost) -> None:  # pragma: no cover - never reached
        pass

    def close(self) -> None:
        pass


class Dies:
    """Kills its process in ``ask`` (as a segfault would): the pool breaks, the run is recorded as failed."""

    def __init__(self, *, context, seed: int, **options) -> None:
        pass

    def ask(self, n: int) -> np.ndarray:
        os._exit(3)

    def observe(self, x, cost, log_cost) -> None:  # pragma: no cover - no initial points here
        pass

    def tell(self, x, cost, log_cost) -> None:  # pragma: no cover - never reached
        pass

    def close(self) -> None:  # pragma: no cover - never reached
        pass


class Flaky:
    """Fails in ``ask`` while the flag file exists, random search otherwise."""

    def __init__(self, *, context, seed: int, **options) -> None:
        self._dim = int(context.dim)
        self._rng = np.random.default_rng(seed)

    def ask(self, n: int) -> np.ndarray:
        flag = os.environ.get(FLAG_VAR)
        if flag and os.path.exists(flag):
            raise DeliberateError(MESSAGE)
        return self._rng.random((int(n), self._dim))

    def observe(self, x, cost, log_cost) -> None:  # pragma: no cover - no initial points here
        pass

    def tell(self, x, cost, log_cost) -> None:
        pass

    def close(self) -> None:
        pass
