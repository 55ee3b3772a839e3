"""Durable benchmark records: one JSON file per run key, written atomically, checked when read.

A record that cannot be read back as a record (truncated JSON, valid JSON of the wrong shape,
a file whose name is not its key) is *damaged*: :meth:`RecordStore.scan` names it, moves it
into ``records/damaged/`` (never deletes it) and leaves its run to be rerun. A record made by
other code can be moved into ``records/stale/`` the same way (:meth:`RecordStore.move_aside`).
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uuv_envs.fileio import atomic_write_json

__all__ = ["RecordStore", "StoredRecord", "DamagedRecord", "Scan", "check_record", "move_aside"]

STATUSES = ("ok", "failed")


@dataclass(frozen=True, kw_only=True)
class StoredRecord:
    """A record read back and checked.

    Attributes
    ----------
    path : Path
        Its file.
    record : dict
        The JSON object as stored.
    result : tuners.PlanResult or None
        The run's result (None for a failed run).
    """

    path: Path
    record: dict[str, Any]
    result: Any = None

    @property
    def key(self) -> str:
        return self.record["key"]

    @property
    def status(self) -> str:
        return self.record["status"]


@dataclass(frozen=True, kw_only=True)
class DamagedRecord:
    """A record file that is not a readable record: its name, why, and where it was moved."""

    name: str
    reason: str
    moved_to: Path | None


@dataclass(frozen=True, kw_only=True)
class Scan:
    """What :meth:`RecordStore.scan` found: the readable records (key order) and the damaged ones."""

    records: list[StoredRecord] = field(default_factory=list)
    damaged: list[DamagedRecord] = field(default_factory=list)

    def by_key(self) -> dict[str, StoredRecord]:
        return {r.key: r for r in self.records}


def check_record(record: Any, name: str) -> Any:
    """Check the shape of a record read from file ``<name>.json``; returns its PlanResult (or None).

    Raises
    ------
    ValueError
        Saying what is wrong (any defect: the record is then damaged).
    """
    from benchmarks.grid import RunSpec
    from tuners.results import PlanResult

    if not isinstance(record, dict):
        raise ValueError(f"a JSON {type(record).__name__}, not an object")
    missing = [k for k in ("key", "spec", "status") if k not in record]
    if missing:
        raise ValueError(f"no {', '.join(repr(k) for k in missing)} field")
    if record["key"] != name:
        raise ValueError(f"its key {record['key']!r} is not its file name")
    if record["status"] not in STATUSES:
        raise ValueError(f"status {record['status']!r} is not one of {STATUSES}")
    try:
        spec = RunSpec(**record["spec"])
        same_key = spec.key == name
    except (TypeError, ValueError) as exc:
        raise ValueError(f"its spec is not a run spec ({type(exc).__name__}: {exc})") from None
    if not same_key:
        raise ValueError("its key does not match its spec")
    if record["status"] == "failed":
        if not isinstance(record.get("error"), str):
            raise ValueError("a failed record without an 'error' message")
        return None
    try:
        return PlanResult.from_dict(record["result"])
    except Exception as exc:  # any defect of the nested result: KeyError, TypeError, ValueError...
        raise ValueError(f"its result is not a plan result ({type(exc).__name__}: {exc})") from None


def move_aside(path: Path, dest_dir: Path) -> Path:
    """Move ``path`` into ``dest_dir`` (created if missing) under its own name, or a numbered one
    (``name.1.json``, ...) if taken: a damaged or stale file is set aside, never deleted."""
    dest_dir.mkdir(parents=True, exist_ok=True)
    dest = dest_dir / path.name
    n = 1
    while dest.exists():
        dest = dest_dir / f"{path.stem}.{n}{path.suffix}"
        n += 1
    os.replace(path, dest)
    return dest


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

    def read(self, path: Path) -> StoredRecord:
        """Read and check one record file; raises ValueError (damaged) or OSError."""
        try:
            record = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"not valid JSON, truncated? ({exc.msg} at character {exc.pos})") from None
        except UnicodeDecodeError:
            raise ValueError("not UTF-8 text") from None
        result = check_record(record, path.stem)
        return StoredRecord(path=path, record=record, result=result)

    def status(self, key: str) -> str | None:
        """``'ok'``, ``'failed'`` or None (no record, or a damaged one)."""
        p = self.path(key)
        if not p.exists():
            return None
        try:
            return self.read(p).status
        except (OSError, ValueError):
            return None

    def write(self, record: dict[str, Any]) -> Path:
        """Write one record atomically (:func:`uuv_envs.fileio.atomic_write_json`, compact JSON).

        The temporary file is a dot-file beside the record, which :meth:`scan` skips.
        """
        return atomic_write_json(self.path(record["key"]), record, compact=True)

    def move_aside(self, path: Path, into: str) -> Path:
        """Move a record file into ``records/<into>/`` (a numbered name if taken); returns the new path."""
        return move_aside(path, self.folder / into)

    def scan(self, *, quarantine: bool = True) -> Scan:
        """Read every ``<key>.json``; damaged ones are moved into ``records/damaged/`` if ``quarantine``."""
        out = Scan()
        if not self.folder.exists():
            return out
        for p in sorted(self.folder.glob("*.json")):
            if not p.is_file() or p.name.startswith("."):  # a temporary file of a write in progress
                continue
            try:
                out.records.append(self.read(p))
            except (OSError, ValueError) as exc:
                reason = getattr(exc, "strerror", None) or str(exc)
                moved = None
                if quarantine:
                    try:
                        moved = self.move_aside(p, "damaged")
                    except OSError:  # pragma: no cover - read-only folder: report it, leave it
                        moved = None
                out.damaged.append(DamagedRecord(name=p.name, reason=reason, moved_to=moved))
        return out

    def records(self) -> list[dict[str, Any]]:
        """Every readable record (key order), without moving damaged ones."""
        return [r.record for r in self.scan(quarantine=False).records]
