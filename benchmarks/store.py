"""Durable benchmark records: one JSON file per run key, written atomically."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["RecordStore"]


class RecordStore:
    """A folder of run records ``<key>.json`` under ``<root>/records``.

    A record is written to a temporary file in the same folder and renamed into place, so a
    reader (or a rerun after SIGKILL) only ever sees complete records.
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.folder = self.root / "records"

    def ensure_writable(self) -> None:
        """Create the folder and check that files can be written there (raises OSError)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.folder, prefix=".probe-")
        os.close(fd)
        os.unlink(tmp)

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def status(self, key: str) -> str | None:
        """``'ok'``, ``'failed'`` or None (no record)."""
        p = self.path(key)
        if not p.exists():
            return None
        try:
            return json.loads(p.read_text()).get("status")
        except (OSError, json.JSONDecodeError):  # pragma: no cover - atomic writes make this rare
            return None

    def write(self, record: dict[str, Any]) -> Path:
        """Write one record atomically."""
        self.folder.mkdir(parents=True, exist_ok=True)
        target = self.path(record["key"])
        fd, tmp = tempfile.mkstemp(dir=self.folder, prefix=f".{record['key']}-", suffix=".tmp")
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes files 0600; records are ordinary files
            with os.fdopen(fd, "w") as f:
                json.dump(record, f, separators=(",", ":"))
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, target)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return target

    def records(self) -> Iterator[dict[str, Any]]:
        """Every complete record, in key order."""
        if not self.folder.exists():
            return
        for p in sorted(self.folder.glob("*.json")):
            try:
                yield json.loads(p.read_text())
            except (OSError, json.JSONDecodeError):  # pragma: no cover
                continue
