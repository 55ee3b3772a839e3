"""uuv_envs.analysis.coupling: RGA properties, analytic margins, the interaction matrix's construction."""

from __future__ import annotations

import math

import numpy as np
import pytest

control = pytest.importorskip("control")

from uuv_envs import MANUAL_GAINS  # noqa: E402
from uuv_envs.analysis import interaction_matrix, linearize, rga, siso_margins  # noqa: E402
from uuv_envs.analysis.coupling import pid_controller  # noqa: E402


@pytest.fixture(scope="module")
def plant_model():
    return linearize()


@pytest.mark.parametrize("omega", [0.3, 3.0, 30.0])
def test_rga_rows_and_columns_sum_to_one(plant_model, omega):
    lam = rga(plant_model, omega)
    np.testing.assert_allclose(lam.sum(axis=0), 1.0, atol=1e-8)
    np.testing.assert_allclose(lam.sum(axis=1), 1.0, atol=1e-8)


def test_siso_margins_of_an_analytic_loop():
    """L = 1 / (s (s + 1)): |L| = 1 at w^4 + w^2 = 1, PM = 180 - 90 - atan(w)."""
    wc_exact = math.sqrt((math.sqrt(5.0) - 1.0) / 2.0)
    pm_exact = 90.0 - math.degrees(math.atan(wc_exact))
    wc, pm = siso_margins(control.ss(control.tf([1.0], [1.0, 1.0, 0.0])))
    assert wc == pytest.approx(wc_exact, rel=1e-6)
    assert pm == pytest.approx(pm_exact, abs=1e-4)


def test_pid_controller_is_the_kernel_pid():
    """C(s) = kp + ki / s + kd N s / (s + N) at a test frequency."""
    g = np.zeros(18)
    g[0:3] = (2.0, 0.5, 0.3)
    k = pid_controller(g, 100.0)
    s = 1j * 2.0
    expected = 2.0 + 0.5 / s + 0.3 * 100.0 * s / (s + 100.0)
    assert complex(np.asarray(k[0, 0](s)).item()) == pytest.approx(expected, rel=1e-12)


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
