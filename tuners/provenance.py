"""What a result was computed with: library versions and the machine (CPU model, BLAS kernels).

A GP-based trajectory (``bo``, ``gp-bo``, ``botorch``) depends on the floating-point path: the
same seed gives the same evaluations on the same machine with the same builds, but another CPU,
or another BLAS kernel chosen at run time (OpenBLAS picks one per CPU; ``OPENBLAS_CORETYPE``
overrides it), can round differently and so take another path. Every record therefore carries
the versions of the libraries and the machine's CPU model and BLAS kernels beside them.

Written once here (the tuning side cannot import ``benchmarks``); ``benchmarks.provenance`` and
the ``uuv-tune mo`` front use it.
"""

from __future__ import annotations

import os
import platform
import sys
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path
from typing import Any

__all__ = ["LIBRARIES", "library_versions", "cpu_model", "blas_info", "machine", "run_provenance"]

#: Distribution names whose versions every record carries (None when not installed).
LIBRARIES = ("numpy", "scipy", "scikit-learn", "optuna", "cmaes", "nevergrad", "torch", "gymnasium", "numba")

#: threadpoolctl fields kept per loaded BLAS / OpenMP library.
POOL_FIELDS = ("user_api", "internal_api", "prefix", "version", "architecture", "threading_layer", "num_threads")


def library_versions(names: Iterable[str]) -> dict[str, str | None]:
    """Installed version of each distribution in ``names`` (None when not installed)."""
    if isinstance(names, str):
        raise TypeError(f"The 'names' parameter of library_versions must be an iterable of str. Got {names!r} instead.")
    out: dict[str, str | None] = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, ``sysctl`` on macOS, else :func:`platform.processor`)."""
    info = Path("/proc/cpuinfo")
    if info.is_file():
        for line in info.read_text(errors="replace").splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Processor", "cpu model") and value.strip():
                return value.strip()
    if sys.platform == "darwin":  # pragma: no cover - not this platform
        import subprocess

        try:
            out = subprocess.run(["sysctl", "-n", "machdep.cpu.brand_string"], capture_output=True, text=True, timeout=5)
            if out.stdout.strip():
                return out.stdout.strip()
        except (OSError, subprocess.SubprocessError):
            pass
    return platform.processor() or platform.machine() or "unknown"


def blas_info() -> list[dict[str, Any]]:
    """threadpoolctl's description of each BLAS (and OpenMP) library loaded by numpy and scipy.

    numpy and ``scipy.linalg`` are imported first so that their libraries are loaded. Each entry
    keeps :data:`POOL_FIELDS`; ``architecture`` is the kernel set OpenBLAS chose for this CPU
    (e.g. ``Haswell``) and ``num_threads`` the size of its pool in this process.
    """
    import numpy  # noqa: F401  (loads its BLAS)
    import scipy.linalg  # noqa: F401  (loads scipy's)
    from threadpoolctl import threadpool_info

    return [{k: pool.get(k) for k in POOL_FIELDS} for pool in threadpool_info()]


def simd_info() -> dict[str, Any]:
    """The CPU features numerical code dispatches on: ``{"numpy", "llvm_cpu"}``.

    ``numpy`` is numpy's SIMD extensions (``baseline``, ``found``, ``not found``: its ufuncs pick
    kernels by these at run time, and an AVX-512 transcendental need not round as an AVX2 one
    does); ``llvm_cpu`` is LLVM's name of this CPU (e.g. ``znver3``), the target numba compiles the
    kernel for. Two machines with one CPU brand string can differ in both.
    """
    import numpy

    try:
        simd = numpy.show_config(mode="dicts").get("SIMD Extensions")
    except (TypeError, AttributeError):  # numpy without the dicts mode
        simd = None
    try:
        from llvmlite import binding

        llvm_cpu = binding.get_host_cpu_name()
    except (ImportError, AttributeError):
        llvm_cpu = None
    return {"numpy": simd, "llvm_cpu": llvm_cpu}


def machine() -> dict[str, Any]:
    """``{"cpu", "machine", "system", "python", "cpu_count", "openblas_coretype", "blas", "simd"}`` of this process."""
    return {
        "cpu": cpu_model(),
        "machine": platform.machine(),
        "system": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE"),
        "blas": blas_info(),
        "simd": simd_info(),
    }


def run_provenance() -> dict[str, Any]:
    """``{"version", "libraries", "machine"}``: what a ``uuv-tune`` result was made with."""
    return {
        "version": library_versions(("uuv-tune",))["uuv-tune"],
        "libraries": library_versions(LIBRARIES),
        "machine": machine(),
    }
