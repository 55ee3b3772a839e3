"""TOML text for the values the project writes (plans, scenario sets): written once.

Python's standard library reads TOML (:mod:`tomllib`) but does not write it; the files written here are
small and flat (strings, booleans, numbers, arrays and inline tables), so one function covers them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["toml_value"]


def toml_value(v: object) -> str:
    """``v`` as a TOML value: a string, boolean, integer, float (shortest round-trip form), array or inline table.

    Raises
    ------
    TypeError
        If ``v`` (or an element of it) is none of these.
    """
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, Sequence) or isinstance(v, np.ndarray):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"Cannot write {v!r} to TOML: expected a str, bool, int, float, sequence or mapping.")
