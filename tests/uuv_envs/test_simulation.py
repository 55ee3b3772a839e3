"""simulate / simulate_batch: determinism, batch equivalence, trails, crashes, metrics and dt."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numba
import numpy as np
import pytest

from tests.conftest import full_gains
from uuv_envs import (
    MANUAL_GAINS,
    SEARCH_BOX,
    Episode,
    PlantConfig,
    SquareTask,
    StepTask,
    Trail,
    simulate,
    simulate_batch,
)
from uuv_envs.kernel import crash_penalty

SHORT_SQUARE = SquareTask(max_duration_s=20.0)


def _assert_trails_identical(a: Trail, b: Trail) -> None:
    for f in dataclasses.fields(Trail):
        x, y = getattr(a, f.name), getattr(b, f.name)
        assert x.shape == y.shape and np.array_equal(x, y), f.name


# ------------------------------------------------------------------ determinism
@pytest.mark.parametrize("task", [StepTask(dof="yaw"), StepTask(dof="x"), SquareTask()], ids=["yaw", "x", "square"])
def test_same_gains_give_identical_episodes(task):
    g = MANUAL_GAINS.copy()
    a = simulate(g, task, record_trail=True)
    b = simulate(g, task, record_trail=True)
    for f in dataclasses.fields(Episode):
        if f.name in ("trail", "wall_time_s"):
            continue
        assert getattr(a, f.name) == getattr(b, f.name), f.name
    _assert_trails_identical(a.trail, b.trail)


def test_recording_the_trail_does_not_change_the_episode():
    for task in (StepTask(dof="pitch"), SHORT_SQUARE):
        a = simulate(MANUAL_GAINS, task)
        b = simulate(MANUAL_GAINS, task, record_trail=True)
        assert a.trail is None and b.trail is not None
        assert (a.cost, a.log_cost, a.thrust_effort_ns, a.path_iae) == (b.cost, b.log_cost, b.thrust_effort_ns, b.path_iae)


def test_simulate_does_not_modify_its_inputs():
    g = np.array(MANUAL_GAINS)
    task = StepTask(dof="z")
    plant = PlantConfig()
    from uuv_envs.simulation import problem

    prob = problem(task, plant)
    packed = prob.packed_plant.copy(), prob.packed_task.copy()
    simulate(g, task, plant)
    simulate_batch(np.tile(g, (2, 1)), task, plant)
    assert np.array_equal(g, MANUAL_GAINS)
    assert not prob.packed_plant.flags.writeable and not prob.packed_task.flags.writeable
    assert np.array_equal(prob.packed_plant, packed[0]) and np.array_equal(prob.packed_task, packed[1])


@pytest.mark.parametrize("dof", ["x", "roll", "yaw"])
def test_simulate_batch_rows_identical_to_simulate_for_recorded_step_gains(step_runs, dof):
    """Recorded single-loop step evaluations: batch rows equal ``simulate`` bit for bit."""
    run = next(r for r in step_runs if r["dof"] == dof)
    g = full_gains(run)[:25]
    task = StepTask(dof=dof)
    b = simulate_batch(g, task)
    for i, row in enumerate(g):
        e = simulate(row, task)
        assert (e.cost, e.log_cost, e.thrust_effort_ns, e.path_iae) == (
            b.cost[i],
            b.log_cost[i],
            b.thrust_effort_ns[i],
            b.path_iae[i],
        ), i
        m = e.step_metrics
        assert (m.overshoot_pct, m.rise_time_s, m.settling_time_s, m.steady_state_error, m.peak) == tuple(
            b.step_metrics[k][i] for k in ("overshoot", "rise_time", "settling_time", "steady_state_error", "peak")
        )


_ORDER_SCRIPT = """
import sys, json
import numpy as np
from uuv_envs import SEARCH_BOX, SquareTask, StepTask, simulate, simulate_batch

rng = np.random.default_rng(0)
g = rng.uniform(SEARCH_BOX[:, 0], SEARCH_BOX[:, 1], size=(30, 18))
out = {}
for name, task in (("yaw", StepTask(dof="yaw")), ("square", SquareTask(max_duration_s=30.0))):
    if sys.argv[1] == "batch-first":
        b = simulate_batch(g, task)
        s = [simulate(row, task) for row in g]
    else:
        s = [simulate(row, task) for row in g]
        b = simulate_batch(g, task)
    out[name] = {"batch": b.log_cost.tolist(), "single": [e.log_cost for e in s]}
