"""Provenance of a benchmark record: the project's version, a hash of its source, library versions, the machine.

Every record written by ``uuv-bench`` carries :func:`provenance` so that a rerun can tell a
record made by this code from one made by other code (:func:`is_stale`), and a reader can tell
on which CPU and BLAS kernels it was made (GP trajectories differ between them; see
:mod:`tuners.provenance`).
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path
from typing import Any

import uuv_envs
from tuners import provenance as _tp

__all__ = ["PACKAGES", "LIBRARIES", "source_hash", "library_versions", "provenance", "is_stale"]

#: The project's packages whose ``*.py`` files make up the source hash.
PACKAGES = ("uuv_envs", "tuners", "benchmarks")
#: Distribution names whose versions each record carries (None when not installed).
LIBRARIES = _tp.LIBRARIES

_ROOT = Path(__file__).resolve().parents[1]


def source_hash(root: str | Path | None = None) -> str:
    """sha256 (hex) over the sorted ``*.py`` files of :data:`PACKAGES` under ``root``.

    Each file contributes its path relative to ``root`` (POSIX form) and its bytes, so that a
    renamed, added, removed or edited file changes the hash. ``root`` defaults to the folder
    holding this checkout's packages.
    """
    base = Path(root) if root is not None else _ROOT
    h = hashlib.sha256()
    files = sorted(p for pkg in PACKAGES for p in (base / pkg).rglob("*.py") if "__pycache__" not in p.parts)
    for p in files:
        rel = p.relative_to(base).as_posix().encode()
        data = p.read_bytes()
        h.update(len(rel).to_bytes(8, "little") + rel + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


def library_versions() -> dict[str, str | None]:
    """Installed version of each of :data:`LIBRARIES` (None when not installed)."""
    return _tp.library_versions(LIBRARIES)


@functools.lru_cache(maxsize=1)
def provenance() -> dict[str, Any]:
    """``{"version", "source_hash", "libraries", "machine"}`` of the code running in this process (cached).

    Computed once per process: a worker reports the source it started with. ``machine`` is
    :func:`tuners.provenance.machine` (CPU model, BLAS kernels and their thread counts).
    """
    return {"version": uuv_envs.__version__, "source_hash": source_hash(), "libraries": library_versions(),
            "machine": _tp.machine()}


def is_stale(record: dict[str, Any], current: dict[str, Any] | None = None) -> bool:
    """True when ``record`` was not made by the current source (or carries no provenance)."""
    current = provenance() if current is None else current
    prov = record.get("provenance")
    if not isinstance(prov, dict):
        return True
    return prov.get("source_hash") != current["source_hash"]
