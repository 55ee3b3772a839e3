"""uuv_envs.analysis.design: each loop meets its phase margin on its channel (python-control's own
margin), respects the proportional-kick limit, and the sequential design holds the current's Munk mode."""

from __future__ import annotations

import math

import numpy as np
import pytest

control = pytest.importorskip("control")

from uuv_envs import PlantConfig  # noqa: E402
from uuv_envs.analysis import closed_loop, linearization, pid_controller  # noqa: E402
from uuv_envs.analysis.design import (  # noqa: E402
    ORDER,
    DesignOptions,
    available_command,
    design_gains,
    design_loop,
    predicted_iae,
)


def _pid(gains):
    kp, ki, kd = gains
    nf = PlantConfig().derivative_filter_rate
    return control.ss(control.tf([kd * nf + kp, kp * nf + ki, ki * nf], [1.0, nf, 0.0]))


@pytest.fixture(scope="module")
def lin():
    return linearization()


@pytest.fixture(scope="module")
def full():
    return design_gains()


def test_design_meets_the_phase_margin(lin):
    """A decoupled channel: python-control's own margin of the small state-space loop."""
    design = design_loop(lin.channel("z"), loop="z", filter_rate=100.0, available=100.0, step=3.0)
    assert min(design.gains) >= 0.0
    loop = lin.channel("z") * _pid(design.gains)
    gm, pm, wg, wc = control.margin(loop)
    assert pm == pytest.approx(60.0, abs=1.0)
    assert wc == pytest.approx(design.crossover, rel=0.02)
    assert design.worst_margin == pytest.approx(pm, abs=1.0)
    assert design.kick == pytest.approx(design.gains[0] * 3.0 / 100.0)
    cl = control.feedback(loop, 1)
    assert np.max(np.linalg.eigvals(np.asarray(cl.A)).real) < 0.0


@pytest.mark.slow
def test_a_tight_thruster_limit_lowers_kp_to_fit_the_kick(lin):
    loose = design_loop(lin.channel("z"), loop="z", filter_rate=100.0, available=1e6, step=3.0)
    limit = 0.5 * loose.gains[0] * 3.0  # half the loose design's proportional kick
    tight = design_loop(lin.channel("z"), loop="z", filter_rate=100.0, available=limit, step=3.0)
    assert tight.gains[0] * 3.0 <= limit * (1.0 + 1e-12)
    assert 0.0 < tight.kick <= 1.0


def test_an_unreachable_margin_is_a_clear_error():
    """s / (s + 1000) has a phase near +90 deg: a PID with non-negative gains (a positive real part) cannot
    bring the loop to -180 + 30 deg at any crossover."""
    channel = control.ss(control.tf([1.0, 0.0], [1.0, 1000.0]))
    with pytest.raises(ValueError, match=r"No PID for the 'z' loop .* 30 deg .* up to 50 rad/s"):
        design_loop(channel, loop="z", filter_rate=100.0, available=100.0, step=3.0)


def test_available_command_is_the_headroom_along_the_allocation_column():
    """From zero thrust every thruster has its full range; the binding one is the largest |column entry|."""
    plant = PlantConfig()
    th = plant.thrusters
    col = th.allocation_matrix[:, 0]
    expected = min(min(th.max_thrust_n, -th.min_thrust_n) / abs(a) for a in col if abs(a) > 1e-12)
    assert available_command(plant, np.zeros(th.n_thrusters), 0) == pytest.approx(expected, rel=1e-12)


def test_predicted_iae_of_an_integrator_loop_is_analytic():
    """G = 1 / s under P control kp = 2, no saturation: the error decays as exp(-2 t), IAE = step / 2."""
    g = (np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)), 0.0)
    iae = predicted_iae(g, (2.0, 0.0, 0.0), 100.0, 1.0, 1e9, horizon=10.0, dt=1e-3)
    assert iae == pytest.approx(0.5, rel=2e-3)
    # the command saturated at 0.5: the error falls at 0.5 per s until e = 0.25, a larger IAE (0.9375 + 0.125)
    assert predicted_iae(g, (2.0, 0.0, 0.0), 100.0, 1.0, 0.5, horizon=10.0, dt=1e-3) == pytest.approx(1.0625, rel=2e-3)
    assert predicted_iae(g, (2.0, 0.0, 0.0), 100.0, 1.0, 0.5, horizon=10.0, dt=1e-3) > iae


