"""Loop coupling: the frequency-dependent RGA and the empirical interaction matrix.

Two measures, for a given set of 18 PID gains:

* **RGA at crossover.** The position channels are integrators (``x = integral of R(q) nu_1``), so
  the plant's steady-state gain is infinite and the steady-state RGA is undefined. The RGA
  ``Lambda(jw) = G(jw) o G(jw)^-T`` is therefore evaluated at each loop's gain-crossover
  frequency ``w_c,i`` (of the SISO loop ``G_ii C_i`` with that loop's PID): row ``i`` of the table
  is row ``i`` of ``|Lambda(j w_c,i)|``. A loop without a crossover (zero gains) uses
  ``fallback_omega``. Rows and columns of the complex ``Lambda`` sum to 1 at every frequency.
* **Empirical interaction matrix** from the nonlinear closed loop. Loop ``i``'s reference is
  stepped alone (``StepTask(dof=i)``, the paper's 3 m / 5 deg) and the IAE it causes in every
  loop ``j`` is integrated from the trail as ``int |y_j(step i) - y_j(no step)| dt`` - the
  difference from an unstepped episode, so that the start-up transient against the current is
  not counted as interaction. ``M[i, j]`` is that IAE relative to loop ``j``'s own step IAE
  (``int |r_j - (y_j(step j) - y_j(no step))| dt``): dimensionless, 1 on the diagonal by
  construction. Rows are the stepped loops, columns the disturbed ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uuv_envs.analysis.linearize import OperatingPoint, linearization
from uuv_envs.analysis.lti import pid_matrices, siso_margins
from uuv_envs.gains import DOFS, GAIN_LABELS
from uuv_envs.params import PlantConfig
from uuv_envs.simulation import simulate
from uuv_envs.tasks import STEP_AMPLITUDES, StepTask
from uuv_envs.validation import as_gain_array, check_real

__all__ = [
    "pid_controller",
    "closed_loop",
    "crossover_frequencies",
    "rga",
    "rga_at_crossover",
    "interaction_matrix",
    "Analysis",
    "analyze",
]


def _gains(gains: object, owner: str) -> np.ndarray:
    return as_gain_array(gains, GAIN_LABELS, owner, name="gains")


def pid_controller(gains: object, filter_rate: float = 100.0):
    """The six parallel PIDs of the kernel as one diagonal MIMO ``StateSpace`` (error in, command out).

    Each loop is :func:`~uuv_envs.analysis.lti.pid_matrices`' PID, ``C(s) = kp + ki / s + kd N s / (s + N)``
    with states ``I`` and ``F`` as in :mod:`uuv_envs.kernel.control`. Inputs ``e_<dof>``, outputs
    ``X, Y, Z, K, M, N``.
    """
    import control

    from uuv_envs.analysis.linearize import INPUTS

    g = _gains(gains, "pid_controller").reshape(6, 3)
    nf = check_real(filter_rate, "filter_rate", "pid_controller", low=0.0, low_open=True)
    a = np.zeros((12, 12))
    b = np.zeros((12, 6))
    c = np.zeros((6, 12))
    d = np.zeros((6, 6))
    for i, (kp, ki, kd) in enumerate(g):
        ai, bi, ci, di = pid_matrices(kp, ki, kd, nf)
        blk = slice(2 * i, 2 * i + 2)
        a[blk, blk] = ai
        b[blk, i] = bi[:, 0]
        c[i, blk] = ci[0]
        d[i, i] = di
    states = [f"{s}_{dof}" for dof in DOFS for s in ("I", "F")]
    return control.ss(a, b, c, d, inputs=[f"e_{d}" for d in DOFS], outputs=list(INPUTS), states=states, name="pid")


def closed_loop(system, gains: object, filter_rate: float = 100.0):
    """Closed loop ``T = G K (I + G K)^-1`` from the six references to the six outputs."""
    import control

    k = pid_controller(gains, filter_rate)
    return control.feedback(system * k, np.eye(6))


def crossover_frequencies(system, gains: object, filter_rate: float = 100.0) -> np.ndarray:
    """Gain-crossover frequency of each SISO loop ``G_ii C_i``, rad/s (NaN where |L| never crosses 1)."""
    k = pid_controller(gains, filter_rate)
    return np.array([siso_margins(system[i, i] * k[i, i])[0] for i in range(6)])


def rga(system, omega: float) -> np.ndarray:
    """Complex relative gain array ``G(jw) o G(jw)^-T`` at ``omega`` rad/s, shape (6, 6)."""
    w = check_real(omega, "omega", "rga", low=0.0, low_open=True)
    g = np.asarray(system(1j * w), dtype=complex)
    return g * np.linalg.inv(g).T


def rga_at_crossover(
    system, gains: object, filter_rate: float = 100.0, *, fallback_omega: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """``|RGA|`` rows at each loop's crossover: row ``i`` is row ``i`` of ``|Lambda(j w_c,i)|``.

    Returns
    -------
    table : ndarray, shape (6, 6)
    omegas : ndarray, shape (6,)
        The frequency used for each row, rad/s (``fallback_omega`` where the loop has no crossover).
    """
    wc = crossover_frequencies(system, gains, filter_rate)
    omegas = np.where(np.isfinite(wc), wc, check_real(fallback_omega, "fallback_omega", "rga", low=0.0, low_open=True))
    table = np.array([np.abs(rga(system, w)[i]) for i, w in enumerate(omegas)])
    return table, omegas


def _iae(t: np.ndarray, e: np.ndarray) -> float:
    return float(np.trapezoid(np.abs(e), t))


def interaction_matrix(
    gains: object,
    plant: PlantConfig | None = None,
    *,
    amplitudes: dict[str, float] | None = None,
    t_step_s: float = 1.0,
    duration_s: float = 20.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Empirical interaction matrix of the nonlinear closed loop (module docstring).

    Parameters
    ----------
    gains : array_like, shape (18,)
    plant : PlantConfig, optional
    amplitudes : dict, optional
        Step size per loop, m or deg; default the paper's 3 m / 5 deg.
    t_step_s, duration_s : float
        Step time and episode length, s.

    Returns
    -------
    matrix : ndarray, shape (6, 6)
        ``M[i, j]``: IAE caused in loop ``j`` by a step of loop ``i``, relative to loop ``j``'s own
        step IAE. ``inf`` in a row whose episode crashed.
    caused : ndarray, shape (6, 6)
        The raw IAEs ``int |y_j(step i) - y_j(no step)| dt`` (m s or deg s); the diagonal holds
        each loop's own step IAE.
    """
    g = _gains(gains, "interaction_matrix")
    amps = dict(STEP_AMPLITUDES)
    amps.update(amplitudes or {})
    base = simulate(g, StepTask(dof="x", amplitude=0.0, t_step_s=t_step_s, duration_s=duration_s), plant, record_trail=True)
    y0 = base.trail.measurement
    caused = np.zeros((6, 6))
    crashed = np.zeros(6, bool)
    for i, dof in enumerate(DOFS):
        ep = simulate(
            g, StepTask(dof=dof, amplitude=amps[dof], t_step_s=t_step_s, duration_s=duration_s), plant, record_trail=True
        )
        if ep.crashed or base.crashed:
            crashed[i] = True
            continue
        tr = ep.trail
        dy = tr.measurement - y0[: len(tr.t_s)]
        for j in range(6):
            err = (tr.reference[:, j] - dy[:, j]) if j == i else dy[:, j]
            caused[i, j] = _iae(tr.t_s, err)
    own = np.diag(caused).copy()
    with np.errstate(divide="ignore", invalid="ignore"):
        matrix = caused / own[None, :]
    matrix[np.diag_indices(6)] = 1.0
    matrix[crashed] = math.inf
    matrix[crashed, crashed] = 1.0
    return matrix, caused


