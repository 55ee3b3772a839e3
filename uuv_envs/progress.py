"""The progress cost of the square: the paper's eTxIAE for a finished square, progress along the path for the rest.

The paper's cost ranks an unfinished square by its tracking error near the end of the episode
(its log is about the cap plus the log of the last error), so a vehicle that creeps towards the
first waypoint and never switches scores better than one that is half-way round. The progress
cost keeps the paper's value wherever the square is completed and ranks every other episode by
how far along the path it got. The design and the landscape it answers: docs/objectives.md.

In log units, with ``L`` the log of the bound on any eTxIAE an episode that does not crash can
reach (half the crash penalty of :func:`uuv_envs.kernel.crash_penalty`), ``W`` the number of
waypoints and ``A`` = :data:`WAYPOINT_STEP`:

* completed: the paper's ``ln eTxIAE``, bit for bit (always below ``L``);
* not completed, ``n`` waypoints reached: ``L + A (W - n) - (A / 2) f + (A / 4) g``, where
  ``f`` in [0, 1] is the part of the current leg covered at the vehicle's closest approach to
  its waypoint (:attr:`~uuv_envs.episode.EpisodeBatch.waypoint_distance`) and ``g`` in [0, 1)
  the mean tracking error squashed, ``m / (1 + m)`` with ``m`` the path IAE per second;
  so each waypoint reached lowers the cost by at least ``A / 4`` whatever ``f`` and ``g`` are;
* crashed: ``L + A (W + 1)``, above every episode that does not crash.
"""

from __future__ import annotations

import numpy as np

from uuv_envs.episode import EpisodeBatch
from uuv_envs.kernel import crash_penalty
from uuv_envs.params import PlantConfig
from uuv_envs.tasks import SquareTask

__all__ = ["WAYPOINT_STEP", "progress_log_cost", "leg_lengths", "ceiling"]

#: Log units per waypoint not reached (about a 10 s later completion in the paper's cost).
WAYPOINT_STEP = 10.0


def ceiling(task: SquareTask, plant: PlantConfig) -> float:
    """``L``: the log of the bound on any eTxIAE an episode that does not crash reaches (crash penalty / 2)."""
    return crash_penalty(task, plant)[1] - float(np.log(2.0))


def leg_lengths(task: SquareTask) -> np.ndarray:
    """The weighted 6-D length of each leg, from the start (the origin) or the previous waypoint, shape (W,)."""
    wp = task.waypoint_array
    starts = np.vstack([np.zeros((1, 6)), wp[:-1]])
    w = np.asarray(task.distance_weights, dtype=float)
    return np.sqrt((((wp - starts) * w) ** 2).sum(axis=1))


def progress_log_cost(batch: EpisodeBatch, task: SquareTask, plant: PlantConfig) -> np.ndarray:
    """The progress cost (log units, module text) of every episode of a square batch, shape (m,).

    ``plant`` sets ``L``; pass the plant the task was packed with (the one of largest runaway
    bound, as for the crash penalty).
    """
    top = ceiling(task, plant)
    n_wp = len(task.waypoints)
    reached = np.asarray(batch.waypoints_reached, dtype=int)
    heading = np.clip(reached, 0, n_wp - 1)
    leg = leg_lengths(task)[heading]
    radius = np.where(heading == n_wp - 1, task.final_radius, task.switch_radius)
    span = leg - radius
    with np.errstate(divide="ignore", invalid="ignore"):
        covered = np.where(span > 0.0, (leg - np.asarray(batch.waypoint_distance)) / span, 0.0)
    covered = np.clip(covered, 0.0, 1.0)
    mean_error = np.asarray(batch.path_iae) / np.maximum(np.asarray(batch.duration_s), 1e-12)
    tracking = mean_error / (1.0 + mean_error)
    unfinished = top + WAYPOINT_STEP * (n_wp - reached) - 0.5 * WAYPOINT_STEP * covered + 0.25 * WAYPOINT_STEP * tracking
    crashed = np.asarray(batch.crashed)
    done = np.asarray(batch.completed) & ~crashed
    out = np.where(done, np.asarray(batch.log_cost), unfinished)
    return np.where(crashed, top + WAYPOINT_STEP * (n_wp + 1), out)
