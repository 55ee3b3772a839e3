"""Model-based baseline: PID loop shaping on the linearised SISO channels, zero evaluations (issue 8.4).

The loops are closed one at a time in the order roll, pitch, yaw, z, x, y; each is designed on
its SISO channel of the full linear model of :func:`uuv_envs.analysis.linearization` (hover
against the current, the thruster lag and the Pade-approximated hold and delay) with the loops
before it closed (``sequential=False``: the decoupled channel of
:meth:`~uuv_envs.analysis.Linearization.channel` instead). Each channel is shaped
in the manner of MATLAB's ``pidtune``: a parallel PID ``C(s) = kp + ki / s + kd N s / (s + N)``
with the plant's derivative filter rate ``N`` (100 1/s), solved exactly so that ``L(j w_c) = G C``
has unit magnitude and a phase of ``-180 + phase_margin_deg``: two real equations in three
non-negative gains, closed by the classical split ``ki = kp w_c / integral_ratio`` (the integral
corner a fixed ratio below the crossover) where it is feasible, else the nearest feasible ``kd``
(an integral-dominant design on the lightly damped attitude channels below their resonance). The crossovers
lie on a log grid (up to ``max_crossover``); a design at one of them is feasible if:

* ``kp, ki, kd >= 0``;
* the loop measured on its frequency response crosses 1 at ``w_c`` with the target phase margin
  (to 0.5 deg), every other crossing it has keeps at least ``min_margin_deg`` (15 deg), and the
  SISO closed loop is stable; among the feasible ``kd`` at one ``w_c`` the one with the best
  worst margin wins unless the classical split is feasible;
* the proportional kick of the paper's step (3 m / 5 deg), ``kp * step``, fits in the thrusters'
  headroom at the trim along that loop's allocation column. (The derivative kick ``N kd step`` of
  the original's derivative on the error saturates the thrusters for a few milliseconds for any
  ``kd > 0``, as it does for the manual gains; it is not constrained.)
* if the channel is open-loop unstable, the crossover is at least ``unstable_pole_factor`` (2)
  times its fastest unstable pole: the usual rule ``w_c > 2 |p|`` for a real right-half-plane
  pole ``p``, the dual of ``w_c < z / 2`` for a RHP zero (Zhou and Doyle, *Essentials of Robust
  Control*, loop-shaping guidelines: the loop gain must be large around the modulus of any RHP
  pole). A pole counts as the channel's own if
  its modal term carries at least :data:`MODAL_WEIGHT` (1 %) of the channel's response at its
  frequency; a mode another loop owns and this one sees only through a weak coupling is neither
  its to stabilise nor a bound on its crossover (the SISO stability check uses the same rule).

If no crossover meets these with the 60 deg target, the target is lowered in steps of 5 deg down
to ``phase_margin_floor_deg`` (30) and the first that can be met is kept (MathWorks documents for
``pidtune`` that the selected crossover can restrict the achievable phase margin; it then reports
the margin it reached, as :attr:`LoopDesign.phase_margin` does here).

Among the feasible designs (one per crossover on the grid, the integral corner ``ki / kp`` at or
below the crossover; if none keeps it there, the search is repeated without that limit) the one
with the smallest predicted IAE of the paper's step is chosen - the SISO loop simulated with its
command saturated at the available force (:func:`_predicted_iae`), which is how the thruster
limits enter: with the original's derivative on the error, the highest-crossover designs rely on
the derivative kick (a PID zero cancelling a slow pole) and are slow once it saturates.

Finding (VITA-1), why the square failed before the unstable-pole bound: the 0.7 m/s body current
makes the sway-yaw pair unstable (the Munk moment, a real mode at +1.79 1/s, 43 % of the yaw
channel's response at 1.79 rad/s, 42 % of the sway channel's, 0.016 % of roll's). With the yaw
loop closed before sway, yaw has to stabilise it; without the bound the search settled for a
0.21 rad/s crossover (60 deg, other crossings 17 deg) whose integral corner ``ki / kp`` = 0.041
1/s left a closed-loop mode of about 24 s: in the square every leg's yaw transient (up to 33 deg
on the lower legs) decayed with it, and the mixed m + deg distance to waypoint 7 stayed above the
0.2 switching radius until the 300 s cap (waypoints reached at 18.6, 37.3, 56.0, 74.8, 158.1 and
241.3 s, nothing saturated). 60 deg cannot be met above 2 x 1.79 rad/s (the unstable pole, the
thruster lag and the delay put the channel's phase at -204 deg at 3 rad/s); the design settles
for 40 deg at 3.7 rad/s, a loop fast enough to hold the Munk mode, and completes the square
(166.4 s at the 300 s cap; the manual gains 158.95 s). What it leaves: that yaw loop is soft at low
frequency (kp = 0.061 N m/deg), so a sway motion turns the heading (Munk moment) and the rotated
trim force feeds sway back; the sway channel seen by the y loop has a phase of -204 to -219 deg
from 0.3 to 2 rad/s (-154 to -171 deg decoupled), 60 deg is met only at 0.32 rad/s, and the
sway-yaw pair stays lightly damped: the 5 deg yaw step rings with a period of about 8 s (step IAE
48.6 against the manual gains' 5.4) and the y step is slow (19.3 against 5.4). A lower target
for y (40 deg at 1.8 rad/s) would be faster; the design keeps the 60 deg wherever it can be met.

Finding (VITA-1): the roll and pitch channels are a lightly damped hydrostatic resonance (7.1 and
7.7 rad/s, damping ratio 0.01) behind the 0.175 s thruster lag. A PID cannot
put its crossover above the resonance with 60 deg (it would need more than 90 deg of lead), and
below it the resonance crosses 1 again: 60 deg at the design crossover is reached, but the other
crossings keep only about 20 deg (the best over kd on the grid), hence the 15 deg floor.

As an :class:`~tuners.optimizer.Optimizer` it asks exactly one point - the design mapped into the
stage's unit cube, clipped to the box (the gains outside the box are listed in
:attr:`ModelBased.outside_box` and warned about) - then returns an empty array, which the loop
records as ``stop_reason = "optimizer"``. It ignores the costs it is told.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from uuv_envs.gains import DOFS
from uuv_envs.params import PlantConfig
from uuv_envs.tasks import STEP_AMPLITUDES
from uuv_envs.validation import check_bool, check_real

__all__ = ["ModelBased", "LoopDesign", "design_loop", "design_gains"]


@dataclass(frozen=True)
class LoopDesign:
    """The design of one loop.

    Attributes
    ----------
    loop : str
    gains : ndarray, shape (3,)
        ``[kp, ki, kd]`` in the loop's units (:mod:`uuv_envs.gains`).
    crossover : float
        Gain-crossover frequency, rad/s.
    phase_margin : float
        Measured phase margin, deg.
    kick : float
        ``kp * step`` relative to the available force or moment along the loop (<= 1).
    worst_margin : float
        Smallest phase margin over every gain crossover of the loop, deg (a lightly damped
        attitude resonance can cross 1 again above the design crossover).
    n_crossings : int
        Number of gain crossovers.
    unstable_pole : float
        Modulus of the channel's fastest unstable pole, 1/s (0 if the channel has none); the
        crossover is at least ``unstable_pole_factor`` times above it.
    """

    loop: str
    gains: np.ndarray
    crossover: float
    phase_margin: float
    kick: float
    worst_margin: float = math.nan
    n_crossings: int = 1
    unstable_pole: float = 0.0


def _available(plant: PlantConfig, thrust: np.ndarray, i: int) -> float:
    """Largest |command| along DOF ``i`` that keeps every thruster within its limits (either sign), N or N m."""
    th = plant.thrusters
    col = th.allocation_matrix[:, i]
    out = math.inf
    for sign in (1.0, -1.0):
        for f, a in zip(thrust, sign * col):
            if a > 1e-12:
                out = min(out, (th.max_thrust_n - f) / a)
            elif a < -1e-12:
                out = min(out, (th.min_thrust_n - f) / a)
    return out


def _has_visible_unstable_mode(sys, tol: float = 1e-7) -> bool:
    """:func:`_has_visible_unstable_mode_abc` of a ``control`` system."""
    return _has_visible_unstable_mode_abc(np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C), tol)


def _has_visible_unstable_mode_abc(a: np.ndarray, b: np.ndarray, c: np.ndarray, tol: float = 1e-7) -> bool:
    """True if the SISO system has an unstable mode of its own (:func:`_visible_unstable_poles`)
    or a neutral one (|Re| <= 1e-6) that its input reaches and its output sees (PBH test).

    The SISO channel carries the states of the whole vehicle; modes of other channels that this
    loop neither excites nor observes (the other positions' integrators, for instance), or sees
    only through a weak coupling, are not its to stabilise.
    """
    if _visible_unstable_poles(a, b, c):
        return True
    lam, right = np.linalg.eig(a)
    left = np.linalg.inv(right)  # rows: left eigenvectors scaled so that left @ right = I
    for k in np.flatnonzero((lam.real >= -1e-9) & (lam.real <= 1e-6)):
        v = right[:, k]
        w = left[k]
        # the test is scale-free; near-defective modes (repeated integrator poles) give left
        # eigenvectors with huge entries, so scale w to a largest entry of 1 before any norm
        w = w / max(float(np.max(np.abs(w))), np.finfo(float).tiny)
        seen = np.linalg.norm(c @ v) > tol * np.linalg.norm(v) * max(np.linalg.norm(c), 1.0)
        reached = np.linalg.norm(w @ b) > tol * np.linalg.norm(w) * max(np.linalg.norm(b), 1.0)
        if seen and reached:
            return True
    return False


def _freq(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: float, w: np.ndarray) -> np.ndarray:
    """Frequency response ``C (j w I - A)^-1 B + D`` of a SISO state-space model at ``w``."""
    n = a.shape[0]
    eye = np.eye(n)
    return np.array([(c @ np.linalg.solve(1j * wk * eye - a, b)).item() + d for wk in w])


def _pid_ss(kp: float, ki: float, kd: float, nf: float) -> tuple[np.ndarray, ...]:
    """The kernel's PID (states I, F) as matrices: C(s) = kp + ki / s + kd N s / (s + N)."""
    return (
        np.array([[0.0, 0.0], [0.0, -nf]]),
        np.array([[1.0], [nf * kd]]),
        np.array([[ki, -nf]]),
        kp + nf * kd,
    )


def _loop(plant_abcd, pid_abcd):
    """Series ``L = G C`` and its unity-feedback closed-loop matrix."""
    ag, bg, cg, dg = plant_abcd
    ac, bc, cc, dc = pid_abcd
    ng, nc = ag.shape[0], ac.shape[0]
    a = np.block([[ag, bg @ cc], [np.zeros((nc, ng)), ac]])
    b = np.vstack([bg * dc, bc])
    c = np.hstack([cg, dg * cc])
    acl = a - b @ c  # dg = 0: the plant is strictly proper
    return (a, b, c, 0.0), (acl, b, c)


def _pid_freq(kp: float, ki: float, kd: float, nf: float, w: np.ndarray) -> np.ndarray:
    s = 1j * np.asarray(w, float)
    return kp + ki / s + kd * nf * s / (s + nf)


def _crossings(g_grid: np.ndarray, g_at, c_of, w: np.ndarray) -> list[tuple[float, float]]:
    """Gain crossovers of ``L = G C`` on the grid ``w`` (log-interpolated, then evaluated exactly)
    with their margins ``180 - |arg L|``, deg."""
    resp = g_grid * c_of(w)
    above = np.abs(resp) >= 1.0
    out = []
    for k in np.flatnonzero(above[:-1] != above[1:]):
        m0, m1 = np.log(np.abs(resp[k])), np.log(np.abs(resp[k + 1]))
        t = m0 / (m0 - m1)
        wc = float(np.exp(np.log(w[k]) + t * (np.log(w[k + 1]) - np.log(w[k]))))
        ph = math.degrees(np.angle(g_at(wc) * c_of(np.array([wc]))[0]))
        out.append((wc, 180.0 - abs(ph)))
    return out


def design_loop(
    channel,
    *,
    loop: str,
    filter_rate: float,
    available: float,
    step: float,
    phase_margin_deg: float = 60.0,
    integral_ratio: float = 5.0,
    max_crossover: float = 50.0,
    min_margin_deg: float = 15.0,
    phase_margin_floor_deg: float = 30.0,
    unstable_pole_factor: float = 2.0,
) -> LoopDesign:
    """Shape one SISO channel (a ``control`` system from the loop's command to its output).

    The target phase margin is ``phase_margin_deg``; if no crossover meets the constraints with
    it, the target is lowered in steps of 5 deg down to ``phase_margin_floor_deg`` and the first
    that can be met is kept (:attr:`LoopDesign.phase_margin` says which). If the channel has
    unstable modes that its input reaches and its output sees, the crossover must lie at least
    ``unstable_pole_factor`` times above the fastest of them (see the module docstring).

    Raises
    ------
    ValueError
        If no crossover on the grid meets the constraints at any target down to the floor.
    """
    g_abcd = _abcd(channel)
    poles = _visible_unstable_poles(*g_abcd[:3])
    pole = max((abs(p) for p in poles), default=0.0)
    min_crossover = unstable_pole_factor * pole
    targets = [phase_margin_deg]
    while targets[-1] - 5.0 >= phase_margin_floor_deg - 1e-9:
        targets.append(targets[-1] - 5.0)
    for target in targets:
        for corner_limit in (True, False):
            best = _search(
                channel,
                loop,
                float(filter_rate),
                available,
                step,
                target,
                integral_ratio,
                max_crossover,
                min_margin_deg,
                corner_limit,
                min_crossover=min_crossover,
            )
            if best is not None:
                return replace(best, unstable_pole=pole)
    raise ValueError(
        f"No PID for the {loop!r} loop reaches a phase margin of {phase_margin_floor_deg:g} deg or more within "
        f"the thruster limits at crossovers from {min_crossover:.3g} up to {max_crossover:g} rad/s."
    )


def _abcd(channel) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    return (np.asarray(channel.A), np.asarray(channel.B), np.asarray(channel.C), float(np.asarray(channel.D).item()))


def _visible_unstable_poles(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> list[complex]:
    """The channel's own unstable poles: eigenvalues with Re > 1e-6 1/s whose modal term
    ``(c v)(w b) / (s - lambda)`` carries at least :data:`MODAL_WEIGHT` of the channel's response
    at ``|s| = |lambda|`` (the integrators at 0 are not counted).

    A mode of another channel that this one reaches and sees only through a weak coupling (the
    sway-yaw Munk mode in roll: 1.6e-4 of the roll response) is not this loop's to stabilise: a
    SISO loop cannot move it, and the loop that owns it will.
    """
    return [lam for lam, weight in _modal_weights(a, b, c) if lam.real > 1e-6 and weight >= MODAL_WEIGHT]


def _modal_weights(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> list[tuple[complex, float]]:
    """``(lambda, |modal term / G|)`` at ``s = j |lambda|`` for every eigenvalue with Re > 1e-6."""
    lam, right = np.linalg.eig(a)
    left = np.linalg.inv(right)
    out = []
    for k in np.flatnonzero(lam.real > 1e-6):
        res = complex((c @ right[:, k]).item() * (left[k] @ b).item())
        w = abs(lam[k])
        g = complex((c @ np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b)).item())
        weight = abs(res / (1j * w - lam[k])) / max(abs(g), 1e-300)
        out.append((complex(lam[k]), float(weight)))
    return out


def _search(
    channel,
    loop,
    nf,
    available,
    step,
    phase_margin_deg,
    integral_ratio,
    max_crossover,
    min_margin_deg,
    corner_limit,
    select="iae",
    min_crossover: float = 0.0,
) -> LoopDesign | None:
    """The feasible design with the smallest predicted step IAE (or the highest crossover), or None."""
    g_abcd = _abcd(channel)
    target = math.radians(-180.0 + phase_margin_deg)
    grid = np.logspace(-3, 3, 1200)
    g_grid = _freq(*g_abcd, grid)

    def g_at(wk: float) -> complex:
        return complex(_freq(*g_abcd, np.array([wk]))[0])

    candidates: list[LoopDesign] = []
    for wc in np.logspace(-2, math.log10(max_crossover), 60):
        if wc < min_crossover:
            continue
        g = g_at(wc)
        if g == 0 or not np.isfinite(g):
            continue
        c_need = np.exp(1j * target) / g
        # C(j w) = kp - j ki / w + kd D with D = N j w / (j w + N): two real equations in three
        # gains; kd is the free one: kp = Re(c) - kd Re(D), ki = w (kd Im(D) - Im(c)).
        dd = nf * 1j * wc / (1j * wc + nf)
        lo = max(0.0, c_need.imag / dd.imag)
        hi = c_need.real / dd.real
        if hi < lo:
            continue
        # the classical split ki = kp w_c / ratio if it is feasible, else the feasible kd with the
        # best worst margin; the integral corner ki / kp stays at or below the crossover
        kd_star = (c_need.imag + c_need.real / integral_ratio) / (dd.imag + dd.real / integral_ratio)
        classical = lo <= kd_star <= hi
        choice = None
        for n_try, kd in enumerate([min(hi, max(lo, kd_star)), *np.linspace(lo, hi, 13)]):
            kp = max(0.0, c_need.real - kd * dd.real)
            ki = max(0.0, wc * (kd * dd.imag - c_need.imag))
            kick = kp * step / available
            if kick > 1.0 or (corner_limit and ki > kp * wc * (1.0 + 1e-9)):
                continue
            crossings = _crossings(g_grid, g_at, lambda w, a=(kp, ki, kd): _pid_freq(*a, nf, w), grid)
            worst = min((pm for _, pm in crossings), default=-1.0)
            if worst < min_margin_deg or not crossings:
                continue
            l_abcd, (acl, _, _) = _loop(g_abcd, _pid_ss(kp, ki, kd, nf))
            if _has_visible_unstable_mode_abc(acl, l_abcd[1], l_abcd[2]):
                continue
            if choice is None or worst > choice.worst_margin + 1e-9:
                choice = LoopDesign(
                    loop=loop,
                    gains=np.array([kp, ki, kd]),
                    crossover=wc,
                    phase_margin=phase_margin_deg,
                    kick=kick,
                    worst_margin=worst,
                    n_crossings=len(crossings),
                )
            if n_try == 0 and classical:
                break  # the classical split is feasible: keep it
        if choice is not None:
            candidates.append(choice)
    if not candidates:
        return None
    if select == "crossover":
        return candidates[-1]  # the grid ascends: the last feasible crossover is the highest
    return min(candidates, key=lambda c: _predicted_iae(g_abcd, c.gains, nf, step, available))


def _predicted_iae(g_abcd, gains, nf: float, step: float, available: float, horizon: float = 19.0, dt: float = 0.01) -> float:
    """IAE of the SISO loop's step of size ``step`` with the command saturated at ``+-available``.

    The plant is sampled exactly (zero-order hold at ``dt``); the PID is the kernel's, advanced
    with the error held over the sample (its filter exactly). The saturation is what makes the
    derivative kick of the original's derivative on the error matter: a design whose fast
    response relies on the kick (a PID zero cancelling a slow pole) is slow once the kick is cut.
    """
    from scipy.linalg import expm

    ag, bg, cg, _ = g_abcd
    n = ag.shape[0]
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = ag * dt
    m[:n, n] = bg[:, 0] * dt
    e = expm(m)
    phi, gam = e[:n, :n], e[:n, n]
    cg = cg.reshape(-1)
    kp, ki, kd = gains
    decay = math.exp(-nf * dt)
    x = np.zeros(n)
    integ = 0.0
    filt = 0.0
    iae = 0.0
    err_prev = step
    for _ in range(int(horizon / dt)):
        err = step - float(cg @ x)
        if not math.isfinite(err) or abs(err) > 1e3 * abs(step):
            return math.inf
        u = kp * err + ki * integ + nf * (kd * err - filt)
        u = min(available, max(-available, u))
        x = phi @ x + gam * u
        integ += dt * err
        filt = decay * filt + (1.0 - decay) * kd * err
        iae += 0.5 * dt * (abs(err_prev) + abs(err))
        err_prev = err
    return iae


@functools.lru_cache(maxsize=4)
def _linearization(plant: PlantConfig):
    from uuv_envs.analysis.linearize import linearization

    return linearization(plant)


#: Smallest share of a channel's response (at the mode's own frequency) that makes an unstable
#: mode the channel's own (:func:`_visible_unstable_poles`).
MODAL_WEIGHT = 0.01

#: Loop-closing order of the sequential design: attitude, then positions (the paper's order, and
#: the one :func:`tuners.propose_plan` finds for VITA-1 with the manual gains).
ORDER: tuple[str, ...] = ("roll", "pitch", "yaw", "z", "x", "y")


@functools.lru_cache(maxsize=16)
def _design_all(
    plant: PlantConfig,
    phase_margin_deg: float,
    integral_ratio: float,
    max_crossover: float,
    min_margin: float,
    sequential: bool,
    phase_margin_floor_deg: float = 30.0,
    unstable_pole_factor: float = 2.0,
) -> dict[str, LoopDesign]:
    import control

    from uuv_envs.analysis.coupling import pid_controller
    from uuv_envs.gains import dof_index

    lin = _linearization(plant)
    gains = np.zeros(18)
    out = {}
    for loop in ORDER:
        i = dof_index(loop)
        if sequential:  # the full linear model with the loops designed so far closed
            closed = control.feedback(lin.system, pid_controller(gains, plant.derivative_filter_rate))
            channel = closed[i, i]
        else:
            channel = lin.channel(loop)
        out[loop] = design_loop(
            channel,
            loop=loop,
            filter_rate=plant.derivative_filter_rate,
            available=_available(plant, lin.trim.thrust_n, i),
            step=STEP_AMPLITUDES[loop],
            phase_margin_deg=phase_margin_deg,
            integral_ratio=integral_ratio,
            max_crossover=max_crossover,
            min_margin_deg=min_margin,
            phase_margin_floor_deg=phase_margin_floor_deg,
            unstable_pole_factor=unstable_pole_factor,
        )
        gains[3 * i : 3 * i + 3] = out[loop].gains
    return out


def design_gains(
    plant: PlantConfig | None = None,
    *,
    loops: tuple[str, ...] = DOFS,
    phase_margin_deg: float = 60.0,
    integral_ratio: float = 5.0,
    max_crossover: float = 50.0,
    min_margin_deg: float = 15.0,
    sequential: bool = True,
    phase_margin_floor_deg: float = 30.0,
    unstable_pole_factor: float = 2.0,
) -> tuple[np.ndarray, dict[str, LoopDesign]]:
    """The model-based gains of ``loops`` (kp, ki, kd each, in the given order) and each loop's design.

    With the default ``loops`` (all six) the array is the 18-gain vector x .. yaw. ``sequential``
    designs each loop on the full linear model with the loops before it in :data:`ORDER` closed
    (sequential loop closing: the sway-yaw Munk instability of the current is then in the yaw
    channel); otherwise on the decoupled channel (:meth:`~uuv_envs.analysis.Linearization.channel`).
    """
    plant = PlantConfig() if plant is None else plant
    args = (
        float(phase_margin_deg),
        float(integral_ratio),
        float(max_crossover),
        float(min_margin_deg),
        bool(sequential),
        float(phase_margin_floor_deg),
        float(unstable_pole_factor),
    )
    d = _design_all(plant, *args)
    return np.concatenate([d[loop].gains for loop in loops]), {loop: d[loop] for loop in loops}


class ModelBased:
    """Loop-shaping PID design on the linear model: one point, no search.

    Parameters
    ----------
    context : OptimizerContext
        The stage: its loops, box and plant are used.
    seed : int
        Unused (the design is deterministic).
    phase_margin_deg : float
        Target phase margin, deg (default 60, as MATLAB's ``pidtune``).
    integral_ratio : float
        ``w_c / (ki / kp)``: how far below the crossover the integral corner lies.
    max_crossover : float
        Highest crossover considered, rad/s.
    min_margin_deg : float
        Smallest phase margin allowed at any other gain crossover, deg.
    sequential : bool
        Sequential loop closing on the full linear model (default) or decoupled channels.
    phase_margin_floor_deg : float
        Lowest phase margin the design settles for when ``phase_margin_deg`` cannot be met, deg.
    unstable_pole_factor : float
        The crossover of a loop whose channel is open-loop unstable is at least this many times
        its fastest unstable pole.
    """

    @dataclass(frozen=True, kw_only=True)
    class Options:
        """Options of the model-based design (see the class docstring)."""

        phase_margin_deg: float = 60.0
        integral_ratio: float = 5.0
        max_crossover: float = 50.0
        min_margin_deg: float = 15.0
        sequential: bool = True
        phase_margin_floor_deg: float = 30.0
        unstable_pole_factor: float = 2.0

        def __post_init__(self) -> None:
            check_real(self.phase_margin_deg, "phase_margin_deg", "ModelBased", low=0.0, low_open=True, high=89.0)
            check_real(self.integral_ratio, "integral_ratio", "ModelBased", low=0.0, low_open=True)
            check_real(self.max_crossover, "max_crossover", "ModelBased", low=0.0, low_open=True)
            check_real(self.min_margin_deg, "min_margin_deg", "ModelBased", low=0.0, high=self.phase_margin_deg)
            check_bool(self.sequential, "sequential", "ModelBased")
            check_real(self.phase_margin_floor_deg, "phase_margin_floor_deg", "ModelBased", low=0.0, high=self.phase_margin_deg)
            check_real(self.unstable_pole_factor, "unstable_pole_factor", "ModelBased", low=0.0)

    def __init__(self, *, context, seed: int, **options: Any) -> None:
        self.options = self.Options(**options)
        self._space = context.space
        loops = tuple(context.stage.loops)
        env = getattr(context, "env", None)
        plant = getattr(env, "plant", None) or PlantConfig()
        self.gains, self.designs = design_gains(
            plant,
            loops=loops,
            phase_margin_deg=self.options.phase_margin_deg,
            integral_ratio=self.options.integral_ratio,
            max_crossover=self.options.max_crossover,
            min_margin_deg=self.options.min_margin_deg,
            sequential=self.options.sequential,
            phase_margin_floor_deg=self.options.phase_margin_floor_deg,
            unstable_pole_factor=self.options.unstable_pole_factor,
        )
        unit = np.asarray(self._space.to_unit(self.gains), float)
        outside = (unit < 0.0) | (unit > 1.0)
        self.outside_box: tuple[str, ...] = tuple(n for n, o in zip(self._space.names, outside) if o)
        if self.outside_box:
            warnings.warn(
                "The model-based design lies outside the stage's box in "
                + ", ".join(f"{n} = {g:.4g}" for n, g, o in zip(self._space.names, self.gains, outside) if o)
                + "; it is clipped to the box.",
                UserWarning,
                stacklevel=2,
            )
        self._point = np.clip(unit, 0.0, 1.0)[None, :]
        self._asked = False

    def ask(self, n: int) -> np.ndarray:
        if self._asked:
            return np.zeros((0, self._space.dim))
        self._asked = True
        return self._point.copy()

    def tell(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray) -> None:
        pass

    def close(self) -> None:
        pass
