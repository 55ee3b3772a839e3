"""Python entry points to the compiled episode kernel: one episode, or a batch across cores.

>>> from uuv_envs import simulate, StepTask, MANUAL_GAINS
>>> ep = simulate(MANUAL_GAINS, StepTask(dof="yaw"))
>>> round(ep.cost, 3)  # IAE of yaw, deg s
5.403

Every call is bounded (at most :data:`MAX_STEPS` integration steps per episode) and a long one
stays interruptible: above :data:`INTERRUPTIBLE_STEPS` steps in all, the kernel runs in a helper
thread (it releases the GIL) and polls an abort flag, so Ctrl-C stops it within milliseconds and
raises ``KeyboardInterrupt`` in the caller.
"""

from __future__ import annotations

import functools
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from uuv_envs import kernel as K
from uuv_envs.episode import Episode, EpisodeBatch, StepMetrics, Trail
from uuv_envs.gains import GAIN_LABELS
from uuv_envs.kernel import layout as L
from uuv_envs.params import PlantConfig
from uuv_envs.tasks import SquareTask, StepTask, Task
from uuv_envs.validation import as_gain_array, as_gain_matrix, check_real

__all__ = [
    "DEFAULT_DT",
    "MAX_STEPS",
    "INTERRUPTIBLE_STEPS",
    "Problem",
    "StepMetrics",
    "Trail",
    "Episode",
    "EpisodeBatch",
    "check_dt",
    "problem",
    "simulate",
    "simulate_batch",
    "run_problem",
]

#: Default integration step, s: one RK4 step per 2.5 ms control period.
DEFAULT_DT = 0.0025
#: Largest number of integration steps of one episode (``duration / dt``): about 10 s of compute.
MAX_STEPS = 50_000_000
#: Calls of more integration steps than this (over all episodes) run interruptibly.
INTERRUPTIBLE_STEPS = 1_000_000


def _duration_name(task: Task) -> str:
    return "duration_s" if isinstance(task, StepTask) else "max_duration_s"


def check_dt(dt: float, task: Task, plant: PlantConfig, owner: str = "simulate") -> float:
    """Validate an integration step for a task and plant, and the episode length it implies.

    The episode must last at least one control period (and, for a step task, leave at least one
    control period after the step); ``dt`` must be positive, divide the control period, the step
    time and the duration into whole numbers of steps, and give at most :data:`MAX_STEPS` steps.
    """
    dt = check_real(dt, "dt", owner, low=0.0, low_open=True)
    period = plant.control_period_s
    dname = _duration_name(task)
    if isinstance(task, StepTask):
        if task.duration_s - task.t_step_s < period * (1 - 1e-9):
            raise ValueError(
                f"The 'duration_s' parameter of {owner} must leave at least one control period ({period:g} s) "
                f"after the step at t_step_s = {task.t_step_s:g} s, or every gain set scores the same. "
                f"Got {task.duration_s!r} instead."
            )
    elif task.duration_s < period * (1 - 1e-9):
        raise ValueError(
            f"The 'max_duration_s' parameter of {owner} must be at least one control period ({period:g} s). "
            f"Got {task.duration_s!r} instead."
        )
    times = {"control_period_s": period, dname: task.duration_s}
    if isinstance(task, StepTask):
        times["t_step_s"] = task.t_step_s
    for name, value in times.items():
        ratio = value / dt
        if ratio < 1 - 1e-9 and name == "control_period_s" or abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
            raise ValueError(
                f"The 'dt' parameter of {owner} must divide {name} = {value:g} s into a whole number of "
                f"steps (for example 2.5e-3, 1.25e-3, 5e-4 or 1e-4). Got {dt!r} instead."
            )
    n_steps = round(task.duration_s / dt)
    if n_steps > MAX_STEPS:
        raise ValueError(
            f"The 'dt' parameter of {owner} must give at most {MAX_STEPS:.0e} integration steps per episode "
            f"(uuv_envs.simulation.MAX_STEPS); {dname} = {task.duration_s:g} s needs dt >= "
            f"{task.duration_s / MAX_STEPS:.3g} s. Got {dt!r} ({n_steps:.3g} steps) instead."
        )
    return dt


