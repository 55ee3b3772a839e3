"""Worker pools: stopping a pool's processes now, written once for the runner, the grid and the studies."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

__all__ = ["terminate_workers"]


def terminate_workers(pool: ProcessPoolExecutor, *, join_s: float = 10.0) -> None:
    """Stop ``pool``'s worker processes now, without waiting for the work they are running.

    An interrupted run (Ctrl-C, SIGTERM) must not wait for its stages in flight: their results are
    lost, which is what the run's resume accounts for. Python 3.14 has
    ``ProcessPoolExecutor.terminate_workers``; before it, the pool's process table (a stdlib detail,
    read without assuming it exists) is the only way in.

    Parameters
    ----------
    pool : ProcessPoolExecutor
        The pool; it may already be shut down.
    join_s : float, default 10.0
        How long to wait for each terminated process to exit, s; a process still alive then (one
        that ignores SIGTERM, e.g. by a disposition inherited from its parent) is killed.
    """
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:  # pragma: no cover - newer Python
        terminate()
        return
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for proc in procs:
        try:
            if proc.is_alive():
                proc.terminate()
        except (OSError, AttributeError, ValueError):  # pragma: no cover - already gone
            pass
    for proc in procs:
        try:
            proc.join(join_s)
            if proc.is_alive():
                proc.kill()
                proc.join(join_s)
        except (OSError, AttributeError, ValueError):  # pragma: no cover - already gone
            pass
