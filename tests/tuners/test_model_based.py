"""tuners.backends.model_based: the design meets its phase margin on the linear channel (python-control's
own margin), respects the proportional-kick limit, and runs as a one-point optimiser."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

control = pytest.importorskip("control")

import tuners  # noqa: E402
from tuners.backends.model_based import ModelBased, design_gains  # noqa: E402
from tuners.plans import Stage  # noqa: E402
from uuv_envs import PlantConfig  # noqa: E402
from uuv_envs.analysis import linearization  # noqa: E402


@pytest.fixture(scope="module")
def z_design():
    return design_gains(loops=("z",))


def _pid(gains):
    kp, ki, kd = gains
    nf = PlantConfig().derivative_filter_rate
    return control.ss(control.tf([kd * nf + kp, kp * nf + ki, ki * nf], [1.0, nf, 0.0]))


def test_sequential_design_meets_the_phase_margin(z_design):
    """z is designed with roll, pitch and yaw closed: python-control's margin on that channel's response."""
    from uuv_envs.analysis import pid_controller

    gains, designs = z_design
    full, _ = design_gains()
    before = np.zeros(18)
    before[9:18] = full[9:18]  # roll, pitch, yaw: closed before z
    closed = control.feedback(linearization().system, pid_controller(before))
    loop = closed[2, 2] * _pid(gains)
    w = np.logspace(-2, 2, 4000)
    gm, pm, wg, wc = control.margin(control.frd(loop, w))
    assert pm == pytest.approx(60.0, abs=1.0)
    assert wc == pytest.approx(designs["z"].crossover, rel=0.02)


def test_design_meets_the_phase_margin():
    """A decoupled channel: python-control's own margin of the small state-space loop."""
    from tuners.backends.model_based import design_loop

    lin = linearization()
    design = design_loop(lin.channel("z"), loop="z", filter_rate=100.0, available=100.0, step=3.0)
    gains, designs = design.gains, {"z": design}
    assert min(gains) >= 0.0
    loop = linearization().channel("z") * _pid(gains)
    gm, pm, wg, wc = control.margin(loop)
    assert pm == pytest.approx(60.0, abs=1.0)
    assert wc == pytest.approx(designs["z"].crossover, rel=0.02)
    cl = control.feedback(loop, 1)
    assert np.max(np.linalg.eigvals(np.asarray(cl.A)).real) < 0.0


def test_proportional_kick_fits_the_thrusters(z_design):
    _, designs = z_design
    assert 0.0 < designs["z"].kick <= 1.0


def test_one_point_then_stop(z_design):
    tuners.register_optimizer("model-based", "tuners.backends.model_based:ModelBased", overwrite=True)
    stage = Stage(name="z", env_id="UUVStep-z", max_evaluations=5, env_kwargs={"duration_s": 5.0})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the design may lie outside the paper's narrow z box
        res = tuners.run_stage(stage, "model-based", seed=0)
    assert res.n_evaluations == 1
    assert res.stop_reason == "optimizer"


def test_outside_box_is_reported(z_design):
    from types import SimpleNamespace

    from tuners.space import SearchSpace
    from uuv_envs.gains import gain_labels, search_box

    space = SearchSpace.from_box(gain_labels(("z",)), search_box(("z",)))
    ctx = SimpleNamespace(space=space, stage=SimpleNamespace(loops=("z",)), env=SimpleNamespace(plant=PlantConfig()))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        opt = ModelBased(context=ctx, seed=0)
    x = opt.ask(4)
    assert x.shape == (1, 3) and np.all((x >= 0) & (x <= 1))
    assert opt.ask(1).shape == (0, 3)
    g = z_design[0]
    lo, hi = search_box(("z",)).T
    outside = [n for n, v, a, b in zip(space.names, g, lo, hi) if not a <= v <= b]
    assert opt.outside_box == tuple(outside)
    assert bool(caught) == bool(outside)


def test_full_design_is_stable_on_the_linear_model():
    """Sequential loop closing keeps the MIMO linear closed loop stable (the current's Munk mode included)."""
    from uuv_envs.analysis import closed_loop

    full, _ = design_gains()
    cl = closed_loop(linearization().system, full)
    assert np.max(np.linalg.eigvals(np.asarray(cl.A)).real) < 0.0


def test_options_are_validated():
    tuners.register_optimizer("model-based", "tuners.backends.model_based:ModelBased", overwrite=True)
    with pytest.raises(ValueError, match="phase_margin_deg"):
        tuners.check_options("model-based", {"phase_margin_deg": 95.0})
    with pytest.raises(TypeError):
        tuners.check_options("model-based", {"phase_margin_deg": "60"})
    with pytest.raises((TypeError, ValueError)):
        tuners.check_options("model-based", {"phase_margn_deg": 60.0})


def test_yaw_crossover_lies_above_twice_the_munk_pole():
    """The current's Munk moment makes the yaw channel (roll and pitch closed) open-loop unstable; a
    loop that must hold it crosses over above twice the pole (w_c > 2 p), not far below it."""
    from uuv_envs.analysis import pid_controller

    full, designs = design_gains()
    before = np.zeros(18)
    before[9:15] = full[9:15]  # roll, pitch: closed before yaw
    channel = control.feedback(linearization().system, pid_controller(before))[5, 5]
    pole = float(np.max(np.linalg.eigvals(np.asarray(channel.A)).real))
    assert pole > 1.0  # the SPEC's plant: the 0.7 m/s body current's sway-yaw mode
    assert designs["yaw"].crossover >= 2.0 * pole
    loop = channel * _pid(full[15:18])
    w = np.logspace(-2, 2, 4000)
    _, pm, _, wc = control.margin(control.frd(loop, w))
    assert pm >= 30.0  # the floor of the margin ladder
    cl = control.feedback(loop, 1)
    # no unstable mode left (the neutral ones at 0 are the positions' integrators, loops still open)
    assert np.max(np.linalg.eigvals(np.asarray(cl.A)).real) < 1e-6


def test_model_based_gains_complete_the_square():
    """Issue 8: the model-based gains must at least complete the square at the 300 s cap."""
    from uuv_envs import SquareTask, simulate

    full, _ = design_gains()
    ep = simulate(full, SquareTask(max_duration_s=300.0))
    assert ep.completed
    assert ep.completion_time_s < 300.0


def test_new_options_are_validated():
    tuners.register_optimizer("model-based", "tuners.backends.model_based:ModelBased", overwrite=True)
    with pytest.raises(ValueError, match="phase_margin_floor_deg"):
        tuners.check_options("model-based", {"phase_margin_floor_deg": 70.0})
    with pytest.raises(ValueError, match="unstable_pole_factor"):
        tuners.check_options("model-based", {"unstable_pole_factor": -1.0})
