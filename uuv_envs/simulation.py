"""Python entry points to the compiled episode kernel: one episode, or a batch across cores.

>>> from uuv_envs import simulate, StepTask, MANUAL_GAINS
>>> ep = simulate(MANUAL_GAINS, StepTask(dof="yaw"))
>>> round(ep.cost, 3)  # IAE of yaw, deg s
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np

from uuv_envs import _kernel as K
from uuv_envs.validation import check_real
from uuv_envs.gains import GAIN_LABELS, N_GAINS
from uuv_envs.params import PlantConfig
from uuv_envs.tasks import SquareTask, StepTask, Task

__all__ = ["StepMetrics", "Trail", "Episode", "EpisodeBatch", "WallTime", "simulate", "simulate_batch", "check_dt"]

DEFAULT_DT = 0.0025


class WallTime(float):
    """Seconds of wall-clock time, a float that compares equal to any other ``WallTime``.

    Timing is a measurement of the machine, not part of an episode's outcome: two runs of the
    same gains give the same episode whatever they took, so Gymnasium's determinism check
    (which compares ``info`` dictionaries) stays meaningful. Arithmetic is that of ``float``.
    """

    __slots__ = ()

    def __eq__(self, other: object) -> bool:
        if isinstance(other, WallTime):
            return True
        return float.__eq__(self, other)

    def __ne__(self, other: object) -> bool:
        return not self.__eq__(other)

    __hash__ = float.__hash__

    def __repr__(self) -> str:
        return f"WallTime({float(self)!r})"


@dataclass(frozen=True)
class StepMetrics:
    """Step-response figures of the stepped DOF, measured from the step time.

    Attributes
    ----------
    overshoot_pct : float
        Peak beyond the amplitude, % of the amplitude (0 if none).
    rise_time_s : float
        10-90 % rise time, s (``inf`` if 90 % is never reached).
    settling_time_s : float
        Time after the step of the last exit from the 2 % band, s (``inf`` if outside at the end).
    steady_state_error : float
        Reference minus output at the end of the episode, m or deg.
    peak : float
        Largest output in the direction of the step, m or deg.
    """

    overshoot_pct: float
    rise_time_s: float
    settling_time_s: float
    steady_state_error: float
    peak: float


@dataclass(frozen=True, eq=False)
class Trail:
    """Time series of one episode, sampled at every control instant (400 Hz).

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        Sample times, s.
    reference, measurement : ndarray, shape (n, 6)
        Reference and measured ``[x, y, z (m), roll, pitch, yaw (deg)]``.
    thrust_n : ndarray, shape (n, n_thrusters)
        Thruster forces, N.
    switch_times_s : ndarray, shape (n_waypoints,)
        When each waypoint was reached, s (``inf`` if never; empty for step tasks).
    """

    t_s: np.ndarray
    reference: np.ndarray
    measurement: np.ndarray
    thrust_n: np.ndarray
    switch_times_s: np.ndarray

    def __eq__(self, other: object) -> bool:
        """Equal when every time series is equal element by element (NaN never occurs)."""
        if not isinstance(other, Trail):
            return NotImplemented
        names = ("t_s", "reference", "measurement", "thrust_n", "switch_times_s")
        return all(np.array_equal(getattr(self, n), getattr(other, n)) for n in names)

    __hash__ = None  # mutable arrays inside


@dataclass(frozen=True)
class Episode:
    """Outcome of one simulated episode.

    Attributes
    ----------
    cost : float
        IAE of the stepped DOF (m s or deg s) or eTxIAE of the square; ``exp(log_cost)``;
        the crash penalty if ``crashed``.
    log_cost : float
        Natural log of ``cost``, computed in log space (finite even where ``cost`` overflows).
    completed : bool
        Square: the last waypoint was reached before the cap. Step: always True unless crashed.
    completion_time_s : float
        Square: time the last waypoint was reached, s (``inf`` if not completed). Step: the
        episode length.
    crashed : bool
        The state went non-finite or ran away (see :class:`~uuv_envs.params.PlantConfig`).
    duration_s : float
        Simulated time, s.
    thrust_effort_ns : float
        Integral of the summed absolute thruster forces, N s.
    path_iae : float
        Integral of the (weighted) L1 tracking error without the e^t weight (square) or the IAE
        (step).
    waypoints_reached : int
        Number of waypoints reached (square; 0 for steps).
    switch_times_s : tuple of float
        When each waypoint was reached (square), s.
    step_metrics : StepMetrics or None
        Step-response figures (step tasks only).
    trail : Trail or None
        Time series, if recorded.
    wall_time_s : float
        Wall-clock time of the simulation, s.
    """

    cost: float
    log_cost: float
    completed: bool
    completion_time_s: float
    crashed: bool
    duration_s: float
    thrust_effort_ns: float
    path_iae: float
    waypoints_reached: int
    switch_times_s: tuple[float, ...]
    step_metrics: StepMetrics | None
    trail: Trail | None
    wall_time_s: float

    def info(self) -> dict[str, object]:
        """The episode as a Gymnasium ``info`` dictionary (flat; trail included if recorded)."""
        d: dict[str, object] = {
            "cost": self.cost,
            "log_cost": self.log_cost,
            "completed": self.completed,
            "completion_time": self.completion_time_s,
            "crashed": self.crashed,
            "duration": self.duration_s,
            "thrust_effort": self.thrust_effort_ns,
            "path_iae": self.path_iae,
            "waypoints_reached": self.waypoints_reached,
            "switch_times": np.asarray(self.switch_times_s),
            "wall_time": WallTime(self.wall_time_s),
        }
        if self.step_metrics is not None:
            m = self.step_metrics
            d.update(
                overshoot=m.overshoot_pct,
                rise_time=m.rise_time_s,
                settling_time=m.settling_time_s,
                steady_state_error=m.steady_state_error,
                peak=m.peak,
            )
        if self.trail is not None:
            d["trail"] = self.trail
        return d


@dataclass(frozen=True)
class EpisodeBatch:
    """Outcomes of a batch of episodes, one entry per gain vector (arrays of shape (m,))."""

    cost: np.ndarray
    log_cost: np.ndarray
    completed: np.ndarray
    completion_time_s: np.ndarray
    crashed: np.ndarray
    duration_s: np.ndarray
    thrust_effort_ns: np.ndarray
    path_iae: np.ndarray
    waypoints_reached: np.ndarray
    switch_times_s: np.ndarray
    step_metrics: dict[str, np.ndarray] | None
    wall_time_s: float

    def __len__(self) -> int:
        return self.cost.shape[0]


def check_dt(dt: float, task: Task, plant: PlantConfig) -> float:
    """Validate an integration step: positive and an integer divisor of the control period and times."""
    dt = check_real(dt, "dt", "simulate", low=0.0, low_open=True)
    times = {"control_period_s": plant.control_period_s, "duration_s": task.duration_s}
    if isinstance(task, StepTask):
        times["t_step_s"] = task.t_step_s
    for name, value in times.items():
        ratio = value / dt
        if ratio < 1 - 1e-9 and name == "control_period_s" or abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
            raise ValueError(
                f"The 'dt' parameter of simulate must divide {name} = {value:g} s into a whole number of "
                f"steps (for example 2.5e-3, 1.25e-3, 5e-4 or 1e-4). Got {dt!r} instead."
            )
    return dt


_DEFAULT_PLANT = PlantConfig()


@functools.lru_cache(maxsize=256)
def _packed_task(task: Task, plant: PlantConfig, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's task vector and waypoints, cached (tasks and plants are frozen and hashable)."""
    t, w = K.pack_task(task, plant, dt)
    t.setflags(write=False)
    w.setflags(write=False)
    return t, w


