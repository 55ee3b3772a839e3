"""Shared fixtures of the test suite (the recorded Simulink runs and a few helpers), and the CI rule
that a missing optional dependency fails a test instead of skipping it.

With ``UUV_REQUIRE_EXTRAS=1`` (set by ``make test`` and so by CI's ``.ci/run``), every skip raised by
a failed optional import (``pytest.importorskip``: a module that does not import, or one older than
the version asked for) becomes a failure, at collection (a module-level ``importorskip``), in a
fixture or in a test. Other skips (a platform, an unusable numba cache) stay skips. Without the
variable, a developer's ``pytest`` skips the tests of the extras they have not installed.
"""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from benchmarks.studies.fidelity_errors import full_gains, recorded_costs  # noqa: F401 - shared with the fidelity tests

# A suite started in the background (`nohup`, `cmd &` in a script) inherits SIGINT ignored, and so would
# every process it starts, where Python then installs no KeyboardInterrupt: the Ctrl-C tests would wait
# for an interruption that cannot come. The test process takes Python's own handler instead; a caught
# signal is reset to the default at exec, so the processes the tests start get Ctrl-C as a terminal's do.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

pytest_plugins = ("pytester",)  # tests/test_require_extras.py runs pytest on small test files

DATA = Path(__file__).parent / "data"

REQUIRE_EXTRAS = "UUV_REQUIRE_EXTRAS"
# The reasons pytest.importorskip gives (pytest 8, 9): the import failed, or the version is too old.
_IMPORT_SKIP_MARKERS = ("could not import ", ", required is: ")


def _extras_required() -> bool:
    return os.environ.get(REQUIRE_EXTRAS, "").strip() not in ("", "0")


def _import_skip_reason(report: pytest.CollectReport | pytest.TestReport) -> str | None:
    """The reason of a skip raised by a failed optional import, or None for any other outcome."""
    if not report.skipped or hasattr(report, "wasxfail") or not isinstance(report.longrepr, tuple):
        return None
    reason = str(report.longrepr[2])
    return reason if any(m in reason for m in _IMPORT_SKIP_MARKERS) else None


def _fail(report: pytest.CollectReport | pytest.TestReport, reason: str) -> None:
    reason = reason.removeprefix("Skipped: ")
    report.outcome = "failed"
    report.longrepr = (
        f"Missing optional dependency: {reason}\n"
        f"{REQUIRE_EXTRAS}=1 fails this instead of skipping it: install the extras as `make test` does."
    )


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(collector: pytest.Collector) -> Iterator[None]:
    report = yield
    reason = _import_skip_reason(report) if _extras_required() else None
    if reason is not None:
        _fail(report, reason)
    return report


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[None]:
    report = yield
    reason = _import_skip_reason(report) if _extras_required() else None
    if reason is not None:
        _fail(report, reason)
    return report


def pytest_sessionstart(session: pytest.Session) -> None:
    """In pytest-xdist's controller, compile the episode kernels once before the workers start.

    Without it each worker compiled every kernel it met on an empty numba cache (a fresh clone,
    CI): the same minutes of compiling twice, on the two cores the tests run on. The workers then
    load the kernels from the cache (tests/kernel_cache.py). xdist starts its workers in its own
    ``pytest_sessionstart``, which runs last.
    """
    if not session.config.pluginmanager.has_plugin("dsession"):
        return  # not distributing: one process compiles what it needs anyway
    from tests.kernel_cache import warm

    wall, errors = warm()
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line(f"numba kernel cache warmed in {wall:.0f} s" + (" (failed: the workers compile)" if errors else ""))
        for err in errors:
            reporter.write_line(err)


@pytest.fixture
def cached_kernels() -> None:
    """Compile (or load) both episode kernels into numba's on-disk cache, or skip the test.

    The call-order dependence of ``simulate_batch`` only shows when a fresh process loads the
    cached batch kernel, so the tests of it need a usable cache.
    """
    import numba

    import uuv_envs
    from uuv_envs import MANUAL_GAINS, StepTask, simulate, simulate_batch

    simulate_batch(np.tile(MANUAL_GAINS, (2, 1)), StepTask(dof="yaw"))
    simulate(MANUAL_GAINS, StepTask(dof="yaw"))
    # numba caches next to the kernel's source (any module of the package) or under NUMBA_CACHE_DIR
    roots = [Path(uuv_envs.__file__).parent]
    if numba.config.CACHE_DIR:
        roots.append(Path(numba.config.CACHE_DIR))
    if not any(any(root.rglob("*batch*.nbi")) for root in roots if root.is_dir()):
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
