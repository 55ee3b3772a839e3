"""uuv_envs.analysis.sampled: the exactly discretised linear closed loop against the compiled
nonlinear simulation under the manual gains (small steps within 2 % in IAE on every channel).

At 1 % of the paper's steps the position loops saturate (the derivative kick
``(kp + N kd) a`` = 351 N for x against a 112.9 N capacity), so the positions are stepped at 90 %
of the largest size at which no thruster command of the linear closed loop saturates (measured:
0.29 %, 0.27 %, 0.47 % of 3 m for x, y, z); the attitude loops at 1 % (they saturate only above
73 %, 38 %, 30 % of 5 deg). The step comes at 60 s, once the integrators have built the trim
against the current that the model is linearised at (x's integral corner ki / kp is 0.04 1/s).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("control")

from uuv_envs import DOFS, MANUAL_GAINS, StepTask, simulate  # noqa: E402
from uuv_envs.analysis import linearization  # noqa: E402
from uuv_envs.analysis.sampled import sampled_step_response, saturation_free_amplitude  # noqa: E402
from uuv_envs.tasks import STEP_AMPLITUDES  # noqa: E402

T_STEP_S = 60.0
DURATION_S = T_STEP_S + 19.0
TOLERANCE = 0.02  # 2 % in IAE
#: The thrusters' pure-DOF capacity along the pseudo-inverse direction, N (z: downward, the smaller)
CAPACITY_N = {"x": 112.9, "y": 104.7, "z": 145.4}


@pytest.fixture(scope="module")
def setup():
    lin = linearization(include_delay=False)
    base = simulate(MANUAL_GAINS, StepTask(dof="x", amplitude=0.0, t_step_s=T_STEP_S, duration_s=DURATION_S), record_trail=True)
    return lin, base.trail


@pytest.mark.parametrize("dof", ["x", "y", "z"])
def test_one_percent_position_steps_saturate_on_the_derivative_kick(setup, dof):
    """The first sample after a step commands (kp + N kd) a: the saturation-free step is bounded by the
    capacity over that kick (the trim's headroom and the later samples only lower it)."""
    lin, _ = setup
    i = DOFS.index(dof)
    kp, _, kd = np.asarray(MANUAL_GAINS)[3 * i : 3 * i + 3]
    kick_per_m = kp + 100.0 * kd
    a_sat = saturation_free_amplitude(lin, MANUAL_GAINS, dof)
    assert 0.85 * CAPACITY_N[dof] <= a_sat * kick_per_m <= CAPACITY_N[dof]
    assert a_sat < 0.01 * STEP_AMPLITUDES[dof]


@pytest.mark.slow
@pytest.mark.parametrize("dof", DOFS)
def test_small_step_iae_matches_the_kernel(setup, dof):
    lin, base = setup
    i = DOFS.index(dof)
    a_sat = saturation_free_amplitude(lin, MANUAL_GAINS, dof)
    a = min(0.01 * STEP_AMPLITUDES[dof], 0.9 * a_sat)
    tr = simulate(MANUAL_GAINS, StepTask(dof=dof, amplitude=a, t_step_s=T_STEP_S, duration_s=DURATION_S), record_trail=True)
    dy = (tr.trail.measurement - base.measurement)[:, i]
    iae_nl = np.trapezoid(np.abs(tr.trail.reference[:, i] - dy), tr.trail.t_s)
    t, r, y = sampled_step_response(lin, MANUAL_GAINS, dof, a, t_step_s=T_STEP_S, duration_s=DURATION_S)
    np.testing.assert_allclose(t, tr.trail.t_s, atol=1e-9)
    iae_lin = np.trapezoid(np.abs(r[:, i] - y[:, i]), t)
    assert abs(iae_lin / iae_nl - 1.0) < TOLERANCE


def test_bad_arguments(setup):
    lin, _ = setup
    with pytest.raises(ValueError, match="dof"):
        sampled_step_response(lin, MANUAL_GAINS, "heave", 1.0)
    with pytest.raises(ValueError):
        sampled_step_response(lin, np.zeros(5), "x", 1.0)
    with pytest.raises(ValueError, match="dof"):
        saturation_free_amplitude(lin, MANUAL_GAINS, "sway")
