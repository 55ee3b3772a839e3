"""Run a grid of specs through a local process pool or a Dask cluster, resumably."""

from __future__ import annotations

import multiprocessing as mp
import signal
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from benchmarks.grid import RunSpec, run_one
from benchmarks.store import RecordStore
from tuners.pools import terminate_workers
from tuners.runner import single_thread_env, worker_init

__all__ = ["pending", "run_grid", "connect_scheduler"]


def _run_in_worker(spec: RunSpec) -> dict[str, Any]:
    worker_init()
    return run_one(spec)


def _pool_worker_init() -> None:
    """Initialiser of a local pool worker: one thread each, and Ctrl-C left to the coordinator.

    A terminal's Ctrl-C reaches the whole process group; the coordinator handles it and
    terminates the workers, so a worker must not die of it half way through writing a result.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    worker_init()


def _crashed_record(spec: RunSpec, exc: BaseException) -> dict[str, Any]:
    return {
        "key": spec.key,
        "spec": spec.to_dict(),
        "status": "failed",
        "error": f"worker process died: {type(exc).__name__}: {exc}",
        "traceback": "",
    }


def pending(
    specs: Sequence[RunSpec],
    store: RecordStore,
    *,
    retry_failed: bool = True,
    statuses: dict[str, str] | None = None,
) -> list[RunSpec]:
    """The specs without a finished record (failed ones too, if ``retry_failed``).

    ``statuses`` (key -> ``'ok'``/``'failed'``, e.g. from :meth:`RecordStore.scan`) saves
    reading the records again; a damaged record counts as no record.
    """
    out = []
    for s in specs:
        st = statuses.get(s.key) if statuses is not None else store.status(s.key)
        if st == "ok" or (st == "failed" and not retry_failed):
            continue
        out.append(s)
    return out


def connect_scheduler(address: str, timeout_s: float = 10.0):
    """A ``dask.distributed.Client`` for ``address``; raises ValueError if unreachable."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise ValueError(
            f"--scheduler {address!r} needs the 'dask' extra: pip install 'uuv-tune[dask]'."
        ) from None
    import re

    if not isinstance(address, str) or not re.fullmatch(r"(tcp|tls|inproc|ucx)://[^\s:/]+(:\d{1,5})?", address):
        raise ValueError(f"--scheduler must be an address like tcp://HOST:PORT. Got {address!r} instead.")
    try:
        return Client(address, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise ValueError(f"--scheduler {address!r} is not reachable: {exc}") from None


def run_grid(
    specs: Sequence[RunSpec],
    store: RecordStore,
    *,
    workers: int = 1,
    client: Any = None,
    on_record: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every spec, writing each record as soon as it finishes; returns the new records.

    With ``client`` (a Dask client) the runs go to the cluster; otherwise to a local pool of
    ``workers`` spawned processes (``workers=1`` runs in this process). Records are written by
    this (the coordinating) process only, atomically, so a kill at any moment loses at most the
    runs in flight and never leaves a partial record.
    """
    done: list[dict[str, Any]] = []

    def finish(rec: dict[str, Any]) -> None:
        store.write(rec)
        done.append(rec)
        if on_record is not None:
            on_record(rec)

    if not specs:
        return done
    if client is not None:
        from dask.distributed import as_completed

        futures = [client.submit(_run_in_worker, s, key=f"uuv-bench-{s.key}", pure=False) for s in specs]
        try:
            for fut in as_completed(futures):
                finish(fut.result())
        except BaseException:  # Ctrl-C or SIGTERM: stop the cluster's work on this grid
            client.cancel(futures)
            raise
        return done
    if workers <= 1:
        for s in specs:
            finish(run_one(s))
        return done
    ctx = mp.get_context("spawn")
    queue = list(specs)
    with single_thread_env():  # the pool spawns its workers lazily: they inherit this
        while queue:
            # a worker that dies (os._exit, a segfault) breaks the pool: its runs are recorded
            # as failed and a fresh pool takes the rest of the queue
            pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_pool_worker_init)
            try:
                running: dict = {}
                broken = False
                while (queue and not broken) or running:
                    while queue and not broken and len(running) < workers:
                        s = queue.pop(0)
                        try:
                            running[pool.submit(run_one, s)] = s
                        except BrokenProcessPool:  # a worker died before its future said so
                            queue.insert(0, s)  # not run yet: the fresh pool takes it
                            broken = True
                    finished, _ = wait(running, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        s = running.pop(fut)
                        try:
                            finish(fut.result())
                        except BrokenProcessPool as exc:
                            broken = True
                            finish(_crashed_record(s, exc))
            except BaseException:  # Ctrl-C or SIGTERM: the runs in flight are lost, not waited for
                terminate_workers(pool)
                pool.shutdown(wait=True, cancel_futures=True)
                raise
            pool.shutdown(wait=True)
    return done
