"""uuv_envs.analysis.lti against analytic references: the PID's response, the hold, the delay, crossings."""

from __future__ import annotations

import math

import numpy as np
import pytest

control = pytest.importorskip("control")

from uuv_envs.analysis.coupling import pid_controller  # noqa: E402
from uuv_envs.analysis.lti import (  # noqa: E402
    crossings,
    frequency_response,
    pade_matrices,
    pid_matrices,
    pid_response,
    siso_crossings,
    siso_margins,
    zoh,
)


def test_pid_response_is_the_hand_computed_value():
    """kp = 2, ki = 3, kd = 0.5, N = 100 at 10 rad/s: 2 - 0.3 j + 0.5 (1000 j (100 - 10 j) / 10100)."""
    expected = complex(2.0 + 0.5 * 10000.0 / 10100.0, -0.3 + 0.5 * 100000.0 / 10100.0)  # 2.4950495 + 4.6504950 j
    assert complex(pid_response(2.0, 3.0, 0.5, 100.0, np.array([10.0]))[0]) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize("w", [0.01, 1.0, 37.0, 1000.0])
def test_pid_matrices_and_the_mimo_controller_have_the_pid_response(w):
    kp, ki, kd, nf = 2.0, 3.0, 0.5, 100.0
    expected = complex(pid_response(kp, ki, kd, nf, np.array([w]))[0])
    assert complex(frequency_response(pid_matrices(kp, ki, kd, nf), w)[0]) == pytest.approx(expected, rel=1e-12)
    gains = np.zeros(18)
    gains[12:15] = (kp, ki, kd)  # the pitch loop
    k = pid_controller(gains, nf)
    assert complex(frequency_response(k[4, 4], w)[0]) == pytest.approx(expected, rel=1e-12)
    assert abs(complex(frequency_response(k[4, 3], w)[0])) == 0.0  # diagonal


def test_pid_limits_are_its_three_terms():
    """Low frequency: the integral ki / (j w); high frequency: kp + kd N (the filtered derivative's ceiling)."""
    kp, ki, kd, nf = 2.0, 3.0, 0.5, 100.0
    lo, hi = pid_response(kp, ki, kd, nf, np.array([1e-6, 1e7]))
    assert lo * 1j * 1e-6 == pytest.approx(ki, rel=1e-5)
    assert hi == pytest.approx(kp + kd * nf, rel=1e-4)


def test_zoh_of_a_first_order_lag_is_the_analytic_discretisation():
    a, b, dt = np.array([[-2.0]]), np.array([[3.0]]), 0.01
    phi, gam = zoh(a, b, dt)
    assert phi[0, 0] == pytest.approx(math.exp(-2.0 * dt), rel=1e-14)
    assert gam[0, 0] == pytest.approx(3.0 * (1.0 - math.exp(-2.0 * dt)) / 2.0, rel=1e-12)
    phi, gam = zoh(np.zeros((1, 1)), np.ones((1, 1)), dt)  # an integrator: x[k+1] = x[k] + dt u[k]
    assert (phi[0, 0], gam[0, 0]) == pytest.approx((1.0, dt), rel=1e-15)


@pytest.mark.parametrize("w", [1.0, 10.0, 40.0])
def test_the_hold_adds_half_a_sample_of_phase(w):
    """A plant sampled through the zero-order hold responds as the continuous plant behind the hold:
    ``G_d(e^{j w T}) = G(j w) e^{-j w T / 2}`` to second order in ``w T`` (here 1 / (s + 1) at 400 Hz)."""
    dt = 1.0 / 400.0
    phi, gam = zoh(np.array([[-1.0]]), np.array([[1.0]]), dt)
    z = np.exp(1j * w * dt)
    g_d = gam[0, 0] / (z - phi[0, 0])
    g = 1.0 / (1j * w + 1.0)
    assert np.angle(g_d / g) == pytest.approx(-w * dt / 2.0, abs=(w * dt) ** 2)
    assert abs(g_d / g) == pytest.approx(1.0, abs=(w * dt) ** 2)


@pytest.mark.parametrize("w", [1.0, 10.0, 60.0])
def test_the_pade_delay_has_the_phase_of_a_pure_delay(w):
    """The linear model's hold and command delay, exp(-1.5 T s) at 400 Hz: unit gain, phase -1.5 w T."""
    delay = 1.5 / 400.0
    r = complex(frequency_response(pade_matrices(delay, 2), w)[0])
    assert abs(r) == pytest.approx(1.0, abs=1e-12)
    assert np.angle(r) == pytest.approx(-w * delay, abs=1e-4 * w * delay)


def test_crossings_of_an_integrator_behind_a_delay():
    """L = k exp(-tau s) / s: |L| = k / w crosses 1 at w = k, with a margin of 90 deg - k tau rad."""
    k, tau = 2.0, 0.1
    found = crossings(lambda w: k * np.exp(-1j * w * tau) / (1j * w), np.logspace(-3, 3, 1200))
    assert len(found) == 1
    assert found[0][0] == pytest.approx(k, rel=1e-12)
    assert found[0][1] == pytest.approx(90.0 - math.degrees(k * tau), abs=1e-9)


def test_siso_margins_of_an_analytic_loop():
    """L = 1 / (s (s + 1)): |L| = 1 at w^4 + w^2 = 1, PM = 180 - 90 - atan(w)."""
    wc_exact = math.sqrt((math.sqrt(5.0) - 1.0) / 2.0)
    pm_exact = 90.0 - math.degrees(math.atan(wc_exact))
    wc, pm = siso_margins(control.ss(control.tf([1.0], [1.0, 1.0, 0.0])))
    assert wc == pytest.approx(wc_exact, rel=1e-6)
    assert pm == pytest.approx(pm_exact, abs=1e-4)


def test_two_crossings_are_both_found():
    """L = 4 s / (s + 1)^2: |L| = 1 at w = 2 -+ sqrt(3), where the phase is +-60 deg (margins 120 deg)."""
    sys = control.ss(control.tf([4.0, 0.0], [1.0, 2.0, 1.0]))
    found = siso_crossings(sys)
    assert [w for w, _ in found] == pytest.approx([2.0 - math.sqrt(3.0), 2.0 + math.sqrt(3.0)], rel=1e-10)
    assert [pm for _, pm in found] == pytest.approx([120.0, 120.0], abs=1e-8)
    assert siso_margins(sys) == pytest.approx((2.0 + math.sqrt(3.0), 120.0), rel=1e-10)


def test_a_loop_that_never_crosses_has_no_margin():
    sys = control.ss(control.tf([0.5], [1.0, 1.0]))
    assert siso_crossings(sys) == []
    assert all(math.isnan(v) for v in siso_margins(sys))
