"""Atomic file writes and JSON numbers: written once for every record, report and figure.

A record that a reader finds must be whole: every file the project writes goes to a temporary file in
the target's own folder (the same file system, so the rename is atomic), is flushed to disk, and then
replaces the target with :func:`os.replace`. The rename replaces a symbolic link at the target instead of
writing through it. An interrupted write (Ctrl-C, kill, a full disk) leaves the old file, or none, and no
temporary file behind.

JSON has no infinity or NaN; :func:`json_number` stores them as the strings ``"inf"``, ``"-inf"`` and
``"nan"``, which ``float()`` reads back.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_json", "atomic_write_text", "json_number"]


def json_number(value: float) -> float | str:
    """``value`` as a JSON-safe number: finite floats as they are, inf/-inf/nan as strings."""
    v = float(value)
    if math.isfinite(v):
        return v
    return "inf" if v > 0 else ("-inf" if v < 0 else "nan")


def _file_mode() -> int:
    """The mode an ordinary new file gets under the process's umask (read without changing it)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except OSError:  # pragma: no cover - not Linux
        pass
    return 0o644


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` that replaces ``path`` when the block ends without error.

    For writers that want a file name (``fig.savefig(tmp)``). The temporary file keeps the target's
    suffix so that format-sniffing writers choose the same format. On an exception (including
    ``KeyboardInterrupt``) the temporary file is removed and ``path`` is left as it was.

    Parameters
    ----------
    path : str or Path
        The target. Its folder is created if missing.

    Yields
    ------
    Path
        The temporary file to write.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}-", suffix=f".tmp{target.suffix}")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, _file_mode())  # mkstemp makes files 0600; records are ordinary files
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _write(path: str | Path, write: Callable[[IO[bytes]], None]) -> Path:
    target = Path(path)
    with atomic_path(target) as tmp, open(tmp, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    return target


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``path``."""
    return _write(path, lambda f: f.write(data))


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns ``path``."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(
    path: str | Path, obj: Any, *, indent: int | None = 1, compact: bool = False, allow_nan: bool = True
) -> Path:
    """Write ``obj`` as JSON to ``path`` atomically; returns ``path``.

    Parameters
    ----------
    path : str or Path
        The target file.
    obj : object
        Anything :func:`json.dumps` accepts. Store non-finite floats as strings (:func:`json_number`).
    indent : int or None, default 1
        Indentation, as for :func:`json.dumps`.
    compact : bool, default False
        No whitespace at all (``separators=(",", ":")``, no indent), for large records.
    allow_nan : bool, default True
        As for :func:`json.dumps`; False raises ``ValueError`` on a NaN or infinity.
    """
    if compact:
        text = json.dumps(obj, separators=(",", ":"), allow_nan=allow_nan)
    else:
        text = json.dumps(obj, indent=indent, allow_nan=allow_nan)
    return atomic_write_text(path, text)
