"""What the studies that write a shipped data table share: the command they record, the atomic write.

A table in ``tuners/data/`` records the command that measured it, without ``--out PATH`` (where
one machine kept it is not part of how it was measured), and is replaced whole, so a kill in the
middle of a write leaves the old table.
"""

from __future__ import annotations

import json
import os
import shlex
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["recorded_command", "write_table"]


def recorded_command(module: str, args: Sequence[str]) -> str:
    """``python -m <module> <args>`` with ``--out PATH`` (or ``--out=PATH``) left out, shell-quoted."""
    kept, skip = [], False
    for a in args:
        if skip:
            skip = False
        elif a == "--out":
            skip = True
        elif not a.startswith("--out="):
            kept.append(a)
    return " ".join(["python", "-m", module, *([shlex.join(kept)] if kept else [])])


def write_table(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` to ``path`` as sorted, indented JSON, atomically."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, path)
