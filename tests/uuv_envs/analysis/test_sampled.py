"""uuv_envs.analysis.sampled: the exactly discretised linear closed loop against the compiled
nonlinear simulation, for steps of 0.1 % of the paper's under the manual gains."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("control")

from uuv_envs import DOFS, MANUAL_GAINS, StepTask, simulate  # noqa: E402
from uuv_envs.analysis import linearization  # noqa: E402
from uuv_envs.analysis.sampled import sampled_step_response  # noqa: E402
from uuv_envs.tasks import STEP_AMPLITUDES  # noqa: E402

SCALE = 1e-3  # at 1 % the position loops' derivative kick (351 N for x) saturates the thrusters
# measured: x +0.008 %, y +0.30 %, z +0.09 %, roll +0.004 %, pitch +0.17 %, yaw -5.9 %; the yaw gap is the
# start-up transient (at t = 1 s the integrators are still building the trim): with the step at 30 s it is -1.9 %
TOLERANCE = {"x": 0.02, "y": 0.02, "z": 0.02, "roll": 0.02, "pitch": 0.02, "yaw": 0.09}


@pytest.fixture(scope="module")
def setup():
    lin = linearization(include_delay=False)
    base = simulate(MANUAL_GAINS, StepTask(dof="x", amplitude=0.0), record_trail=True).trail
    return lin, base


@pytest.mark.parametrize("dof", DOFS)
def test_small_step_iae_matches_the_kernel(setup, dof):
    lin, base = setup
    i = DOFS.index(dof)
    a = SCALE * STEP_AMPLITUDES[dof]
    tr = simulate(MANUAL_GAINS, StepTask(dof=dof, amplitude=a), record_trail=True).trail
    dy = (tr.measurement - base.measurement)[:, i]
    iae_nl = np.trapezoid(np.abs(tr.reference[:, i] - dy), tr.t_s)
    t, r, y = sampled_step_response(lin, MANUAL_GAINS, dof, a)
    np.testing.assert_allclose(t, tr.t_s, atol=1e-9)
    iae_lin = np.trapezoid(np.abs(r[:, i] - y[:, i]), t)
    assert abs(iae_lin / iae_nl - 1.0) < TOLERANCE[dof]


def test_bad_arguments(setup):
    lin, _ = setup
    with pytest.raises(ValueError, match="dof"):
        sampled_step_response(lin, MANUAL_GAINS, "heave", 1.0)
    with pytest.raises(ValueError):
        sampled_step_response(lin, np.zeros(5), "x", 1.0)
