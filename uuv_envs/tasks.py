"""The two tracking tasks of the benchmark: a single-DOF step and the square (diamond) path (docs/model.md section 3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uuv_envs.gains import DOFS
from uuv_envs.validation import check_choice, check_real, check_vector

__all__ = ["StepTask", "SquareTask", "Task", "PAPER_WAYPOINTS", "STEP_AMPLITUDES"]

#: Step amplitudes of ``get_target_vector``: 3 m for x, y, z and 5 deg for roll, pitch, yaw.
STEP_AMPLITUDES: dict[str, float] = {"x": 3.0, "y": 3.0, "z": 3.0, "roll": 5.0, "pitch": 5.0, "yaw": 5.0}

#: The eight waypoints of docs/model.md section 3.2 as rows [x, y, z (m), roll, pitch, yaw (deg)].
PAPER_WAYPOINTS: tuple[tuple[float, ...], ...] = (
    (1.5, 1.5, 0.0, 0.0, 0.0, 0.0),
    (3.0, 3.0, 0.0, 0.0, 0.0, 0.0),
    (4.5, 1.5, 0.0, 0.0, 0.0, 0.0),
    (6.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    (4.5, -1.5, 0.0, 0.0, 0.0, 0.0),
    (3.0, -3.0, 0.0, 0.0, 0.0, 0.0),
    (1.5, -1.5, 0.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
)


@dataclass(frozen=True, kw_only=True)
class StepTask:
    """Step tracking of one DOF from rest; the cost is the IAE of that DOF (docs/model.md sections 3.1 and 4.1).

    Parameters
    ----------
    dof : {"x", "y", "z", "roll", "pitch", "yaw"}
        The stepped DOF; every other reference stays 0.
    amplitude : float or None
        Step size in m (x, y, z) or deg (roll, pitch, yaw); None gives the paper's 3 m / 5 deg.
    t_step_s : float
        Step time, s. The sample at exactly ``t_step_s`` still carries the old reference (docs/model.md section 2.5).
    duration_s : float
        Episode length, s; greater than ``t_step_s`` (and, when simulated, by at least one control
        period).
    """

    dof: str
    amplitude: float | None = None
    t_step_s: float = 1.0
    duration_s: float = 20.0

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_choice(self.dof, "dof", owner, DOFS)
        if self.amplitude is not None:
            check_real(self.amplitude, "amplitude", owner)
        check_real(self.t_step_s, "t_step_s", owner, low=0.0)
        check_real(self.duration_s, "duration_s", owner, low=0.0, low_open=True)
        if self.duration_s <= self.t_step_s:
            raise ValueError(
                f"The 'duration_s' parameter of {owner} must be greater than t_step_s = {self.t_step_s:g} s: an "
                f"episode that ends before the step scores every gain set the same. Got {self.duration_s!r} instead."
            )

    @property
    def step_size(self) -> float:
        """The step in m or deg: ``amplitude``, or the paper's 3 m / 5 deg when it is None."""
        return STEP_AMPLITUDES[self.dof] if self.amplitude is None else float(self.amplitude)

    @property
    def dof_index(self) -> int:
        """Index 0..5 of the stepped DOF."""
        return DOFS.index(self.dof)


@dataclass(frozen=True, kw_only=True)
class SquareTask:
    """Waypoint tracking of the diamond of docs/model.md section 3.2, costed by eTxIAE (docs/model.md section 4.2).

    Parameters
    ----------
    waypoints : tuple of rows [x, y, z, roll, pitch, yaw]
        Waypoints in m and deg, visited in order; the vehicle starts at the origin.
    switch_radius : float
        The reference advances when the weighted 6-D distance (m and deg mixed, docs/model.md section 7.4) is
        <= this, except at the last waypoint.
    final_radius : float
        The episode completes when the distance to the last waypoint is <= this.
    distance_weights : tuple of 6 floats
        Per-DOF weights of the switching distance; all ones in the original, which mixes metres
        and degrees. Also the weights of the L1 error inside eTxIAE.
    max_duration_s : float
        Episode cap, s: 100 s during tuning, 300 s for the closing evaluation.
    check_interval_s : float or None
        The original tests the distance at each of its 1e-4 s solver steps. When the
        integration step is longer, the outputs are interpolated between samples (cubic Hermite)
        and tested on this grid, so that brief dips inside the radius are not missed. None
        tests at the integration steps only.
    """

    waypoints: tuple[tuple[float, ...], ...] = PAPER_WAYPOINTS
    switch_radius: float = 0.2
    final_radius: float = 0.1
    distance_weights: tuple[float, ...] = (1.0,) * 6
    max_duration_s: float = 100.0
    check_interval_s: float | None = 1.0e-4

    def __post_init__(self) -> None:
        owner = type(self).__name__
        if len(self.waypoints) < 1:
            raise ValueError(f"The 'waypoints' parameter of {owner} must hold at least one waypoint. Got () instead.")
        rows = tuple(check_vector(w, f"waypoints[{i}]", owner, 6) for i, w in enumerate(self.waypoints))
        object.__setattr__(self, "waypoints", rows)
        object.__setattr__(
            self, "distance_weights", check_vector(self.distance_weights, "distance_weights", owner, 6, low=0.0)
        )
        check_real(self.switch_radius, "switch_radius", owner, low=0.0)
        check_real(self.final_radius, "final_radius", owner, low=0.0)
        check_real(self.max_duration_s, "max_duration_s", owner, low=0.0, low_open=True)
        if self.check_interval_s is not None:
            check_real(self.check_interval_s, "check_interval_s", owner, low=0.0, low_open=True)

    @property
    def duration_s(self) -> float:
        """The episode cap, s (the common name with :class:`StepTask`)."""
        return self.max_duration_s

    @property
    def waypoint_array(self) -> np.ndarray:
        """Waypoints as an array of shape (n, 6)."""
        return np.array(self.waypoints, dtype=float)


Task = StepTask | SquareTask
