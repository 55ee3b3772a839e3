"""Seeded Gaussian measurement noise for the episode loop: SplitMix64 and the polar method.

Each episode owns one generator (a single 64-bit state in a length-1 ``uint64`` array), so the
noise of a batch row depends on its seed only, not on the thread that runs it or on the other
rows. Why not numba's ``np.random.normal``: it reaches a thread-local Mersenne Twister through
a call per draw and costs about 42 ns a draw here, so the 48,000 draws of a 20 s step episode
(six channels at 400 Hz) cost 2 ms, most of the episode's own 2.7 ms; numpy's ``Generator``
cannot be built inside compiled code, and passing one per row costs a typed list per call. The
generator below costs about 9 ns a draw.

* SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number generators", OOPSLA
  2014; the seeding generator of xoshiro and of numpy's ``SeedSequence`` alternatives) passes
  BigCrush; uniforms are its top 53 bits.
* Normal deviates come in pairs from Marsaglia's polar method (Marsaglia and Bray 1964), which is
  exact: ``u, v`` uniform on (-1, 1) accepted when ``0 < s = u^2 + v^2 < 1``, then
  ``u sqrt(-2 ln s / s)`` and ``v sqrt(-2 ln s / s)`` are independent standard normals.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uuv_envs.kernel.layout import INLINE

__all__ = ["seed_state", "standard_normals"]

_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_TWO_M53 = 1.0 / 9007199254740992.0


@nb.njit(**INLINE)
def _next(state):
    """Advance the SplitMix64 state and return its next 64-bit output."""
    state[0] += _GAMMA
    z = state[0]
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@nb.njit(**INLINE)
def seed_state(state, seed):
    """Set ``state`` (uint64 array of length 1) from an integer seed (mixed once, so near seeds decorrelate)."""
    state[0] = np.uint64(seed)
    state[0] = _next(state)


@nb.njit(**INLINE)
def _uniform_pm1(state):
    """A uniform deviate on [-1, 1)."""
    return 2.0 * ((_next(state) >> _S11) * _TWO_M53) - 1.0


@nb.njit(**INLINE)
def standard_normals(state, out):
    """Fill ``out`` with independent standard normal deviates (pairs; an odd last one drops its twin)."""
    n = out.shape[0]
    i = 0
    while i < n:
        u = _uniform_pm1(state)
        v = _uniform_pm1(state)
        s = u * u + v * v
        if s >= 1.0 or s == 0.0:
            continue
        f = math.sqrt(-2.0 * math.log(s) / s)
        out[i] = u * f
        if i + 1 < n:
            out[i + 1] = v * f
        i += 2
