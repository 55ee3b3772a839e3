"""Waypoint guidance of the square task: the switching distance and its dense checks between samples.

The model: docs/model.md sections 3.2 and 9.
"""

from __future__ import annotations

import math

import numba as nb

from uuv_envs.kernel.layout import INLINE

__all__ = ["weighted_distance", "dense_event"]


@nb.njit(**INLINE)
def weighted_distance(ref, y, wts):
    """``sqrt(sum_i (w_i (r_i - y_i))^2)``: the 6-D distance in m and deg mixed (docs/model.md section 7.4)."""
    d2 = 0.0
    for i in range(6):
        di = wts[i] * (ref[i] - y[i])
        d2 += di * di
    return math.sqrt(d2)


@nb.njit(**INLINE)
def dense_event(ref, wts, thr, dt, n_chk, y0, dy0, y1, dy1, ye):
    """First interior check point of a step at which the waypoint distance is <= ``thr``.

    The outputs are interpolated between the samples with the cubic Hermite polynomial of
    their values and rates (the RK4 step's natural dense output) and the distance is checked
    at ``n_chk - 1`` evenly spaced interior points, as the original checked it at every one of
    its 1e-4 s solver steps. Returns the fraction of the step at the event (0 if none) and the
    interpolated outputs there in ``ye``. A cheap bound skips the points when the step stays
    clear of the radius.
    """
    d0 = 0.0
    bnd = 0.0
    for i in range(6):
        di = wts[i] * (ref[i] - y0[i])
        d0 += di * di
        bi = wts[i] * (abs(y1[i] - y0[i]) + (4.0 / 27.0) * dt * (abs(dy0[i]) + abs(dy1[i])))
        bnd += bi * bi
    if math.sqrt(d0) - math.sqrt(bnd) > thr:
        return 0.0
    for j in range(1, n_chk):
        tau = j / n_chk
        t2 = tau * tau
        t3 = t2 * tau
        h00 = 2.0 * t3 - 3.0 * t2 + 1.0
        h01 = -2.0 * t3 + 3.0 * t2
        h10 = (t3 - 2.0 * t2 + tau) * dt
        h11 = (t3 - t2) * dt
        d2 = 0.0
        for i in range(6):
            ye[i] = h00 * y0[i] + h01 * y1[i] + h10 * dy0[i] + h11 * dy1[i]
            di = wts[i] * (ref[i] - ye[i])
            d2 += di * di
        if math.sqrt(d2) <= thr:
            return tau
    return 0.0
