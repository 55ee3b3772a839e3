"""The linear-time-invariant helpers every analysis shares: the kernel's PID, the hold, the delay, crossings.

One implementation of each, used by the linearisation (:mod:`uuv_envs.analysis.linearize`), the
coupling measures (:mod:`uuv_envs.analysis.coupling`), the sampled closed loop
(:mod:`uuv_envs.analysis.sampled`) and the loop-shaping design (:mod:`uuv_envs.analysis.design`):

* :func:`pid_response` and :func:`pid_matrices`: the kernel's parallel PID with its derivative
  filter, ``C(s) = kp + ki / s + kd N s / (s + N)``, as a closed-form frequency response and as
  state-space matrices (states ``I`` and ``F`` of :mod:`uuv_envs.kernel.control`);
* :func:`frequency_response`: ``C (j w I - A)^-1 B + D`` of a SISO system, by python-control;
* :func:`zoh`: the exact zero-order-hold discretisation ``(exp(A T), int_0^T exp(A t) dt B)``;
* :func:`pade_matrices`: the Pade approximation of a delay (the 400 Hz hold and the command delay
  of the continuous model, ``exp(-1.5 T s)``);
* :func:`crossings`, :func:`siso_crossings` and :func:`siso_margins`: every gain crossover of a
  loop with its phase margin, on the frequency response. python-control's ``margin`` reports the
  smallest margins, not each crossing with its own, which the design needs (a lightly damped
  resonance crosses 1 again); polynomials overflow for the vehicle's state counts.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = [
    "pid_response",
    "pid_matrices",
    "frequency_response",
    "zoh",
    "pade_matrices",
    "crossings",
    "siso_crossings",
    "siso_margins",
]

#: The default frequency grid of the crossing search, rad/s.
CROSSING_GRID = (-3.0, 3.0, 3000)


def pid_response(kp: float, ki: float, kd: float, filter_rate: float, omega: np.ndarray) -> np.ndarray:
    """Frequency response of the kernel's PID, ``C(j w) = kp + ki / (j w) + kd N j w / (j w + N)``.

    Parameters
    ----------
    kp, ki, kd : float
        Proportional, integral and derivative gains (the loop's units, :mod:`uuv_envs.gains`).
    filter_rate : float
        Derivative filter rate ``N``, 1/s.
    omega : array_like
        Frequencies, rad/s (> 0).

    Returns
    -------
    ndarray of complex
        ``C(j w)``, one per frequency.
    """
    s = 1j * np.asarray(omega, float)
    return kp + ki / s + kd * filter_rate * s / (s + filter_rate)


def pid_matrices(kp: float, ki: float, kd: float, filter_rate: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """State-space matrices ``(A, B, C, D)`` of the kernel's PID, error in, command out.

    ``u = kp e + ki I + N (kd e - F)`` with ``I' = e`` and ``F' = N (kd e - F)``: states ``[I, F]``
    as in :mod:`uuv_envs.kernel.control`; its transfer function is :func:`pid_response`'s.
    """
    nf = filter_rate
    return (
        np.array([[0.0, 0.0], [0.0, -nf]]),
        np.array([[1.0], [nf * kd]]),
        np.array([[ki, -nf]]),
        kp + nf * kd,
    )


def frequency_response(system, omega: np.ndarray) -> np.ndarray:
    """``G(j w)`` of a SISO ``control`` system (or an ``(A, B, C, D)`` tuple) at ``omega`` rad/s, complex, shape (n,)."""
    import control

    if isinstance(system, tuple):
        a, b, c, d = system
        system = control.ss(a, b, c, np.atleast_2d(d))
    w = np.atleast_1d(np.asarray(omega, float))
    return np.asarray(system.horner(1j * w), dtype=complex).reshape(-1)


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of ``x' = A x + B u`` at the period ``dt`` s.

    Returns ``(Phi, Gamma) = (exp(A dt), int_0^dt exp(A t) dt B)``, both blocks of the exponential
    of ``[[A, B], [0, 0]] dt``, so that ``x[k+1] = Phi x[k] + Gamma u[k]`` with ``u`` held over the
    sample. The hold delays the input by half a sample on average: its phase is ``-w dt / 2``.
    """
    from scipy.linalg import expm

    b = np.asarray(b, float).reshape(a.shape[0], -1)
    n, m = a.shape[0], b.shape[1]
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = a * dt
    blk[:n, n:] = b * dt
    e = expm(blk)
    return e[:n, :n], e[:n, n:]


def pade_matrices(delay: float, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State-space matrices of python-control's Pade approximation of ``exp(-delay s)`` (delay in s)."""
    import control

    num, den = control.pade(delay, order)
    sys = control.ss(control.tf(num, den))
    return np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C), np.asarray(sys.D)


def crossings(
    response: Callable[[np.ndarray], np.ndarray], omega: np.ndarray, grid_response: np.ndarray | None = None
) -> list[tuple[float, float]]:
    """Every gain crossover of a loop ``L(j w)`` with its phase margin: ``[(w rad/s, pm deg), ...]``, ascending.

    The sign changes of ``|L| - 1`` on the grid ``omega`` bracket the crossings; each is refined by
    Brent's method on ``log |L|`` against ``log w`` (to about 1e-12 relative). The margin at each is
    the angular distance of ``L(j w_c)`` from the critical point -1, ``180 - |arg L|`` in [0, 180]
    deg (the usual phase margin for a loop whose phase lies in (-360, 0); closed-loop stability is
    checked apart).

    Parameters
    ----------
    response : callable
        ``response(w)``: ``L(j w)`` at an array of frequencies, rad/s.
    omega : ndarray
        Ascending grid, rad/s; a crossing between two grid points with ``|L|`` on the same side of 1
        is missed.
    grid_response : ndarray, optional
        ``response(omega)`` if already at hand.
    """
    from scipy.optimize import brentq

    w = np.asarray(omega, float)
    resp = response(w) if grid_response is None else np.asarray(grid_response)
    mag = np.abs(resp)
    above = mag >= 1.0
    out = []
    for k in np.flatnonzero(above[:-1] != above[1:]):

        def log_gain(u: float) -> float:
            return math.log(abs(complex(response(np.array([math.exp(u)]))[0])))

        lo, hi = math.log(w[k]), math.log(w[k + 1])
        f_lo, f_hi = math.log(mag[k]), math.log(mag[k + 1])
        if f_lo == 0.0 or f_hi == 0.0:
            u = lo if f_lo == 0.0 else hi
        else:
            u = brentq(log_gain, lo, hi, xtol=1e-14, rtol=4.0 * np.finfo(float).eps)
        wc = math.exp(u)
        ph = math.degrees(np.angle(complex(response(np.array([wc]))[0])))
        out.append((wc, 180.0 - abs(ph)))
    return out


def siso_crossings(loop, omega: np.ndarray | None = None) -> list[tuple[float, float]]:
    """:func:`crossings` of a SISO ``control`` system on ``omega`` (default 3000 points from 1e-3 to 1e3 rad/s).

    Empty if ``|L|`` never crosses 1 on the grid.
    """
    w = np.logspace(*CROSSING_GRID) if omega is None else np.asarray(omega, float)
    return crossings(lambda x: frequency_response(loop, x), w)


def siso_margins(loop, omega: np.ndarray | None = None) -> tuple[float, float]:
    """``(highest crossover rad/s, smallest phase margin deg)`` of :func:`siso_crossings`; NaN, NaN if none."""
    found = siso_crossings(loop, omega)
    if not found:
        return math.nan, math.nan
    return found[-1][0], min(pm for _, pm in found)
