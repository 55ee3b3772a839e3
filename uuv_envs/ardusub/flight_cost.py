"""The episodes' costs of a flight's trail: outputs, step IAE, path ln eTxIAE (docs/model.md section 4).

A SITL flight (:mod:`uuv_envs.ardusub.sitl`) records plant states at ArduPilot's frames; these
functions score such a trail with the environments' own cost, so that a flight of ArduSub's firmware
and an episode of the emulation are compared on one measure.
"""

from __future__ import annotations

import numpy as np

from uuv_envs.kernel.kinematics import outputs

__all__ = ["measured_outputs", "step_iae", "path_log_cost"]


def measured_outputs(states: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The outputs ``[x, y, z (m), roll, pitch, yaw (deg)]`` of plant states (k, 13 + n), as the episodes measure them."""
    y = np.zeros((states.shape[0], 6))
    dy = np.zeros(6)
    for i in range(states.shape[0]):
        outputs(states[i], p, y[i], dy)
    return y


def step_iae(t: np.ndarray, y: np.ndarray, amplitude: float, t_step_s: float) -> float:
    """The step task's IAE of one output ``y`` sampled at times ``t`` (s): trapezoids of ``|r - y|``.

    The reference is 0 before ``t_step_s`` and ``amplitude`` from it; on each interval the
    trapezoid uses the reference of the interval (its one-sided limits at the step), as the
    episodes do (docs/model.md section 4.1).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError(
            f"step_iae needs increasing times and outputs of one shape, 2 samples or more. Got {t.shape} and {y.shape}."
        )
    ref = np.where(t[:-1] >= t_step_s - 1e-9, amplitude, 0.0)
    return float(np.sum(0.5 * np.diff(t) * (np.abs(ref - y[:-1]) + np.abs(ref - y[1:]))))


def path_log_cost(t: np.ndarray, ref: np.ndarray, y: np.ndarray, weights: np.ndarray) -> float:
    """ln eTxIAE of a path flight: ln of the trapezoids of ``e^t sum_i w_i |r_i - y_i|`` (docs/model.md section 4.2).

    ``ref[k]`` is the waypoint in effect on the interval from sample ``k``; both ends of an
    interval use it (the one-sided limits at a switch). Summed in log space (no overflow).
    """
    t = np.asarray(t, dtype=float)
    ends = np.stack([y[:-1], y[1:]], axis=1)  # (k - 1, 2, 6): each interval's two ends
    e = np.sum(np.asarray(weights) * np.abs(np.asarray(ref, dtype=float)[:-1, None, :] - ends), axis=2)
    with np.errstate(divide="ignore"):
        logs = np.log(0.5 * np.diff(t))[:, None] + np.stack([t[:-1], t[1:]], axis=1) + np.log(e)
    return float(np.logaddexp.reduce(logs.ravel()))