@dataclass(frozen=True, eq=False)
class Problem:
    """A task and a plant packed for the kernel at one ``dt``: everything an episode reads.

    Build it with :func:`problem` (cached); the environments build theirs once.

    Attributes
    ----------
    task : StepTask or SquareTask
    plant : PlantConfig
    dt : float
        Integration step, s.
    packed_plant : ndarray, shape (1, P)
    packed_task : ndarray, shape (T_SIZE,)
    waypoints : ndarray, shape (n_wp, 6)
    n_steps : int
        Integration steps of a full episode.
    n_record : int
        Trail samples of a full episode (400 Hz).
    measured : bool
        The plant has measurement noise or delay (the kernel variant that models them runs).
    """

    task: Task
    plant: PlantConfig
    dt: float
    packed_plant: np.ndarray
    packed_task: np.ndarray
    waypoints: np.ndarray
    n_steps: int
    n_record: int
    measured: bool = False

    @property
    def is_step(self) -> bool:
        """True for a step task."""
        return isinstance(self.task, StepTask)


_DEFAULT_PLANT = PlantConfig()


@functools.lru_cache(maxsize=64)
def _packed_plant(plant: PlantConfig) -> np.ndarray:
    p = K.pack_plant(plant)[None, :]
    p.setflags(write=False)
    return p


@functools.lru_cache(maxsize=256)
def _problem(task: Task, plant: PlantConfig, dt: float) -> Problem:
    t, w = K.pack_task(task, plant, dt)
    return Problem(
        task=task,
        plant=plant,
        dt=dt,
        packed_plant=_packed_plant(plant),
        packed_task=t,
        waypoints=w,
        n_steps=int(round(task.duration_s / dt)),
        n_record=int(round(task.duration_s / plant.control_period_s)) + 1,
        measured=_measured(_packed_plant(plant)),
    )


def _measured(plants: np.ndarray) -> bool:
    """True if any packed plant (rows of ``plants``) has measurement noise or delay."""
    return bool(np.any(plants[:, L.P_NOISE : L.P_NOISE + 6] > 0.0) or np.any(plants[:, L.P_MDELAY] > 0.0))


def _check_plant_task(plant: object, task: object, owner: str) -> PlantConfig:
    if not isinstance(task, (StepTask, SquareTask)):
        raise TypeError(f"The 'task' parameter of {owner} must be a StepTask or a SquareTask. Got {task!r} instead.")
    if plant is None:
        return _DEFAULT_PLANT
    if not isinstance(plant, PlantConfig):
        raise TypeError(f"The 'plant' parameter of {owner} must be a PlantConfig or None. Got {plant!r} instead.")
    return plant


def problem(task: Task, plant: PlantConfig | None = None, *, dt: float = DEFAULT_DT, owner: str = "simulate") -> Problem:
    """Validate and pack ``task`` on ``plant`` at ``dt`` (cached: tasks and plants are frozen)."""
    plant = _check_plant_task(plant, task, owner)
    dt = check_dt(dt, task, plant, owner)
    return _problem(task, plant, dt)


def _interruptible(call: Callable[[np.ndarray], None], total_steps: int) -> None:
    """Run ``call(abort)``; a long call runs in a helper thread so that Ctrl-C can stop it."""
    abort = np.zeros(1, dtype=np.int64)
    if total_steps <= INTERRUPTIBLE_STEPS:
        call(abort)
        return
    import numba  # here, not at import: numba loads with the compiled kernel, on its first use

    threads = numba.get_num_threads()  # numba's thread count is per thread: hand it over
    error: list[BaseException] = []

    def target() -> None:
        try:
            numba.set_num_threads(threads)
            call(abort)
        except BaseException as exc:  # pragma: no cover - the kernel does not raise
            error.append(exc)

    worker = threading.Thread(target=target, name="uuv_envs-kernel", daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.05)
    except KeyboardInterrupt:
        abort[0] = 1
        worker.join()
        raise
    if error:  # pragma: no cover
        raise error[0]


