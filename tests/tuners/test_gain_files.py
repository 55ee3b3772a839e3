"""One reader of gain files for ``uuv-tune analyze --gains`` and ``uuv-tune mo --inherit``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tuners.gain_files import read_gains_file
from uuv_envs import MANUAL_GAINS

G = [float(v) for v in MANUAL_GAINS]


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("g.json", json.dumps(G)),
        ("result.json", json.dumps({"plan": "p", "final_gains": G})),
        ("g.json", json.dumps({"gains": G})),
        ("g.txt", ", ".join(map(repr, G))),
        ("g", "\n".join(map(repr, G))),
    ],
)
def test_every_documented_form_reads_back_the_same_gains(tmp_path, name, text):
    (tmp_path / name).write_text(text)
    np.testing.assert_array_equal(read_gains_file(tmp_path / name, "--gains"), np.array(G))


@pytest.mark.parametrize(
    ("name", "text", "says"),
    [
        ("g.json", "[1, 2", "is not JSON"),
        ("g.json", "[1, 2, 3]", "It holds 3 values"),
        ("g.json", json.dumps({"other": 1}), "it has neither"),
        ("g.json", json.dumps(G[:17] + [float("nan")]), "'kd_yaw'"),
        ("g.json", json.dumps(G[:17] + ["1.0"]), "finite real gains"),
        ("g.txt", "1 2 x", "must hold 18 numbers"),
    ],
)
def test_a_bad_file_is_a_value_error_naming_the_option_and_the_file(tmp_path, name, text, says):
    (tmp_path / name).write_text(text)
    with pytest.raises(ValueError, match="--inherit") as info:
        read_gains_file(tmp_path / name, "--inherit")
    assert says in str(info.value) and name in str(info.value)


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ValueError, match=r"'.*nowhere.json' cannot be read"):
        read_gains_file(tmp_path / "nowhere.json", "--gains")
