"""Fill numba's on-disk cache with every episode-kernel signature the suite runs, before the workers start.

Each pytest-xdist worker is a process of its own: on an empty cache (a fresh clone, CI) each one
compiled every kernel it met, about 60-70 s of CPU per kernel and signature, and both workers
compiled the same ones, often at the same time. :func:`warm` compiles each of them once, in one
process per part at once (each kernel has cache files of its own, see
:mod:`uuv_envs.kernel.episode`), so that the workers only load them (about a second each).

The kernels are reached through the code that calls them in the suite (:func:`uuv_envs.simulate`,
:func:`uuv_envs.simulate_batch`, the ArduSub JSON bridge), so the compiled signatures are exactly
the ones the suite's episodes use. Run by ``tests/conftest.py`` in the xdist controller; by hand::

    python -m tests.kernel_cache plain measured bridge
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

__all__ = ["PARTS", "compile_part", "warm"]

#: What one warm-up process compiles: the plain episode kernels, those that model measurement noise
#: (:mod:`uuv_envs.kernel.episode`), and the JSON bridge's plant step (:mod:`uuv_envs.kernel.stepper`).
PARTS = ("plain", "measured", "bridge")

_ROOT = Path(__file__).resolve().parents[1]


def compile_part(part: str) -> None:
    """Compile (or load) the kernels of one of :data:`PARTS` in this process.

    For a kernel variant, a one-row batch compiles the batch kernel and, inside it, the episode
    kernel for the read-only inputs every call passes (:func:`uuv_envs.simulation.run_problem`);
    the single episode after it then runs that same compiled episode. A JSON bridge compiles its
    plant step when it is made.
    """
    import numpy as np

    from uuv_envs import MANUAL_GAINS, PlantConfig, StepTask, simulate, simulate_batch

    if part not in PARTS:
        raise ValueError(f"The 'part' parameter of compile_part must be one of {PARTS}. Got {part!r} instead.")
    if part == "bridge":
        from uuv_envs.ardusub.json_bridge import JsonBridge

        JsonBridge()
        return
    plant = PlantConfig(measurement_noise_std=(0.01,) * 6) if part == "measured" else PlantConfig()
    task = StepTask(dof="yaw", duration_s=1.0, t_step_s=0.5)
    simulate_batch(np.tile(MANUAL_GAINS, (1, 1)), task, plant)
    simulate(MANUAL_GAINS, task, plant)


def warm(parts: tuple[str, ...] = PARTS, timeout_s: float = 1800.0) -> tuple[float, list[str]]:
    """Compile ``parts`` into the on-disk cache, each in a process of its own, all at once.

    Returns the wall time, s, and the error output of each process that failed (empty if none):
    a failed warm-up costs only time, since the workers then compile what they need themselves.
    """
    t0 = time.perf_counter()
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "tests.kernel_cache", part],
            cwd=_ROOT,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for part in parts
    ]
    errors = []
    for part, proc in zip(parts, procs):
        try:
            _, err = proc.communicate(timeout=max(1.0, timeout_s - (time.perf_counter() - t0)))
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
            err = f"timed out after {timeout_s:g} s\n{err}"
        if proc.returncode != 0:
            errors.append(f"{part}: {err.strip()}")
    return time.perf_counter() - t0, errors


if __name__ == "__main__":
    for name in sys.argv[1:] or PARTS:
        compile_part(name)