print(json.dumps(out))
"""


def _run_in_fresh_process(order: str) -> dict:
    res = subprocess.run([sys.executable, "-c", _ORDER_SCRIPT, order], capture_output=True, text=True, check=True, timeout=300)
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_simulate_batch_bit_identical_to_simulate_in_any_call_order(cached_kernels):
    first = _run_in_fresh_process("batch-first")
    second = _run_in_fresh_process("single-first")
    for name in ("yaw", "square"):
        assert first[name]["single"] == second[name]["single"]  # simulate itself is reproducible
    for name in ("yaw", "square"):
        assert second[name]["batch"] == second[name]["single"], name
        assert first[name]["batch"] == first[name]["single"], name


def test_simulate_and_simulate_batch_share_one_compiled_episode():
    """Every kernel call passes read-only inputs (as the batch kernel passes its rows): numba types a read-only array
    apart from a writable one, and each further signature is another compile of a whole episode kernel (about a
    minute, cold)."""
    from uuv_envs import kernel as K

    simulate(MANUAL_GAINS, StepTask(dof="yaw"))
    simulate_batch(np.tile(MANUAL_GAINS, (2, 1)), StepTask(dof="yaw"))
    assert len(K.run_episode.signatures) == 1, K.run_episode.signatures
    assert len(K.run_batch.signatures) == 1, K.run_batch.signatures


def test_simulate_batch_agrees_with_simulate_to_rounding():
    """Whatever the compiler does, batch and single episodes agree to rounding on regular episodes."""
    rng = np.random.default_rng(1)
    g = rng.uniform(SEARCH_BOX[:, 0], SEARCH_BOX[:, 1], size=(12, 18))
    for task in (StepTask(dof="yaw"), StepTask(dof="y"), SquareTask(max_duration_s=10.0)):
        b = simulate_batch(g, task)
        for i, row in enumerate(g):
            e = simulate(row, task)
            assert e.log_cost == pytest.approx(b.log_cost[i], rel=0, abs=1e-9)
            assert e.path_iae == pytest.approx(b.path_iae[i], rel=1e-9)
            assert e.thrust_effort_ns == pytest.approx(b.thrust_effort_ns[i], rel=1e-9)
            assert e.completed == b.completed[i] and e.crashed == b.crashed[i]


def test_simulate_batch_independent_of_thread_count_and_order():
    rng = np.random.default_rng(2)
    g = rng.uniform(SEARCH_BOX[:, 0], SEARCH_BOX[:, 1], size=(8, 18))
    task = SquareTask(max_duration_s=10.0)
    ref = simulate_batch(g, task)
    n = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = simulate_batch(g, task)
    finally:
        numba.set_num_threads(n)
    rev = simulate_batch(g[::-1], task)
    assert np.array_equal(ref.log_cost, one.log_cost) and np.array_equal(ref.path_iae, one.path_iae)
    assert np.array_equal(ref.log_cost, rev.log_cost[::-1])
    assert np.array_equal(ref.switch_times_s, rev.switch_times_s[::-1])


def test_simulate_batch_shapes_and_empty_batch():
    g = np.tile(MANUAL_GAINS, (3, 1))
    b = simulate_batch(g, StepTask(dof="roll"))
    assert len(b) == 3
    for name in ("cost", "log_cost", "completed", "completion_time_s", "crashed", "duration_s", "thrust_effort_ns", "path_iae"):
        assert getattr(b, name).shape == (3,), name
    assert b.switch_times_s.shape == (3, 0)
    assert set(b.step_metrics) == {"overshoot", "rise_time", "settling_time", "steady_state_error", "peak"}
    assert np.all(b.cost == b.cost[0])  # identical rows, identical results
    s = simulate_batch(g, SHORT_SQUARE)
    assert s.switch_times_s.shape == (3, 8) and s.step_metrics is None
    e = simulate_batch(np.zeros((0, 18)), StepTask(dof="x"))
    assert len(e) == 0 and e.cost.shape == (0,)


# ------------------------------------------------------------------ episode contents
def test_step_episode_fields_and_trail():
    task = StepTask(dof="yaw")
    ep = simulate(MANUAL_GAINS, task, record_trail=True)
    assert ep.completed and not ep.crashed
    assert ep.duration_s == 20.0 and ep.completion_time_s == 20.0
    assert ep.waypoints_reached == 0 and ep.switch_times_s == ()
    assert ep.path_iae == ep.cost and ep.log_cost == pytest.approx(math.log(ep.cost), rel=1e-14)
    assert ep.thrust_effort_ns > 0
    tr = ep.trail
    n = 8001  # 20 s at 400 Hz, both ends
    assert tr.t_s.shape == (n,) and tr.reference.shape == (n, 6) and tr.measurement.shape == (n, 6)
    assert tr.thrust_n.shape == (n, 8) and tr.switch_times_s.shape == (0,)
    assert np.allclose(np.diff(tr.t_s), 2.5e-3) and tr.t_s[0] == 0.0 and tr.t_s[-1] == pytest.approx(20.0)
    # the reference steps 5 deg in yaw at 1 s and is zero elsewhere
    before, after = tr.t_s < 1.0 - 1e-9, tr.t_s > 1.0 + 1e-9
    assert np.all(tr.reference[before] == 0.0)
    assert np.all(tr.reference[after, 5] == 5.0) and np.all(tr.reference[:, :5] == 0.0)
    # thrusts stay inside the saturation limits
    assert tr.thrust_n.max() <= 51.48 + 1e-9 and tr.thrust_n.min() >= -39.91 - 1e-9
    # the IAE is the integral of |r - y| of yaw: the 400 Hz trapezoid is close to the cost
    err = np.abs(tr.reference[:, 5] - tr.measurement[:, 5])
    assert np.trapezoid(err, tr.t_s) == pytest.approx(ep.cost, rel=2e-3)
    # the step metrics agree with the trail
    m = ep.step_metrics
    assert m.peak == pytest.approx(tr.measurement[after, 5].max(), rel=1e-3)
    assert m.overshoot_pct == pytest.approx(100 * (m.peak - 5.0) / 5.0, rel=1e-9)
    assert m.steady_state_error == pytest.approx(5.0 - tr.measurement[-1, 5], abs=1e-12)
    assert 0 < m.rise_time_s < math.inf and 0 < m.settling_time_s < 19.0
    outside = np.abs(tr.measurement[:, 5] / 5.0 - 1.0) > 0.02
    last_out = tr.t_s[np.flatnonzero(outside & after)[-1]] - 1.0
    assert m.settling_time_s == pytest.approx(last_out, abs=2.5e-3)


def test_square_episode_fields_and_trail():
    task = SquareTask(max_duration_s=300.0)
    ep = simulate(MANUAL_GAINS, task, record_trail=True)
    tr = ep.trail
    assert ep.completed and ep.step_metrics is None
    assert tr.switch_times_s.tolist() == list(ep.switch_times_s)
    assert tr.t_s[-1] <= ep.completion_time_s < tr.t_s[-1] + 2.5e-3
    wp = task.waypoint_array
    # the reference is the current waypoint and changes exactly at the switches
    for k, ts in enumerate(ep.switch_times_s[:-1]):
        i = int(np.searchsorted(tr.t_s, ts - 1e-12))  # first sample at or after the switch
        assert np.all(tr.reference[i - 1] == wp[k]) and np.all(tr.reference[i] == wp[k + 1]), k
    assert np.all(tr.reference[0] == wp[0])
    # at each switch the vehicle is within the switch radius of its waypoint
    for k, ts in enumerate(ep.switch_times_s):
        i = int(np.argmin(np.abs(tr.t_s - ts)))
        radius = task.final_radius if k == len(wp) - 1 else task.switch_radius
        assert np.linalg.norm(tr.measurement[i] - wp[k]) <= radius + 0.02
    info = ep.info()
    assert info["completion_time"] == ep.completion_time_s and info["waypoints_reached"] == 8
    assert isinstance(info["switch_times"], np.ndarray) and info["switch_times"].shape == (8,)


def test_uncompleted_square_reports_inf_completion_and_partial_waypoints():
    ep = simulate(MANUAL_GAINS, SquareTask(max_duration_s=30.0))
    assert not ep.completed and not ep.crashed
    assert ep.completion_time_s == math.inf and ep.duration_s == 30.0
    reached = [t for t in ep.switch_times_s if math.isfinite(t)]
    assert len(reached) == ep.waypoints_reached and 0 < ep.waypoints_reached < 8
    assert all(t == math.inf for t in ep.switch_times_s[ep.waypoints_reached :])


def test_square_log_cost_beyond_float_range():
    """eTxIAE is accumulated in log space: past e^709 the cost is inf but log_cost stays finite."""
    ep = simulate(np.zeros(18), SquareTask(max_duration_s=800.0))
    assert not ep.completed and not ep.crashed
    assert ep.cost == math.inf
    assert 780.0 < ep.log_cost < 820.0
    # and the same series over a shorter cap grows by the elapsed time in the log
    short = simulate(np.zeros(18), SquareTask(max_duration_s=600.0))
    assert math.isfinite(short.cost) and short.log_cost == pytest.approx(math.log(short.cost), rel=1e-12)
    assert ep.log_cost - short.log_cost == pytest.approx(200.0, abs=1.0)


def test_zero_gains_drift_with_the_current():
    """No control: the 0.7 m/s body-x current carries the vehicle along +x at (asymptotically) 0.7 m/s."""
    ep = simulate(np.zeros(18), StepTask(dof="y", duration_s=100.0), record_trail=True)
    x = ep.trail.measurement[:, 0]
    assert np.all(np.diff(x) >= 0) and x[-1] > 50.0
    speed = np.diff(x) / np.diff(ep.trail.t_s)
    assert np.all(np.diff(speed[: 40 * 400 : 400]) > 0)  # accelerating towards the current speed ...
    assert speed.max() < 0.7 + 1e-6 and speed[-1] == pytest.approx(0.7, rel=1e-4)  # ... never beyond
    # symmetric about the x-z plane: no sway, roll or yaw; the surge acceleration (m z_g coupling)
    # pitches it slightly and the restoring moment brings it back
    m = ep.trail.measurement
    assert np.abs(m[:, [1, 3, 5]]).max() < 1e-12
    assert 0.1 < np.abs(m[:, 4]).max() < 2.0 and abs(m[-1, 4]) < 0.01
    # with no current the vehicle stays put in x
    still = simulate(np.zeros(18), StepTask(dof="y"), PlantConfig(current_mps=(0.0, 0.0, 0.0)), record_trail=True)
    assert np.abs(still.trail.measurement[:, 0]).max() < 1e-9


# ------------------------------------------------------------------ crashes and divergence
def test_runaway_episode_crashes_with_the_documented_penalty():
    plant = PlantConfig(runaway_position_m=1.0, current_mps=(0.0, 0.0, 0.0))
    task = StepTask(dof="x")
    ep = simulate(MANUAL_GAINS, task, plant, record_trail=True)
    assert ep.crashed and not ep.completed and ep.completion_time_s == math.inf
    assert ep.duration_s < task.duration_s
    cost, log_cost = crash_penalty(task, plant)
    assert cost == 2 * (max(1.0, 180.0) + 3.0) * 20.0
    assert ep.cost == cost and ep.log_cost == log_cost
    assert np.abs(ep.trail.measurement[:, 0]).max() <= 1.0 + 1e-2
    sq = simulate(MANUAL_GAINS, SquareTask(), plant)
    assert sq.crashed and not sq.completed
    assert sq.log_cost == crash_penalty(SquareTask(), plant)[1]
    assert sq.log_cost == pytest.approx(100.0 + math.log(2 * (3 * 1.0 + 6 + 3 + 0 + 3 * 180.0)), rel=1e-12)


@pytest.mark.parametrize(
    "gains",
    [np.full(18, 1e12), np.full(18, 1e308), np.full(18, -1e308), -MANUAL_GAINS, -100 * MANUAL_GAINS, 1e3 * MANUAL_GAINS],
    ids=["1e12", "1e308", "-1e308", "negative", "negative-x100", "x1000"],
)
@pytest.mark.parametrize("task", [StepTask(dof="yaw"), StepTask(dof="x"), SquareTask(max_duration_s=20.0)], ids=str)
def test_divergent_gains_give_finite_costs_or_a_worse_crash(gains, task):
    ep = simulate(gains, task, record_trail=True)
    assert not math.isnan(ep.cost) and not math.isnan(ep.log_cost)
    assert math.isfinite(ep.log_cost) and math.isfinite(ep.cost)
    for v in ep.info().values():
        if isinstance(v, float):
            assert not math.isnan(v)
    assert np.all(np.isfinite(ep.trail.measurement)) and np.all(np.isfinite(ep.trail.thrust_n))
    cost, log_cost = crash_penalty(task, PlantConfig())
    if ep.crashed:
        assert (ep.cost, ep.log_cost) == (cost, log_cost)
    else:
        assert ep.log_cost < log_cost


@pytest.mark.slow
def test_crash_penalty_is_worse_than_every_recorded_episode(step_runs, square_run):
    for run in step_runs[:4]:
        task = StepTask(dof=run["dof"])
        b = simulate_batch(full_gains(run), task)
        assert not b.crashed.any()
        assert b.cost.max() < crash_penalty(task, PlantConfig())[0]
    worst = max(e["cost"] for e in square_run["evaluations"])
    assert math.log(worst) < crash_penalty(SquareTask(), PlantConfig())[1]


def test_gains_far_outside_the_box_are_simulated():
    g = SEARCH_BOX[:, 1] * 50.0
    ep = simulate(g, StepTask(dof="z"))
    assert math.isfinite(ep.cost) and not ep.crashed
    assert ep.cost != simulate(SEARCH_BOX[:, 1], StepTask(dof="z")).cost


# ------------------------------------------------------------------ integration step
@pytest.mark.parametrize("dt", [1.25e-3, 5e-4, 2.5e-4, 2.5e-3 / 3])
def test_valid_fine_steps_converge(dt):
    g = MANUAL_GAINS
    ref = simulate(g, StepTask(dof="pitch"), dt=1e-4).cost
    assert simulate(g, StepTask(dof="pitch"), dt=dt).cost == pytest.approx(ref, rel=5e-5)


def test_trail_sampled_at_control_rate_for_any_dt():
    a = simulate(MANUAL_GAINS, StepTask(dof="roll", duration_s=2.0), record_trail=True)
    b = simulate(MANUAL_GAINS, StepTask(dof="roll", duration_s=2.0), dt=5e-4, record_trail=True)
    assert np.array_equal(a.trail.t_s.round(12), b.trail.t_s.round(12)) and a.trail.t_s.shape == (801,)
    assert np.allclose(a.trail.measurement, b.trail.measurement, atol=1e-3)


def test_a_vehicle_carried_by_the_current_is_not_a_runaway():
    """Position loops off, the 0.7 m/s current carries the vehicle 70 m in 100 s.

    That is far beyond a 10 m runaway limit, but the runaway test allows the water's own drift
    (|current| t), so a vehicle that tracks its stepped DOF is not called crashed.
    """
    g = np.zeros(18)
    g[15:18] = MANUAL_GAINS[15:18]
    plant = PlantConfig(runaway_position_m=10.0)
    ep = simulate(g, StepTask(dof="yaw", duration_s=100.0), plant, record_trail=True)
    assert np.abs(ep.trail.measurement[:, :3]).max() > 50.0  # really carried away ...
    assert not ep.crashed and ep.completed and ep.duration_s == 100.0  # ... and not a crash
    assert abs(ep.trail.measurement[-1, 5] - 5.0) < 0.1  # yaw tracked
    # without the allowance (no current) a vehicle pushed past the limit by its own loops still crashes
    still = PlantConfig(runaway_position_m=1.0, current_mps=(0.0, 0.0, 0.0))
    assert simulate(MANUAL_GAINS, StepTask(dof="x"), still).crashed


def test_wall_time_takes_no_part_in_equality_or_info():
    """Timing is a measurement of the machine, kept out of equality and of info by default."""
    a = simulate(MANUAL_GAINS, StepTask(dof="x", duration_s=2.0))
    b = simulate(MANUAL_GAINS, StepTask(dof="x", duration_s=2.0))
    assert a.wall_time_s > 0 and b.wall_time_s > 0
    assert a == b and hash(a.cost) == hash(b.cost)
    assert "wall_time" not in a.info() and a.info(timing=True)["wall_time"] == a.wall_time_s
    assert dataclasses.replace(a, cost=a.cost + 1.0) != a  # equality still sees the outcome


# ------------------------------------------------------------------ durations, dt and bounded work
@pytest.mark.parametrize("duration", [0.5, 1.0])
def test_a_step_episode_must_last_beyond_its_step(duration):
    """Duration_s <= t_step_s scored every gain set 0.0; it must name duration_s."""
    with pytest.raises(ValueError, match="'duration_s' parameter of StepTask must be greater than t_step_s"):
        StepTask(dof="yaw", duration_s=duration)
    with pytest.raises(ValueError, match="'duration_s'"):
        gym_make_step(duration)


def gym_make_step(duration: float):
    import gymnasium as gym

    return gym.make("UUVStep-yaw", duration_s=duration)


def test_durations_that_leave_no_control_period_name_the_duration():
    """duration_s = 1.001 leaves 1 ms after the step, less than one 2.5 ms control period."""
    with pytest.raises(ValueError, match="'duration_s' parameter of simulate must leave at least one control period"):
        simulate(MANUAL_GAINS, StepTask(dof="yaw", duration_s=1.001))
    with pytest.raises(ValueError, match="'max_duration_s' parameter of simulate must be at least one control period"):
        simulate(MANUAL_GAINS, SquareTask(max_duration_s=0.001))
    with pytest.raises(ValueError, match="'max_duration_s'"):
        gym_make_square(0.001)


def gym_make_square(cap: float):
    import gymnasium as gym

    return gym.make("UUVSquare", max_duration_s=cap)


@pytest.mark.parametrize("dt", [1e-9, 1e-8])
def test_the_work_of_one_episode_is_bounded(dt):
    """Dt = 1e-9 ran for over 10 minutes; above MAX_STEPS it is an error naming dt."""
    from uuv_envs.simulation import MAX_STEPS

    steps = 20.0 / dt
    assert steps > MAX_STEPS
    with pytest.raises(ValueError, match="'dt' parameter of simulate must give at most") as exc:
        simulate(MANUAL_GAINS, StepTask(dof="yaw"), dt=dt)
    assert "MAX_STEPS" in str(exc.value)


_INTERRUPT_SCRIPT = """
import signal, sys, threading, time, os
import numpy as np
from uuv_envs import SquareTask, simulate
from uuv_envs.simulation import INTERRUPTIBLE_STEPS, MAX_STEPS

