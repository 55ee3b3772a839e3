"""A TuRBO-style trust region (Eriksson et al. 2019, "Scalable global optimization via local
Bayesian optimization", NeurIPS) and its candidate sets.

The region is a box centred on the incumbent whose side is ``length`` (unit cube) scaled per
coordinate by the GP's length scales (normalised to a geometric mean of 1), so that it is
long along gains the model finds smooth and short along sensitive ones. After
``success_tolerance`` consecutive improvements its side doubles (up to ``length_max``); after
``failure_tolerance`` consecutive failures it halves; below ``length_min`` it restarts at
``length_init``. Candidates perturb only a random subset of the incumbent's coordinates (each
with probability ``min(1, perturb_coords / d)``), which is what makes TuRBO work in 18-D.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["TrustRegion", "box_candidates", "perturbation_candidates", "line_candidates"]


@dataclass(kw_only=True)
class TrustRegion:
    """Mutable state of one trust region (side lengths in unit-cube widths).

    Attributes
    ----------
    length_init, length_min, length_max : float
    success_tolerance, failure_tolerance : int
    length : float
        The current side.
    successes, failures, restarts : int
        Consecutive successes and failures; restarts so far.
    """

    length_init: float = 0.4
    length_min: float = 0.01
    length_max: float = 1.6
    success_tolerance: int = 3
    failure_tolerance: int = 9
    length: float = field(default=-1.0)
    successes: int = 0
    failures: int = 0
    restarts: int = 0

    def __post_init__(self) -> None:
        if self.length <= 0:
            self.length = self.length_init

    def update(self, improved: bool) -> None:
        """Count one told point: improved the incumbent or not; resize or restart."""
        if improved:
            self.successes += 1
            self.failures = 0
        else:
            self.successes = 0
            self.failures += 1
        if self.successes >= self.success_tolerance:
            self.length = min(2.0 * self.length, self.length_max)
            self.successes = 0
        elif self.failures >= self.failure_tolerance:
            self.length /= 2.0
            self.failures = 0
        if self.length < self.length_min:
            self.length = self.length_init
            self.restarts += 1
            self.successes = self.failures = 0

    def bounds(self, center: np.ndarray, length_scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners (clipped to the unit cube) of the region around ``center``."""
        w = np.asarray(length_scale, dtype=float)
        w = w / np.exp(np.mean(np.log(w)))
        half = 0.5 * self.length * w
        return np.clip(center - half, 0.0, 1.0), np.clip(center + half, 0.0, 1.0)


def box_candidates(
    center: np.ndarray, half_width: float | np.ndarray, n: int, rng: np.random.Generator, *, faces: bool = False
) -> np.ndarray:
    """``n`` uniform points in the box ``center +- half_width``, folded back into the unit cube.

    With ``faces=False`` points beyond a face are reflected into the cube (no point lands on a
    face by chance); with ``faces=True`` they are clipped onto it, which puts a share of the
    points exactly on the faces.
    """
    u = center + rng.uniform(-1.0, 1.0, size=(n, center.size)) * half_width
    if faces:
        return np.clip(u, 0.0, 1.0)
    u = np.abs(u)  # reflect at 0 ...
    u = 1.0 - np.abs(1.0 - u)  # ... and at 1 (half-widths <= 1 need one fold each)
    return np.clip(u, 0.0, 1.0)


def perturbation_candidates(
    center: np.ndarray, lower: np.ndarray, upper: np.ndarray, n: int, perturb_coords: float, rng: np.random.Generator
) -> np.ndarray:
    """TuRBO candidates: uniform points in ``[lower, upper]`` that replace a random subset of coordinates.

    Each coordinate is perturbed with probability ``min(1, perturb_coords / d)``; each candidate
    perturbs at least one.
    """
    d = center.size
    pts = lower + (upper - lower) * rng.random((n, d))
    mask = rng.random((n, d)) < min(1.0, perturb_coords / d)
    none = ~mask.any(1)
    mask[none, rng.integers(0, d, size=int(none.sum()))] = True
    return np.where(mask, pts, center)


def line_candidates(
    anchors: np.ndarray, n_lines: int, n_steps: int, s_min: float, s_max: float, perturb_coords: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Points along random lines through ``anchors`` at geometric distances (LineBO-style).

    Each of ``n_lines`` lines runs through one anchor (in turn) along a random unit direction that
    moves a random subset of coordinates (each with probability ``min(1, perturb_coords / d)``, at
    least one); on it, ``n_steps`` points on either side at Euclidean distances geometrically
    spaced from ``s_min`` to ``s_max`` (unit-cube widths), clipped to the cube. In high dimension
    a uniform box of side ``s_max`` holds no point within ``s_min`` of its centre; these lines do,
    so a rule that certifies only near observed points (a Lipschitz ball, a GP's confident
    region) finds candidates at every scale (Kirschner et al. 2019, "Adaptive and safe Bayesian
    optimization in high dimensions via one-dimensional subspaces", ICML).

    Returns
    -------
    ndarray, shape (2 n_lines n_steps, d)
    """
    a = np.atleast_2d(np.asarray(anchors, dtype=float))
    d = a.shape[1]
    mask = rng.random((n_lines, d)) < min(1.0, perturb_coords / d)
    none = ~mask.any(1)
    mask[none, rng.integers(0, d, size=int(none.sum()))] = True
    v = np.where(mask, rng.standard_normal((n_lines, d)), 0.0)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    steps = np.geomspace(s_min, s_max, n_steps)
    signed = np.concatenate([steps, -steps])
    origin = a[np.arange(n_lines) % len(a)]
    pts = origin[:, None, :] + signed[None, :, None] * v[:, None, :]
    return np.clip(pts.reshape(-1, d), 0.0, 1.0)
