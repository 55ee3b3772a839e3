"""What the controller measures: noise and extra delay on the outputs (PlantConfig), and the ISE/ITAE costs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uuv_envs import MANUAL_GAINS, PlantConfig, StepTask, VehicleParams, simulate, simulate_batch

NEUTRAL = dict(current_mps=(0.0, 0.0, 0.0), vehicle=VehicleParams(volume_m3=25.0 / 1028.0))
YAW_ONLY = np.zeros(18)
YAW_ONLY[15:18] = MANUAL_GAINS[15:18]


@pytest.mark.parametrize("dof", ["x", "yaw"])
def test_ise_and_itae_of_an_unanswered_step_are_analytic(dof):
    """A neutral vehicle at rest with zero gains never moves: e = A on (1, 20] s.

    IAE = 19 A, ISE = 19 A^2 and ITAE = A (20^2 - 1^2) / 2, exactly (the trapezoids of a
    constant, with the one-sided reference at the step).
    """
    task = StepTask(dof=dof)
    a = task.step_size
    ep = simulate(np.zeros(18), task, PlantConfig(**NEUTRAL))
    assert ep.cost == pytest.approx(19.0 * a, rel=1e-12)
    assert ep.ise == pytest.approx(19.0 * a * a, rel=1e-12)
    assert ep.itae == pytest.approx(a * (400.0 - 1.0) / 2.0, rel=1e-12)
    info = ep.info()
    assert info["ise"] == ep.ise and info["itae"] == ep.itae


def test_ise_and_itae_are_consistent_with_the_iae_of_a_real_response():
    """Trapezoids over the 400 Hz trail (the integration grid at the default dt), docs/model.md section 2.5's convention.

    Each interval [t_k-1, t_k] uses the reference in effect over it (the trail's reference at
    t_k-1) at both ends, so the step at 1 s counts from the right of it only.
    """
    ep = simulate(MANUAL_GAINS, StepTask(dof="yaw"), record_trail=True)
    r, y, t = ep.trail.reference[:, 5], ep.trail.measurement[:, 5], ep.trail.t_s
    left, right, h = np.abs(r[:-1] - y[:-1]), np.abs(r[:-1] - y[1:]), np.diff(t)
    iae = np.sum(0.5 * h * (left + right))
    ise = np.sum(0.5 * h * (left**2 + right**2))
    itae = np.sum(0.5 * h * (t[:-1] * left + t[1:] * right))
    assert ep.cost == pytest.approx(iae, rel=1e-9)  # the same grid and rule: rounding only
    assert ep.ise == pytest.approx(ise, rel=1e-9)
    assert ep.itae == pytest.approx(itae, rel=1e-9)
    assert ep.itae >= 1.0 * ep.cost  # every error of a step counts from t >= 1 s


@pytest.mark.slow
def test_noise_is_reproducible_by_seed_and_changes_the_cost():
    plant = PlantConfig(measurement_noise_std=(0.0, 0.0, 0.0, 0.0, 0.0, 0.5))
    task = StepTask(dof="yaw")
    clean = simulate(YAW_ONLY, task)
    a = simulate(YAW_ONLY, task, plant, noise_seed=7)
    b = simulate(YAW_ONLY, task, plant, noise_seed=7)
    c = simulate(YAW_ONLY, task, plant, noise_seed=8)
    assert a == b  # the same seed reproduces the episode bit for bit
    assert a.cost != c.cost and a.cost != clean.cost
    assert abs(a.cost - clean.cost) < 0.5 * clean.cost  # 0.5 deg noise perturbs, it does not wreck, the loop


def test_noise_on_a_loop_without_gains_changes_nothing():
    """The controller's output for a loop with zero gains is zero whatever it measures."""
    plant = PlantConfig(measurement_noise_std=(0.3, 0.3, 0.0, 0.0, 0.0, 0.0))  # x and y: their gains are 0
    task = StepTask(dof="yaw")
    assert simulate(YAW_ONLY, task, plant, noise_seed=3).cost == simulate(YAW_ONLY, task).cost


def test_a_measurement_delay_degrades_a_tuned_loop_and_spares_an_untuned_one():
    task = StepTask(dof="yaw")
    clean = simulate(YAW_ONLY, task)
    delayed = simulate(YAW_ONLY, task, PlantConfig(measurement_delay_s=0.1))
    assert delayed.cost > clean.cost  # a 0.1 s lag in the yaw loop: later correction, more error
    assert delayed.step_metrics.overshoot_pct >= clean.step_metrics.overshoot_pct
    still = simulate(np.zeros(18), task, PlantConfig(measurement_delay_s=0.1))
    assert still.cost == simulate(np.zeros(18), task).cost


@pytest.mark.slow
def test_batches_carry_plants_and_seeds_bit_for_bit():
    plant = PlantConfig(measurement_noise_std=(0.05,) * 3 + (0.2,) * 3, measurement_delay_s=0.005)
    task = StepTask(dof="yaw")
    g = np.tile(MANUAL_GAINS, (4, 1))
    b = simulate_batch(g, task, plant, noise_seed=[1, 2, 3, 4])
    for i, s in enumerate([1, 2, 3, 4]):
        assert b.cost[i] == simulate(MANUAL_GAINS, task, plant, noise_seed=s).cost
    assert len(set(b.cost.tolist())) == 4
    with pytest.raises(ValueError, match="'noise_seed'"):
        simulate_batch(g, task, plant, noise_seed=[1, 2])
    with pytest.raises(ValueError, match="'noise_seed'"):
        simulate(MANUAL_GAINS, task, plant, noise_seed=-1)
    with pytest.raises(TypeError, match="'noise_seed'"):
        simulate(MANUAL_GAINS, task, plant, noise_seed=1.5)


@pytest.mark.parametrize(
    ("changes", "name", "exc"),
    [
        (dict(measurement_delay_s=0.001), "measurement_delay_s", ValueError),  # not a whole number of periods
        (dict(measurement_delay_s=-0.0025), "measurement_delay_s", ValueError),
        (dict(measurement_noise_std=(0.1,) * 5), "measurement_noise_std", ValueError),
        (dict(measurement_noise_std=(-0.1,) * 6), "measurement_noise_std", ValueError),
    ],
)
def test_measurement_fields_are_validated(changes, name, exc):
    with pytest.raises(exc, match=f"'{name}'"):
        dataclasses.replace(PlantConfig(), **changes)
