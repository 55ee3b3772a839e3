"""A study's resumable folder of per-run JSON records, written atomically, damaged files moved aside.

A study (:mod:`benchmarks.studies.stage_table`, :mod:`benchmarks.studies.robustness`) stores each
finished run as ``<folder>/<name>.json``, the name derived from the run's configuration, so that a
rerun skips what is there. A record is written with :func:`uuv_envs.fileio.atomic_write_json` (a reader
never sees half a record). A file that cannot be read back as a record of the study (not JSON, not an
object, a required field missing) is *damaged*: it is moved into ``<folder>/damaged/`` (never deleted,
a numbered name if taken, as :class:`benchmarks.store.RecordStore` does with the grid's records) and
its run is run again.

These records are not the grid's: :class:`~benchmarks.store.RecordStore` checks that a record holds a
grid :class:`~benchmarks.grid.RunSpec` and a whole :class:`~tuners.results.PlanResult`, while a study
record is one stage's outcome or one gain set's held-out flights.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmarks.store import move_aside
from uuv_envs.fileio import atomic_write_json

__all__ = ["RunFolder", "Damaged"]


@dataclass(frozen=True, kw_only=True)
class Damaged:
    """A record file that was not a readable record: its name, why, and where it was moved (None: left)."""

    name: str
    reason: str
    moved_to: Path | None


class RunFolder:
    """The folder ``folder`` of one study's records ``<name>.json``.

    Parameters
    ----------
    folder : str or Path
        Where the records are; created on the first write.
    required : sequence of str
        The fields every record must have; a file without one of them is damaged.
    indent : int or None, default 1
        JSON indentation of the written records (as :func:`json.dumps`).
    """

    def __init__(self, folder: str | Path, *, required: Sequence[str] = (), indent: int | None = 1) -> None:
        if isinstance(required, str):
            raise TypeError(f"The 'required' parameter of RunFolder must be a sequence of field names. Got {required!r} "
                            "instead.")
        self.folder = Path(folder)
        self.required = tuple(required)
        self.indent = indent
        self.damaged: list[Damaged] = []

    def path(self, name: str) -> Path:
        """The record file of ``name``."""
        if not name or "/" in name or "\\" in name or name.startswith("."):
            raise ValueError(f"The 'name' parameter of RunFolder.path must be a plain file name. Got {name!r} instead.")
        return self.folder / f"{name}.json"

    def write(self, name: str, record: dict[str, Any]) -> Path:
        """Write ``record`` as ``<name>.json`` atomically; returns its path."""
        return atomic_write_json(self.path(name), record, indent=self.indent)

    def _check(self, path: Path) -> dict[str, Any]:
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ValueError(f"not valid JSON, truncated? ({exc.msg} at character {exc.pos})") from None
        except UnicodeDecodeError:
            raise ValueError("not UTF-8 text") from None
        if not isinstance(record, dict):
            raise ValueError(f"a JSON {type(record).__name__}, not an object")
        missing = [k for k in self.required if k not in record]
        if missing:
            raise ValueError(f"no {', '.join(repr(k) for k in missing)} field")
        return record

    def read(self, name: str) -> dict[str, Any] | None:
        """The record of ``name``, or None when there is none or it is damaged (then moved aside).

        Each damaged file is appended to :attr:`damaged`.
        """
        path = self.path(name)
        if not path.is_file():
            return None
        try:
            return self._check(path)
        except (OSError, ValueError) as exc:
            reason = getattr(exc, "strerror", None) or str(exc)
            try:
                moved: Path | None = self._move_aside(path)
            except OSError:  # a read-only folder: report it, leave it
                moved = None
            self.damaged.append(Damaged(name=path.name, reason=reason, moved_to=moved))
            return None

    def _move_aside(self, path: Path) -> Path:
        return move_aside(path, self.folder / "damaged")