def _check_plant_task(plant: object, task: object, owner: str) -> PlantConfig:
    if not isinstance(task, (StepTask, SquareTask)):
        raise TypeError(f"The 'task' parameter of {owner} must be a StepTask or a SquareTask. Got {task!r} instead.")
    if plant is None:
        return _DEFAULT_PLANT
    if not isinstance(plant, PlantConfig):
        raise TypeError(f"The 'plant' parameter of {owner} must be a PlantConfig or None. Got {plant!r} instead.")
    return plant


def _as_gains(gains: object) -> np.ndarray:
    from uuv_envs.validation import as_gain_array

    return as_gain_array(gains, GAIN_LABELS, "simulate", name="gains")


def _episode_from(out: np.ndarray, switch: np.ndarray, task: Task, trail: Trail | None, wall: float) -> Episode:
    step = isinstance(task, StepTask)
    crashed = bool(out[K.O_CRASHED])
    completed = (not crashed) if step else bool(out[K.O_COMPLETED])
    metrics = None
    if step:
        metrics = StepMetrics(
            overshoot_pct=float(out[K.O_OVERSHOOT]),
            rise_time_s=float(out[K.O_RISE]),
            settling_time_s=float(out[K.O_SETTLING]),
            steady_state_error=float(out[K.O_SSE]),
            peak=float(out[K.O_PEAK]),
        )
    t_end = float(out[K.O_T_END])
    return Episode(
        cost=float(out[K.O_COST]),
        log_cost=float(out[K.O_LOG_COST]),
        completed=completed,
        completion_time_s=(t_end if completed else math.inf),
        crashed=crashed,
        duration_s=t_end,
        thrust_effort_ns=float(out[K.O_EFFORT]),
        path_iae=float(out[K.O_PATH_IAE]),
        waypoints_reached=0 if step else int(out[K.O_N_WP]),
        switch_times_s=() if step else tuple(float(s) for s in switch),
        step_metrics=metrics,
        trail=trail,
        wall_time_s=wall,
    )