GAINS = np.zeros(18)  # no thrust: the square is never completed, so the episode runs to its cap
DT = 2.5e-5
LONG = SquareTask(max_duration_s=1200.0)  # 4.8e7 steps, just below MAX_STEPS
assert INTERRUPTIBLE_STEPS < LONG.max_duration_s / DT <= MAX_STEPS
simulate(GAINS, SquareTask(max_duration_s=1.0), dt=DT)  # compile / load the cache first
t0 = time.perf_counter()
simulate(GAINS, SquareTask(max_duration_s=LONG.max_duration_s / 100), dt=DT)  # 1 % of the long episode, inline
one_percent = time.perf_counter() - t0
sent = []

def interrupt_once_the_kernel_runs():
    while not any(t.name == "uuv_envs-kernel" and t.is_alive() for t in threading.enumerate()):
        time.sleep(0.001)
    sent.append(time.perf_counter())
    os.kill(os.getpid(), signal.SIGINT)

threading.Thread(target=interrupt_once_the_kernel_runs, daemon=True).start()
try:
    simulate(GAINS, LONG, dt=DT)
except KeyboardInterrupt:
    print("interrupted after", time.perf_counter() - sent[0], "one percent", one_percent, flush=True)
    sys.exit(0)
print("finished without interruption", flush=True)
sys.exit(1)
"""


def test_a_long_episode_stops_on_ctrl_c():
    """A long compiled call must raise KeyboardInterrupt promptly on SIGINT.

    The signal is sent once the kernel's helper thread runs an episode that cannot finish first
    (it never completes the square and runs 4.8e7 steps). The reaction (the kernel polls its abort
    flag every 1024 steps, the main thread wakes every 0.05 s) must take under 10 % of that
    episode's length, estimated in the same process (so under the same load) from 1 % of it.
    """
    proc = subprocess.run([sys.executable, "-c", _INTERRUPT_SCRIPT], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    words = proc.stdout.split()
    waited, one_percent = float(words[words.index("after") + 1]), float(words[words.index("percent") + 1])
    assert waited < 10.0 * one_percent, (waited, one_percent)


def test_the_kernel_polls_its_abort_flag():
    from uuv_envs.kernel import layout as L
    from uuv_envs.simulation import problem, run_problem_batch

    prob = problem(StepTask(dof="yaw"))
    g = np.tile(MANUAL_GAINS, (2, 1))
    out = np.zeros((2, L.O_SIZE))
    sw = np.zeros((2, 1))
    from uuv_envs import kernel as K

    abort, seeds = np.ones(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
    # read-only, as run_problem_batch passes them: writable ones compiled the batch kernel once more
    g.setflags(write=False)
    seeds.setflags(write=False)
    K.run_batch(g, prob.packed_plant, prob.packed_task, prob.waypoints, out, sw, abort, seeds)
    assert np.all(out[:, L.O_ABORTED] == 1.0) and np.all(out[:, L.O_T_END] == 0.0)
    ok = run_problem_batch(g, prob)
    assert np.all(ok.cost > 0) and not ok.crashed.any()
