"""Reading 18 gains from a file: written once for ``uuv-tune analyze --gains`` and ``uuv-tune mo --inherit``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from uuv_envs.gains import GAIN_LABELS
from uuv_envs.validation import as_gain_array

__all__ = ["read_gains_file"]


def read_gains_file(path: str | Path, option: str) -> np.ndarray:
    """The 18 gains stored in ``path``, shape (18,).

    A ``.json`` file holds a list of 18 numbers, or an object with ``final_gains`` (a ``uuv-tune``
    ``result.json``) or ``gains``; any other file holds 18 numbers separated by whitespace or commas.

    Parameters
    ----------
    path : str or Path
        The file.
    option : str
        The command-line option the path came from (``"--gains"``), named in the errors.

    Raises
    ------
    ValueError
        If the file cannot be read, is not JSON (a ``.json`` file) or does not hold 18 finite gains.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else type(exc).__name__
        raise ValueError(f"The {option} file {str(path)!r} cannot be read ({reason}).") from None
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"The {option} file {str(path)!r} is not JSON ({exc.msg}).") from None
        if isinstance(data, dict):
            data = data.get("final_gains", data.get("gains"))
    else:
        try:
            data = [float(t) for t in text.replace(",", " ").split()]
        except ValueError as exc:
            raise ValueError(f"The {option} file {str(path)!r} must hold 18 numbers ({exc}).") from None
    if data is None:
        raise ValueError(
            f"The {option} file {str(path)!r} must hold 18 finite gains (a list, or a uuv-tune result.json with "
            "'final_gains'); it has neither."
        )
    if not isinstance(data, list) or len(data) != len(GAIN_LABELS):
        got = f"{len(data)} values" if isinstance(data, list) else repr(data)
        raise ValueError(f"The {option} file {str(path)!r} must hold 18 finite gains ({', '.join(GAIN_LABELS)}). "
                         f"It holds {got} instead.")
    try:
        return as_gain_array(data, GAIN_LABELS, f"the {option} file {str(path)!r}", name="gains")
    except TypeError as exc:  # what a file holds is a value, whatever its type
        raise ValueError(str(exc)) from None
