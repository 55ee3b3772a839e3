"""uuv_envs.analysis.coupling: RGA properties and the interaction matrix's construction."""

from __future__ import annotations

import numpy as np
import pytest

control = pytest.importorskip("control")

from uuv_envs import MANUAL_GAINS  # noqa: E402
from uuv_envs.analysis import interaction_matrix, linearize, rga  # noqa: E402


@pytest.fixture(scope="module")
def plant_model():
    return linearize()


@pytest.mark.parametrize("omega", [0.3, 3.0, 30.0])
def test_rga_rows_and_columns_sum_to_one(plant_model, omega):
    lam = rga(plant_model, omega)
    np.testing.assert_allclose(lam.sum(axis=0), 1.0, atol=1e-8)
    np.testing.assert_allclose(lam.sum(axis=1), 1.0, atol=1e-8)


@pytest.mark.slow
def test_interaction_matrix_construction():
    m, caused = interaction_matrix(MANUAL_GAINS, duration_s=4.0)
    np.testing.assert_array_equal(np.diag(m), 1.0)
    off = m[~np.eye(6, dtype=bool)]
    assert np.all(np.isfinite(off)) and np.all(off >= 0.0)
    assert np.all(np.diag(caused) > 0.0)
    # a surge step pitches the vehicle (the thrusters sit off the centre of gravity) far more than
    # a pitch step moves it in surge: the measured one-way coupling the paper's stages rely on
    assert m[0, 4] > 10 * m[4, 0]


def test_zero_gains_give_the_identity():
    """With every loop off a reference step changes nothing: no interaction can be measured."""
    m, _ = interaction_matrix(np.zeros(18), duration_s=3.0)
    np.testing.assert_array_equal(m, np.eye(6))


def test_bad_gains():
    with pytest.raises(ValueError):
        interaction_matrix(np.zeros(17))
    with pytest.raises(TypeError):
        interaction_matrix(["1"] * 18)