def test_options_are_validated():
    with pytest.raises(ValueError, match="phase_margin_deg"):
        DesignOptions(phase_margin_deg=95.0)
    with pytest.raises(TypeError, match="phase_margin_deg"):
        DesignOptions(phase_margin_deg="60")
    with pytest.raises(ValueError, match="phase_margin_floor_deg"):
        DesignOptions(phase_margin_floor_deg=70.0)
    with pytest.raises(ValueError, match="unstable_pole_factor"):
        DesignOptions(unstable_pole_factor=-1.0)
    with pytest.raises(TypeError):
        design_gains(phase_margn_deg=60.0)
    with pytest.raises(TypeError, match="'plant' parameter of design_gains"):
        design_gains("VITA-1")
    assert DesignOptions(phase_margin_deg=50).phase_margin_deg == 50.0


@pytest.mark.slow
def test_sequential_design_meets_the_phase_margin(full, lin):
    """z is designed with roll, pitch and yaw closed: python-control's margin on that channel's response."""
    gains, designs = full
    before = np.zeros(18)
    before[9:18] = gains[9:18]  # roll, pitch, yaw: closed before z
    closed = control.feedback(lin.system, pid_controller(before))
    loop = closed[2, 2] * _pid(gains[6:9])
    w = np.logspace(-2, 2, 4000)
    gm, pm, wg, wc = control.margin(control.frd(loop, w))
    assert pm == pytest.approx(60.0, abs=1.0)
    assert wc == pytest.approx(designs["z"].crossover, rel=0.02)
    assert ORDER.index("z") > ORDER.index("yaw")


@pytest.mark.slow
def test_every_loop_keeps_its_kick_and_margins(full):
    _, designs = full
    for loop, d in designs.items():
        assert 0.0 <= d.kick <= 1.0, loop
        assert 30.0 <= d.phase_margin <= 60.0, loop
        assert d.worst_margin >= 15.0 - 1e-9, loop
        assert np.all(d.gains >= 0.0), loop


@pytest.mark.slow
def test_full_design_is_stable_on_the_linear_model(full, lin):
    """Sequential loop closing keeps the MIMO linear closed loop stable (the current's Munk mode included)."""
    cl = closed_loop(lin.system, full[0])
    assert np.max(np.linalg.eigvals(np.asarray(cl.A)).real) < 0.0


@pytest.mark.slow
def test_yaw_crossover_lies_above_twice_the_munk_pole(full, lin):
    """The current's Munk moment makes the yaw channel (roll and pitch closed) open-loop unstable; a
    loop that must hold it crosses over above twice the pole (w_c > 2 p), not far below it."""
    gains, designs = full
    before = np.zeros(18)
    before[9:15] = gains[9:15]  # roll, pitch: closed before yaw
    channel = control.feedback(lin.system, pid_controller(before))[5, 5]
    pole = float(np.max(np.linalg.eigvals(np.asarray(channel.A)).real))
    assert pole > 1.0  # the nominal plant: the 0.7 m/s body current's sway-yaw mode
    assert designs["yaw"].unstable_pole == pytest.approx(pole, rel=1e-6)
    assert designs["yaw"].crossover >= 2.0 * pole
    loop = channel * _pid(gains[15:18])
    w = np.logspace(-2, 2, 4000)
    _, pm, _, wc = control.margin(control.frd(loop, w))
    assert pm >= 30.0  # the floor of the margin ladder
    cl = control.feedback(loop, 1)
    # no unstable mode left (the neutral ones at 0 are the positions' integrators, loops still open)
    assert np.max(np.linalg.eigvals(np.asarray(cl.A)).real) < 1e-6
    assert designs["roll"].unstable_pole == 0.0  # roll sees the Munk mode too weakly to own it
    assert not math.isnan(designs["roll"].worst_margin)


@pytest.mark.slow
def test_model_based_gains_complete_the_square(full):
    """The model-based gains complete the square at the 300 s cap."""
    from uuv_envs import SquareTask, simulate

    ep = simulate(full[0], SquareTask(max_duration_s=300.0))
    assert ep.completed
    assert ep.completion_time_s < 300.0


@pytest.mark.slow
def test_loops_select_slices_of_the_full_design(full):
    z, designs = design_gains(loops=("z", "roll"))
    np.testing.assert_array_equal(z, np.concatenate([full[0][6:9], full[0][9:12]]))
    assert tuple(designs) == ("z", "roll")
