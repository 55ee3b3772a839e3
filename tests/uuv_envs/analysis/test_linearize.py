"""uuv_envs.analysis.linearize against independent checks: analytic heave channel, kinematic
integrators, the nonlinear kernel's open-loop response, the finite-difference step check."""

from __future__ import annotations

import math

import numpy as np
import pytest

control = pytest.importorskip("control")

from uuv_envs import PlantConfig  # noqa: E402
from uuv_envs.analysis import OperatingPoint, linearization, linearize  # noqa: E402
from uuv_envs.analysis.linearize import INPUTS, OUTPUTS, VEHICLE_STATES  # noqa: E402


@pytest.fixture(scope="module")
def bare():
    """The vehicle alone: no thruster lag, no delay."""
    return linearization(include_thrusters=False, include_delay=False)


def test_names_and_shape():
    sys = linearize()
    assert tuple(sys.input_labels) == INPUTS
    assert tuple(sys.output_labels) == OUTPUTS
    assert tuple(sys.state_labels[:12]) == VEHICLE_STATES
    assert sys.nstates == 12 + 6 * 2 + 8  # vehicle, two Pade states per command, eight thrusters


def test_heave_channel_is_the_analytic_mass_damper(bare):
    """w' = (Z - d_w w) / (m + Z_wdot): pole -d_w / (m + Z_wdot), input gain 1 / (m + Z_wdot)."""
    v = PlantConfig().vehicle
    mz = v.mass_kg + v.added_mass[2]
    a, b = np.asarray(bare.system.A), np.asarray(bare.system.B)
    iw = VEHICLE_STATES.index("w")
    # the quadratic damping d_q |w| w has a zero derivative at w = 0; the central difference with
    # step h gives d_q h instead (a relative error of d_q h / d_l = 1e-5 at h = 1e-5)
    assert a[iw, iw] == pytest.approx(-v.linear_damping[2] / mz, rel=1e-4)
    assert b[iw, INPUTS.index("Z")] == pytest.approx(1.0 / mz, rel=1e-6)
    # z' = w at zero attitude
    assert a[VEHICLE_STATES.index("z"), iw] == pytest.approx(1.0, rel=1e-9)


def test_positions_are_pure_integrators(bare):
    """Nothing depends on the position: its columns are zero, so 0 is an eigenvalue three times."""
    a = np.asarray(bare.system.A)
    assert np.all(a[:, 0:3] == 0.0)
    lam = np.linalg.eigvals(a)
    assert np.sum(np.abs(lam) < 1e-9) >= 3


def test_finite_difference_steps_agree():
    lin = linearization()
    assert lin.fd_agreement < 1e-5
    assert lin.trim.residual < 1e-9


def test_trim_holds_against_the_current():
    """The trim surge force balances the drag of the 0.7 m/s current: (d_l + d_q |u_r|) u_r."""
    v = PlantConfig().vehicle
    lin = linearization()
    drag = (v.linear_damping[0] + v.quadratic_damping[0] * 0.7) * 0.7
    assert lin.trim.tau_trim[0] == pytest.approx(-drag, rel=1e-9)
    assert np.all(lin.trim.headroom_n > 0)


def _nonlinear_open_loop(plant, trim, du, horizon, dt=0.0025):
    """The kernel's plant integrator from Python under the PID outputs ``trim.command + du``.

    As the controller does, the force part (NED) is rotated into body axes with the attitude at
    each 400 Hz sample and allocated; no delay.
    """
    from uuv_envs.kernel.integration import generalised_force, plant_step
    from uuv_envs.kernel.kinematics import outputs, rotation
    from uuv_envs.kernel.packing import pack_plant

    p = pack_plant(plant)
    th = plant.thrusters
    x = trim.x0.copy()
    u = trim.command + du
    tau_h = np.zeros(6)
    tau_f = np.zeros(6)
    generalised_force(p, np.ascontiguousarray(x[13:]), tau_f)
    bufs = [np.zeros(13) for _ in range(5)]
    tau_s = np.zeros(6)
    lag = np.array([math.exp(-0.5 * dt / th.time_constant_s), math.exp(-dt / th.time_constant_s)])
    y, yd = np.zeros(6), np.zeros(6)
    outputs(x, p, y, yd)
    y0 = y.copy()
    ys = [np.zeros(6)]
    for _ in range(int(round(horizon / dt))):
        q = x[3:7]
        r = np.array(rotation(q[0], q[1], q[2], q[3], float(q @ q))).reshape(3, 3)
        held = th.allocation_matrix @ np.concatenate([r.T @ u[:3], u[3:]])
        generalised_force(p, held, tau_h)
        plant_step(x, p, held, tau_h, tau_f, dt, lag, *bufs, tau_s)
        outputs(x, p, y, yd)
        ys.append(y - y0)
    return np.array(ys)


@pytest.fixture(scope="module")
def no_delay():
    return linearization(include_delay=False)


@pytest.mark.slow
@pytest.mark.parametrize("k", range(6))
def test_open_loop_step_matches_the_kernel(k, no_delay):
    """A small step of each PID output, 1 s open loop: linear vs compiled kernel within 2 % of the response."""
    plant = PlantConfig()
    lin = no_delay
    dv = np.zeros(6)
    dv[k] = 0.05 if k < 3 else 0.002
    ys = _nonlinear_open_loop(plant, lin.trim, dv, 1.0)
    t = np.arange(ys.shape[0]) * 0.0025
    resp = control.forced_response(lin.system[:, k], T=t, U=np.full(t.size, dv[k]))
    yl = np.asarray(resp.outputs).T
    j = k  # the driven channel
    scale = np.abs(ys[:, j]).max()
    assert scale > 0
    assert np.abs(yl[:, j] - ys[:, j]).max() < 0.02 * scale


def test_singular_operating_point_is_a_clear_error():
    with pytest.raises(ValueError, match="cannot be held"):
        linearize(operating_point=OperatingPoint(velocity_mps=(5.0, 0.0, 0.0)))


def test_bad_arguments():
    with pytest.raises(TypeError, match="PlantConfig"):
        linearize("vita")
    with pytest.raises(TypeError, match="OperatingPoint"):
        linearize(operating_point=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="velocity_mps"):
        OperatingPoint(velocity_mps=(0.0, 1.0))
    with pytest.raises(TypeError, match="include_delay"):
        linearize(include_delay="yes")


def test_forward_speed_operating_point_trims():
    lin = linearization(operating_point=OperatingPoint(velocity_mps=(0.3, 0.0, 0.0)))
    assert lin.trim.residual < 1e-9
    assert np.asarray(lin.system.A).shape[0] == lin.system.nstates