def _check_seed(seed: object, owner: str) -> int:
    from uuv_envs.validation import check_int

    return check_int(seed, "noise_seed", owner, low=0, high=2**32 - 1)


def run_problem(gains: np.ndarray, prob: Problem, *, record_trail: bool = False, noise_seed: int = 0) -> Episode:
    """One episode of a packed problem with already validated gains (shape (18,), float64).

    The fast path of the environments; :func:`simulate` validates and then calls this.
    ``noise_seed`` seeds the measurement noise (if the plant has any).
    """
    n_thr = prob.plant.thrusters.n_thrusters
    n_rec = prob.n_record if record_trail else 0
    rec_t = np.zeros(n_rec)
    rec_ref = np.zeros((n_rec, 6))
    rec_meas = np.zeros((n_rec, 6))
    rec_thr = np.zeros((n_rec, n_thr))
    rec_cmd = np.zeros((n_rec, n_thr))
    out = np.zeros((1, L.O_SIZE))
    switch = np.zeros((1, prob.waypoints.shape[0]))
    p = prob.packed_plant[0]
    # read-only gains, as the batch kernel passes its rows to this kernel: numba types a read-only
    # array apart from a writable one, and writable gains here compiled the episode kernel a
    # second time (60-70 s cold) beside the batch's (see run_problem_batch)
    gains = _read_only(gains)

    kernel = K.run_episode_measured if prob.measured else K.run_episode

    def call(abort: np.ndarray) -> None:
        kernel(
            gains, p, prob.packed_task, prob.waypoints, out[0], switch[0], rec_t, rec_ref, rec_meas, rec_thr, rec_cmd, abort,
            noise_seed,
        )

    t0 = time.perf_counter()
    _interruptible(call, prob.n_steps)
    wall = time.perf_counter() - t0
    trail = None
    if record_trail:
        m = int(out[0, L.O_N_REC])
        trail = Trail(
            t_s=rec_t[:m],
            reference=rec_ref[:m],
            measurement=rec_meas[:m],
            thrust_n=rec_thr[:m],
            command_n=rec_cmd[:m],
            switch_times_s=np.zeros(0) if prob.is_step else switch[0].copy(),
        )
    return EpisodeBatch.from_kernel(out, switch, step=prob.is_step, wall_time_s=wall).episode(0, trail=trail)


def simulate(
    gains: object,
    task: Task,
    plant: PlantConfig | None = None,
    *,
    dt: float = DEFAULT_DT,
    record_trail: bool = False,
    noise_seed: int = 0,
) -> Episode:
    """Simulate one episode of ``task`` under the 18 PID ``gains``.

    Parameters
    ----------
    gains : array_like, shape (18,)
        Finite real gains, order x, y, z, roll, pitch, yaw, each kp, ki, kd (units in
        :mod:`uuv_envs.gains`). Values outside the paper's search box are simulated as given.
    task : StepTask or SquareTask
    plant : PlantConfig, optional
        Defaults to the original model, ``PlantConfig()``.
    dt : float
        RK4 step, s; must divide the 2.5 ms control period (default: one step per period).
    record_trail : bool
        Also return the time series (:class:`Trail`), sampled at 400 Hz.
    noise_seed : int
        Seed of the measurement noise, in [0, 2^32) (only used if ``plant`` has
        ``measurement_noise_std``); the same seed gives the same episode.

    Returns
    -------
    Episode

    Raises
    ------
    TypeError
        For gains that are not real numbers, or a task or plant of the wrong type.
    ValueError
        For a wrong shape, a NaN or inf gain, or a ``dt`` or duration that cannot work.
    KeyboardInterrupt
        On Ctrl-C, also during a long episode.
    """
    prob = problem(task, plant, dt=dt, owner="simulate")
    g = as_gain_array(gains, GAIN_LABELS, "simulate", name="gains")
    return run_problem(g, prob, record_trail=bool(record_trail), noise_seed=_check_seed(noise_seed, "simulate"))


