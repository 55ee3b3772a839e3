"""The 18-gain layout of the six PID loops, the paper's search box and its manual gains (docs/model.md section 5).

Order: x, y, z, roll, pitch, yaw, each ``[kp, ki, kd]``. Position loops act on the NED position
error in m (kp in N/m, ki in N/(m s), kd in N s/m); attitude loops act on the XYZ-angle error in
**degrees** (kp in N m/deg, ki in N m/(deg s), kd in N m s/deg).
"""

from __future__ import annotations

import numpy as np

from uuv_envs.validation import check_choice

__all__ = [
    "DOFS",
    "TERMS",
    "GAIN_LABELS",
    "N_GAINS",
    "SEARCH_BOX",
    "MANUAL_GAINS",
    "dof_index",
    "loop_slice",
    "loop_slots",
    "gain_labels",
    "search_box",
]

DOFS: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw")
TERMS: tuple[str, ...] = ("kp", "ki", "kd")
GAIN_LABELS: tuple[str, ...] = tuple(f"{t}_{d}" for d in DOFS for t in TERMS)
N_GAINS = 18

#: Search box of docs/model.md section 5.1, shape (18, 2): [low, high] per gain.
SEARCH_BOX: np.ndarray = np.array(
    [
        [150.0, 250.0], [0.0, 10.0], [75.0, 150.0],  # x
        [150.0, 250.0], [0.0, 10.0], [75.0, 150.0],  # y
        [145.0, 155.0], [0.0, 5.0], [95.0, 105.0],  # z
        [0.0, 5.0], [0.0, 5.0], [0.0, 5.0],  # roll
        [0.0, 5.0], [0.0, 5.0], [0.0, 5.0],  # pitch
        [0.0, 5.0], [0.0, 5.0], [0.0, 5.0],  # yaw
    ]
)  # fmt: skip
SEARCH_BOX.setflags(write=False)

#: Manual ("fine-tuned nominal") gains of docs/model.md section 5.2, shape (18,).
MANUAL_GAINS: np.ndarray = np.array(
    [200, 8, 115, 200, 8, 115, 150, 0, 100, 0.05, 0.5, 0.1, 0.05, 0.5, 0.1, 0.04, 0, 0.18], dtype=float
)
MANUAL_GAINS.setflags(write=False)


def dof_index(dof: str) -> int:
    """Index 0..5 of a DOF name ('x', 'y', 'z', 'roll', 'pitch', 'yaw')."""
    return DOFS.index(check_choice(dof, "dof", "uuv_envs", DOFS))


def loop_slice(dof: str) -> slice:
    """Slice of the 18-vector holding the ``[kp, ki, kd]`` of one loop."""
    i = dof_index(dof)
    return slice(3 * i, 3 * i + 3)


def loop_slots(loops: tuple[str, ...] | list[str]) -> np.ndarray:
    """Indices in the 18-vector of the gains of ``loops``, in the given loop order (kp, ki, kd each)."""
    return np.concatenate([np.arange(3 * dof_index(d), 3 * dof_index(d) + 3) for d in loops]) if loops else np.zeros(0, int)


def gain_labels(loops: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """Labels of the gains of ``loops``, e.g. ``('kp_roll', 'ki_roll', 'kd_roll')``."""
    return tuple(f"{t}_{d}" for d in loops for t in TERMS)


def search_box(dofs: tuple[str, ...] = DOFS) -> np.ndarray:
    """The paper's search box for the given loops, shape (3 len(dofs), 2)."""
    return np.concatenate([SEARCH_BOX[loop_slice(d)] for d in dofs])
