"""Names that become file and folder names: plans, stages, optimisers in a run folder.

A plan or stage name is used as a file name under ``--out`` (``stages/<stage>.json``, the run
folder), so it must not be able to leave that folder: :func:`check_file_name` refuses path
separators, a leading dot (``..``, hidden files) and characters outside a small portable set.
Names that are not chosen by the user (an optimiser's ``module:attribute`` path, a plan file's
stem) are mapped onto that set by :func:`safe_file_name` instead.
"""

from __future__ import annotations

import re

__all__ = ["FILE_NAME_CHARS", "check_file_name", "safe_file_name"]

#: What a plan or stage name may hold: letters, digits, '.', '_', '+', '-' (not first: '.', '-', '+').
FILE_NAME_CHARS = "letters, digits, '.', '_', '+' and '-', starting with a letter, digit or '_'"
_SAFE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._+-]{0,99}")
_UNSAFE_RUN = re.compile(r"[^A-Za-z0-9._+-]+")


def check_file_name(value: object, name: str, owner: str) -> str:
    """Return ``value`` if it is a safe file name (see :data:`FILE_NAME_CHARS`, at most 100 characters).

    Raises
    ------
    TypeError
        If ``value`` is not a str.
    ValueError
        If it is empty, too long, or holds a character outside the set (``'../../evil'``).
    """
    if not isinstance(value, str):
        raise TypeError(f"The {name!r} parameter of {owner} must be a str. Got {value!r} instead.")
    if not _SAFE.fullmatch(value):
        raise ValueError(
            f"The {name!r} parameter of {owner} must be a file name of 1 to 100 {FILE_NAME_CHARS} "
            f"(it names files under the output folder). Got {value!r} instead."
        )
    return value


def safe_file_name(text: str) -> str:
    """``text`` with every run of other characters replaced by '-', and no leading '.', '-' or '+'.

    ``'optuna:TPESampler'`` becomes ``'optuna-TPESampler'``; an empty result becomes ``'_'``.
    """
    out = _UNSAFE_RUN.sub("-", str(text)).lstrip(".-+")[:100]
    return out or "_"