@dataclass(frozen=True)
class Analysis:
    """Everything the analysis of one gain set produces (the input of :func:`tuners.propose_plan`).

    Attributes
    ----------
    gains : ndarray, shape (18,)
    interaction : ndarray, shape (6, 6)
        Empirical interaction matrix (rows stepped, columns disturbed).
    caused_iae : ndarray, shape (6, 6)
        Raw IAEs behind it, m s or deg s.
    rga : ndarray, shape (6, 6)
        ``|RGA|`` rows at each loop's crossover.
    omegas : ndarray, shape (6,)
        Frequency of each RGA row, rad/s.
    crossover : ndarray, shape (6,)
        Crossover of each SISO loop under ``gains`` (NaN if none), rad/s.
    loops : tuple of str
        The loop names, x .. yaw.
    """

    gains: np.ndarray
    interaction: np.ndarray
    caused_iae: np.ndarray
    rga: np.ndarray
    omegas: np.ndarray
    crossover: np.ndarray
    loops: tuple[str, ...] = DOFS


def analyze(
    gains: object,
    plant: PlantConfig | None = None,
    *,
    operating_point: OperatingPoint | None = None,
    fallback_omegas: np.ndarray | None = None,
) -> Analysis:
    """Linearise, compute the RGA at crossover and the empirical interaction matrix for ``gains``.

    ``fallback_omegas`` (6,) are the frequencies of loops with no crossover under ``gains``
    (e.g. zero gains); default 1 rad/s.
    """
    g = _gains(gains, "analyze")
    plant = PlantConfig() if plant is None else plant
    lin = linearization(plant, operating_point)
    sys = lin.system
    nf = plant.derivative_filter_rate
    wc = crossover_frequencies(sys, g, nf)
    fb = np.ones(6) if fallback_omegas is None else np.asarray(fallback_omegas, float)
    omegas = np.where(np.isfinite(wc), wc, fb)
    table = np.array([np.abs(rga(sys, w)[i]) for i, w in enumerate(omegas)])
    matrix, caused = interaction_matrix(g, plant)
    return Analysis(gains=g, interaction=matrix, caused_iae=caused, rga=table, omegas=omegas, crossover=wc)