def _read_only(a: np.ndarray) -> np.ndarray:
    """``a`` itself if it is read-only, else a read-only view of it (no copy)."""
    if not a.flags.writeable:
        return a
    v = a.view()
    v.setflags(write=False)
    return v


def run_problem_batch(
    gains: np.ndarray, prob: Problem, plants: np.ndarray | None = None, seeds: np.ndarray | None = None
) -> EpisodeBatch:
    """A batch of episodes of a packed problem with validated gains (shape (m, 18), float64, C order).

    ``plants`` (shape (m, P) or (1, P), from :func:`uuv_envs.kernel.pack_plant`) overrides the
    problem's plant per row, and ``seeds`` (shape (m,) or (1,), int64 in [0, 2^32)) gives each row
    its measurement-noise seed: the batch axis can run one gain set over many plants and noise
    realisations.
    """
    m = gains.shape[0]
    measured = prob.measured if plants is None else _measured(plants)
    kernel = K.run_batch_measured if measured else K.run_batch
    plants = prob.packed_plant if plants is None else plants
    seeds = np.zeros(1, dtype=np.int64) if seeds is None else seeds
    # the kernel's inputs always as read-only views: numba types a read-only array apart from a
    # writable one, and a writable plants array from a scenario set once compiled every episode
    # kernel a second time (80-130 s each, cold), beside the read-only problem plant's
    gains, plants, seeds = _read_only(gains), _read_only(plants), _read_only(seeds)
    out = np.zeros((m, L.O_SIZE))
    switch = np.zeros((m, prob.waypoints.shape[0]))

    def call(abort: np.ndarray) -> None:
        kernel(gains, plants, prob.packed_task, prob.waypoints, out, switch, abort, seeds)

    t0 = time.perf_counter()
    if m:
        _interruptible(call, m * prob.n_steps)
    wall = time.perf_counter() - t0
    return EpisodeBatch.from_kernel(out, switch, step=prob.is_step, wall_time_s=wall)


def simulate_batch(
    gains: object,
    task: Task,
    plant: PlantConfig | None = None,
    *,
    dt: float = DEFAULT_DT,
    noise_seed: object = 0,
) -> EpisodeBatch:
    """Simulate one episode per row of ``gains`` (shape (m, 18)) in parallel across cores.

    The episodes are identical, bit for bit, to :func:`simulate` on each row (with the row's
    ``noise_seed``: one int for all rows or a sequence of m ints). The number of threads is
    numba's (``NUMBA_NUM_THREADS`` or :func:`numba.set_num_threads`).
    """
    prob = problem(task, plant, dt=dt, owner="simulate_batch")
    g = as_gain_matrix(gains, GAIN_LABELS, "simulate_batch", name="gains")
    if isinstance(noise_seed, (int, np.integer)) and not isinstance(noise_seed, bool):
        seeds = np.array([_check_seed(noise_seed, "simulate_batch")], dtype=np.int64)
    else:
        seeds = np.array([_check_seed(v, "simulate_batch") for v in np.asarray(noise_seed).ravel().tolist()], dtype=np.int64)
        if seeds.shape != (g.shape[0],):
            raise ValueError(
                f"The 'noise_seed' parameter of simulate_batch must be one int or {g.shape[0]} ints (one per row). "
                f"Got {seeds.shape[0]} instead."
            )
    return run_problem_batch(g, prob, seeds=seeds)