def simulate(
    gains: object,
    task: Task,
    plant: PlantConfig | None = None,
    *,
    dt: float = DEFAULT_DT,
    record_trail: bool = False,
) -> Episode:
    """Simulate one episode of ``task`` under the 18 PID ``gains``.

    Parameters
    ----------
    gains : array_like, shape (18,)
        Finite gains, order x, y, z, roll, pitch, yaw, each kp, ki, kd (units in
        :mod:`uuv_envs.gains`). Values outside the paper's search box are simulated as given.
    task : StepTask or SquareTask
    plant : PlantConfig, optional
        Defaults to the original model, ``PlantConfig()``.
    dt : float
        RK4 step, s; must divide the 2.5 ms control period (default: one step per period).
    record_trail : bool
        Also return the time series (:class:`Trail`), sampled at 400 Hz.

    Returns
    -------
    Episode
    """
    plant = _check_plant_task(plant, task, "simulate")
    g = _as_gains(gains)
    dt = check_dt(dt, task, plant)
    packed_task, wps = _packed_task(task, plant, dt)
    packed_plant = plant.packed
    n_thr = plant.thrusters.n_thrusters
    n_rec = int(round(task.duration_s / plant.control_period_s)) + 1 if record_trail else 0
    rec_t = np.zeros(n_rec)
    rec_ref = np.zeros((n_rec, 6))
    rec_meas = np.zeros((n_rec, 6))
    rec_thr = np.zeros((n_rec, n_thr))
    out = np.zeros(K.O_SIZE)
    switch = np.zeros(wps.shape[0])
    t0 = time.perf_counter()
    K.run_episode(g, packed_plant, packed_task, wps, out, switch, rec_t, rec_ref, rec_meas, rec_thr)
    wall = time.perf_counter() - t0
    trail = None
    if record_trail:
        m = int(out[K.O_N_REC])
        trail = Trail(
            t_s=rec_t[:m],
            reference=rec_ref[:m],
            measurement=rec_meas[:m],
            thrust_n=rec_thr[:m],
            switch_times_s=switch.copy() if isinstance(task, SquareTask) else np.zeros(0),
        )
    return _episode_from(out, switch, task, trail, wall)


def simulate_batch(
    gains: object,
    task: Task,
    plant: PlantConfig | None = None,
    *,
    dt: float = DEFAULT_DT,
) -> EpisodeBatch:
    """Simulate one episode per row of ``gains`` (shape (m, 18)) in parallel across cores.

    The episodes are identical, bit for bit, to :func:`simulate` on each row. The number of
    threads is numba's (``NUMBA_NUM_THREADS`` or :func:`numba.set_num_threads`).
    """
    plant = _check_plant_task(plant, task, "simulate_batch")
    arr = np.array(gains, dtype=np.float64, ndmin=2)
    if arr.ndim != 2 or arr.shape[1] != N_GAINS:
        raise ValueError(
            f"The 'gains' parameter of simulate_batch must be an array of shape (m, {N_GAINS}). "
            f"Got an array of shape {np.shape(gains)} instead."
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ValueError(
            f"The 'gains' parameter of simulate_batch must hold finite gains. "
            f"Got {arr[r, c]!r} for {GAIN_LABELS[c]!r} in row {r} instead."
        )
    dt = check_dt(dt, task, plant)
    packed_task, wps = _packed_task(task, plant, dt)
    packed_plant = plant.packed
    m = arr.shape[0]
    out = np.zeros((m, K.O_SIZE))
    switch = np.zeros((m, wps.shape[0]))
    t0 = time.perf_counter()
    if m:
        K.run_batch(np.ascontiguousarray(arr), packed_plant, packed_task, wps, out, switch)
    wall = time.perf_counter() - t0
    step = isinstance(task, StepTask)
    crashed = out[:, K.O_CRASHED] != 0
    completed = ~crashed if step else out[:, K.O_COMPLETED] != 0
    t_end = out[:, K.O_T_END].copy()
    metrics = None
    if step:
        metrics = {
            "overshoot": out[:, K.O_OVERSHOOT].copy(),
            "rise_time": out[:, K.O_RISE].copy(),
            "settling_time": out[:, K.O_SETTLING].copy(),
            "steady_state_error": out[:, K.O_SSE].copy(),
            "peak": out[:, K.O_PEAK].copy(),
        }
    return EpisodeBatch(
        cost=out[:, K.O_COST].copy(),
        log_cost=out[:, K.O_LOG_COST].copy(),
        completed=completed,
        completion_time_s=np.where(completed, t_end, np.inf),
        crashed=crashed,
        duration_s=t_end,
        thrust_effort_ns=out[:, K.O_EFFORT].copy(),
        path_iae=out[:, K.O_PATH_IAE].copy(),
        waypoints_reached=np.zeros(m, dtype=int) if step else out[:, K.O_N_WP].astype(int),
        switch_times_s=np.zeros((m, 0)) if step else switch,
        step_metrics=metrics,
        wall_time_s=wall,
    )
