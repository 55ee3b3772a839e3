"""The 18-gain layout, the paper's search box and manual gains (docs/model.md section 5)."""

from __future__ import annotations

import numpy as np
import pytest

from uuv_envs import DOFS, GAIN_LABELS, MANUAL_GAINS, SEARCH_BOX, search_box
from uuv_envs.gains import dof_index, loop_slice


def test_labels_order():
    assert len(GAIN_LABELS) == 18
    assert GAIN_LABELS[:3] == ("kp_x", "ki_x", "kd_x")
    assert GAIN_LABELS[15:] == ("kp_yaw", "ki_yaw", "kd_yaw")
    assert GAIN_LABELS[16] == "ki_yaw"


def test_search_box_of_the_paper():
    assert SEARCH_BOX.shape == (18, 2)
    assert np.all(SEARCH_BOX[:, 0] <= SEARCH_BOX[:, 1])
    assert SEARCH_BOX[0].tolist() == [150.0, 250.0] and SEARCH_BOX[8].tolist() == [95.0, 105.0]
    assert np.all(SEARCH_BOX[9:] == [0.0, 5.0])
    with pytest.raises(ValueError):
        SEARCH_BOX[0, 0] = 1.0  # read-only


def test_manual_gains_of_the_paper():
    assert MANUAL_GAINS.shape == (18,)
    assert MANUAL_GAINS.tolist() == [200, 8, 115, 200, 8, 115, 150, 0, 100, 0.05, 0.5, 0.1, 0.05, 0.5, 0.1, 0.04, 0, 0.18]
    with pytest.raises(ValueError):
        MANUAL_GAINS[0] = 1.0
    inside = (MANUAL_GAINS >= SEARCH_BOX[:, 0]) & (MANUAL_GAINS <= SEARCH_BOX[:, 1])
    assert inside.all()


def test_loop_slices_and_sub_boxes():
    for i, d in enumerate(DOFS):
        assert dof_index(d) == i
        assert loop_slice(d) == slice(3 * i, 3 * i + 3)
        assert [GAIN_LABELS[j] for j in range(18)[loop_slice(d)]] == [f"kp_{d}", f"ki_{d}", f"kd_{d}"]
    assert np.array_equal(search_box(), SEARCH_BOX)
    assert np.array_equal(search_box(("yaw", "x")), np.vstack([SEARCH_BOX[15:18], SEARCH_BOX[0:3]]))
    with pytest.raises(ValueError, match="Did you mean 'yaw'"):
        dof_index("yaww")
