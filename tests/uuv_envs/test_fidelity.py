"""Fidelity against the original Simulink model: the 1,674 recorded evaluations and the SPEC figures.

All at the default integration step (one RK4 step per 2.5 ms control period) unless stated.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from tests.conftest import full_gains, recorded_costs
from uuv_envs import DOFS, MANUAL_GAINS, SquareTask, StepTask, simulate, simulate_batch

DT = 2.5e-3
STEP_RTOL = 5e-4  # per evaluation
STEP_MEDIAN_RTOL = 1e-5  # over all step evaluations (measured ~7e-7)
CONVERGENCE_RTOL = 1e-3  # cost at dt vs dt/2: above this the episode is not converged in dt
# The one measured exception: roll, run '2', evaluation 167, a divergent tumbling episode.
CHAOTIC = {("roll", "2", 167)}


@pytest.fixture(scope="module")
def step_results(step_runs):
    """Per step run: recorded costs, ours at dt and ours at dt / 2."""
    out = []
    for run in step_runs:
        g = full_gains(run)
        task = StepTask(dof=run["dof"])
        a = simulate_batch(g, task, dt=DT)
        b = simulate_batch(g, task, dt=DT / 2)
        out.append((run, g, recorded_costs(run), a, b))
    return out


def test_reference_data_is_complete(simulink_runs, step_runs, square_run):
    n = sum(len(r["evaluations"]) for r in simulink_runs)
    assert n == 1674
    assert sum(len(r["evaluations"]) for r in step_runs) == 1363
    assert len(square_run["evaluations"]) == 311
    assert {r["dof"] for r in step_runs} == set(DOFS)
    for r in simulink_runs:
        assert len(r["base_gains"]) == 18 and len(r["tuned_mask"]) == 18
        assert all(len(e["gains"]) == sum(r["tuned_mask"]) for e in r["evaluations"])


def test_step_costs_converged_in_dt_except_the_chaotic_episode(step_results):
    """Only the documented tumbling episode changes by more than 1e-3 when dt is halved."""
    unconverged = set()
    for run, _, _, a, b in step_results:
        assert not a.crashed.any() and not b.crashed.any()
        conv = np.abs(a.cost - b.cost) / np.abs(b.cost)
        unconverged |= {(run["dof"], run["run"], int(i)) for i in np.flatnonzero(conv > CONVERGENCE_RTOL)}
    assert unconverged == CHAOTIC


def test_every_converged_step_evaluation_matches_simulink(step_results):
    errors = []
    worst = (0.0, None)
    for run, _, rec, a, b in step_results:
        converged = np.abs(a.cost - b.cost) / np.abs(b.cost) <= CONVERGENCE_RTOL
        rel = np.abs(a.cost - rec) / rec
        errors.append(rel[converged])
        i = int(np.argmax(np.where(converged, rel, -1.0)))
        if rel[i] > worst[0]:
            worst = (float(rel[i]), (run["dof"], run["run"], i))
        bad = np.flatnonzero(converged & (rel > STEP_RTOL))
        assert bad.size == 0, (
            f"{run['dof']} run {run['run']}: evaluations {bad.tolist()} off by {rel[bad].tolist()} "
            f"(ours {a.cost[bad].tolist()}, Simulink {rec[bad].tolist()})"
        )
    rel_all = np.concatenate(errors)
    assert rel_all.size == 1363 - len(CHAOTIC)
    median = float(np.median(rel_all))
    print(
        f"\n[fidelity] step evaluations: n={rel_all.size}, max rel. error {worst[0]:.3e} at {worst[1]}, "
        f"median {median:.3e}, 99th percentile {np.quantile(rel_all, 0.99):.3e}"
    )
    assert median <= STEP_MEDIAN_RTOL


def test_chaotic_roll_episode_brackets_the_recorded_cost(step_runs):
    """Roll run '2' evaluation 167 tumbles: its cost depends on dt by ~5 %, no single value is right.

    The recorded Simulink cost must lie inside the range our integrator spans as dt shrinks, and
    the fine-step result must be close to it. (A 5e-4 bound at dt = 1e-4 was proposed; measured
    here the error at dt = 1e-4 is 3.2e-3, see the printed figures.)
    """
    (run,) = [r for r in step_runs if r["dof"] == "roll" and r["run"] == "2"]
    g = full_gains(run)[167]
    rec = recorded_costs(run)[167]
    task = StepTask(dof="roll")
    dts = (2.5e-3, 1.25e-3, 5e-4, 2.5e-4, 1e-4)
    costs = {dt: simulate(g, task, dt=dt) for dt in dts}
    assert not any(e.crashed for e in costs.values())
    values = np.array([e.cost for e in costs.values()])
    print(
        "\n[fidelity] chaotic roll episode (run 2, eval 167): recorded "
        f"{rec:.4f}; ours "
        + ", ".join(f"dt={dt:g}: {c:.4f}" for dt, c in zip(dts, values))
        + f"; rel. error at dt=1e-4: {abs(values[-1] - rec) / rec:.3e}"
    )
    # it is genuinely unconverged: the spread across dt is several per cent
    assert (values.max() - values.min()) / rec > 0.02
    assert values.min() <= rec <= values.max()
    assert abs(values[-1] - rec) / rec <= 1e-2


@pytest.fixture(scope="module")
def square_results(square_run):
    g = full_gains(square_run)
    return g, recorded_costs(square_run), simulate_batch(g, SquareTask())


def test_square_log_costs_match_simulink(square_results):
    _, rec, b = square_results
    assert not b.crashed.any()
    assert np.all(np.isfinite(b.log_cost))
    nc = ~b.completed
    assert nc.sum() >= 300  # all but a handful run to the 100 s cap
    err = np.abs(b.log_cost - np.log(rec))[nc]
    median = float(np.median(err))
    within = float(np.mean(err <= 1e-3))
    print(
        f"\n[fidelity] square (not completed, n={nc.sum()}): median |dlog cost| {median:.3e}, "
        f"{100 * within:.1f} % within 1e-3, max {err.max():.3e}"
    )
    assert median <= 1e-4
    assert within >= 0.85


def test_square_best_evaluation_completes_like_simulink(square_results):
    g, rec, b = square_results
    i = int(np.argmin(rec))
    assert b.completed[i] and not b.crashed[i]
    assert b.waypoints_reached[i] == 8
    assert abs(b.completion_time_s[i] - 47.05) <= 0.2
    # its eTxIAE is dominated by e^t at completion, so the cost agrees within a few per cent
    assert abs(b.log_cost[i] - math.log(rec[i])) <= 0.1
    # and the single-episode path agrees (completion time to the check interval)
    ep = simulate(g[i], SquareTask())
    assert ep.completed and abs(ep.completion_time_s - b.completion_time_s[i]) <= 1e-3
    print(f"\n[fidelity] square best evaluation: completed at {b.completion_time_s[i]:.4f} s (Simulink ~47.05 s)")


def test_manual_gains_square_300s():
    ep = simulate(MANUAL_GAINS, SquareTask(max_duration_s=300.0))
    assert ep.completed and not ep.crashed
    assert ep.waypoints_reached == 8
    assert abs(ep.completion_time_s - 158.9) <= 0.3
    assert ep.switch_times_s[-1] == ep.completion_time_s
    assert np.all(np.diff(ep.switch_times_s) > 0)
    assert 2.413e68 / 2 <= ep.cost <= 2.413e68 * 2
    assert ep.log_cost == pytest.approx(math.log(ep.cost), rel=1e-12)
    print(f"\n[fidelity] manual gains, square 300 s: completed at {ep.completion_time_s:.4f} s, eTxIAE {ep.cost:.4e}")


SPEC_MANUAL_STEP_IAE = {"x": 5.2481, "y": 5.3761, "z": 3.3246, "roll": 4.4207, "pitch": 4.4659, "yaw": 4.6279}


@pytest.mark.parametrize("dof", DOFS)
def test_manual_gains_step_iae_in_stage_context(dof):
    """The manual gains in each stage's paper context (the gym defaults) give the SPEC IAEs."""
    env = gym.make(f"UUVStep-{dof}")
    env.reset(seed=0)
    sl = slice(3 * DOFS.index(dof), 3 * DOFS.index(dof) + 3)
    _, reward, terminated, truncated, info = env.step(MANUAL_GAINS[sl])
    expected = SPEC_MANUAL_STEP_IAE[dof]
    assert terminated and not truncated and not info["crashed"]
    assert abs(info["cost"] - expected) / expected <= 5e-4, info["cost"]
    assert reward == -info["cost"]
