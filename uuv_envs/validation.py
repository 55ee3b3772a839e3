"""Public argument checks that raise errors in the scikit-learn form (used by uuv_envs, tuners and benchmarks).

"The 'kp' parameter of PIDGains must be a float in the range [0, inf). Got -1.0 instead."
"""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Iterable, Sequence

import numpy as np

__all__ = [
    "check_real",
    "check_int",
    "check_bool",
    "check_vector",
    "check_choice",
    "did_you_mean",
    "as_gain_array",
    "as_gain_matrix",
]


def _range_text(low: float | None, high: float | None, low_open: bool) -> str:
    left = "(" if low is None or low_open else "["
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return f"in the range {left}{lo}, {hi}{')' if high is None else ']'}"


def check_real(
    value: object,
    name: str,
    owner: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    allow_inf: bool = False,
) -> float:
    """Check that ``value`` is a real number inside the given range and return it as float."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"The {name!r} parameter of {owner} must be a real number. Got {value!r} instead.")
    v = float(value)
    ok = not math.isnan(v) and (allow_inf or math.isfinite(v))
    if ok and low is not None:
        ok = v > low if low_open else v >= low
    if ok and high is not None:
        ok = v <= high
    if not ok:
        kind = "a float" if allow_inf else "a finite float"
        raise ValueError(
            f"The {name!r} parameter of {owner} must be {kind} {_range_text(low, high, low_open)}. Got {value!r} instead."
        )
    return v


def check_int(value: object, name: str, owner: str, *, low: int | None = None, high: int | None = None) -> int:
    """Check that ``value`` is an integer (not a bool, not a float, not a string) in ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"The {name!r} parameter of {owner} must be an int. Got {value!r} instead.")
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        lo = "-inf" if low is None else str(low)
        hi = "inf" if high is None else str(high)
        raise ValueError(
            f"The {name!r} parameter of {owner} must be an int in the range [{lo}, {hi}{')' if high is None else ']'}. "
            f"Got {value!r} instead."
        )
    return v


def check_bool(value: object, name: str, owner: str) -> bool:
    """Check that ``value`` is a bool (``numpy.bool_`` included)."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"The {name!r} parameter of {owner} must be a bool. Got {value!r} instead.")
    return bool(value)


def check_vector(
    value: object,
    name: str,
    owner: str,
    length: int | None,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
) -> tuple[float, ...]:
    """Check that ``value`` is a sequence of ``length`` finite reals in ``[low, high]``; return it.

    ``length`` None accepts any length but zero; ``low_open`` makes the lower bound strict. Only
    real numbers are accepted, as :func:`check_real` accepts them: a string (``"0.26"``) or a
    boolean element is a ``TypeError``, not converted as numpy would convert it.
    """
    expected = "a non-empty sequence of real numbers" if length is None else f"a sequence of {length} real numbers"
    if isinstance(value, (str, bytes)) or (
        isinstance(value, np.ndarray) and value.dtype.kind not in "iuf"
    ):
        raise TypeError(f"The {name!r} parameter of {owner} must be {expected}. Got {value!r} instead.")
    if not isinstance(value, np.ndarray) and isinstance(value, Iterable):
        value = list(value)
        for x in value:
            if isinstance(x, (bool, np.bool_, str, bytes)):
                raise TypeError(
                    f"The {name!r} parameter of {owner} must be {expected}. Got {value!r}, which holds {x!r}, instead."
                )
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"The {name!r} parameter of {owner} must be {expected}. Got {value!r} instead.") from None
    if arr.ndim != 1 or (length is None and arr.size == 0) or (length is not None and arr.shape != (length,)):
        raise ValueError(f"The {name!r} parameter of {owner} must be {expected}. Got {value!r} instead.")
    bad = ~np.isfinite(arr)
    if low is not None:
        bad |= (arr <= low) if low_open else (arr < low)
    if high is not None:
        bad |= arr > high
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"The {name!r} parameter of {owner} must hold finite floats {_range_text(low, high, low_open)}. "
            f"Got {float(arr[i])!r} at index {i} instead."
        )
    return tuple(float(a) for a in arr)


def did_you_mean(value: str, choices: Iterable[str]) -> str:
    """A " Did you mean 'x'?" suffix for the closest of ``choices``, or an empty string."""
    choices = list(choices)
    lower = {c.lower(): c for c in choices}
    close = difflib.get_close_matches(str(value).lower(), list(lower), n=1)
    return f" Did you mean {lower[close[0]]!r}?" if close else ""


def check_choice(value: object, name: str, owner: str, choices: Sequence[str]) -> str:
    """Check that ``value`` is one of ``choices``."""
    if value not in choices:
        options = ", ".join(repr(c) for c in choices)
        raise ValueError(
            f"The {name!r} parameter of {owner} must be one of {options}. Got {value!r} instead."
            + did_you_mean(str(value), choices)
        )
    return str(value)


def _real_array(value: object, what: str, expected: str) -> np.ndarray:
    """``value`` as a float64 array if it holds real numbers only, else a ``TypeError``.

    numpy would convert numeric strings and booleans silently; a gain is a real number. An
    integer or float array (the hot path of the environments) is only copied.
    """
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        return value.astype(np.float64, copy=True)
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{what} must be {expected}. Got {value!r} instead.")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise TypeError(f"{what} must be {expected}. Got {value!r} instead.") from None
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{what} must be {expected}. Got {value!r} (elements of dtype {raw.dtype}) instead.")
    return raw.astype(np.float64)


def as_gain_array(value: object, labels: Sequence[str], owner: str, name: str = "action") -> np.ndarray:
    """Convert ``value`` to a float64 gain vector of ``len(labels)`` finite entries.

    Only real numbers are gains: strings (``"1.0"``), booleans and objects raise ``TypeError``
    rather than being converted as numpy would.

    Raises
    ------
    TypeError
        If ``value`` is not an array-like of real numbers.
    ValueError
        If the shape is wrong or any entry is NaN or infinite; the message names the offending
        entry by its label (for example ``'ki_yaw'``).
    """
    n = len(labels)
    what = f"The {name!r} of {owner}"
    expected = f"an array of shape ({n},) of finite real gains [{', '.join(labels)}]"
    arr = _real_array(value, what, expected)
    if arr.shape != (n,):
        raise ValueError(f"{what} must be {expected}. Got an array of shape {arr.shape} instead.")
    bad = ~np.isfinite(arr)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{what} must hold finite gains. Got {arr[i]!r} for {labels[i]!r} (index {i}) instead.")
    return arr


def as_gain_matrix(
    value: object, labels: Sequence[str], owner: str, name: str = "gains", *, rows: int | None = None
) -> np.ndarray:
    """Convert ``value`` to a C-contiguous float64 array of shape (m, ``len(labels)``) of finite gains.

    The batch form of :func:`as_gain_array`: the same types are refused, and a bad entry is
    named by its label and row. ``rows`` fixes m.
    """
    n = len(labels)
    what = f"The {name!r} parameter of {owner}"
    expected = f"an array of shape ({'m' if rows is None else rows}, {n}) of finite real gains"
    arr = np.array(_real_array(value, what, expected), ndmin=2, order="C")
    if arr.ndim != 2 or arr.shape[1] != n or (rows is not None and arr.shape[0] != rows):
        raise ValueError(f"{what} must be {expected}. Got an array of shape {np.shape(value)} instead.")
    bad = ~np.isfinite(arr)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ValueError(f"{what} must hold finite gains. Got {arr[r, c]!r} for {labels[c]!r} in row {r} instead.")
    return arr
