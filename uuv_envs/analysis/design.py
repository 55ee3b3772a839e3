"""Loop-shaping PID design on the linear model: the model-based gains, with zero simulations of the task.

The loops are closed one at a time in :data:`ORDER` (roll, pitch, yaw, z, x, y); each is designed
on its SISO channel of the full linear model of :func:`uuv_envs.analysis.linearization` (hover
against the current, the thruster lag and the Pade-approximated hold and delay) with the loops
before it closed, so that a mode the couplings create (the current's sway-yaw Munk mode) is in
the channel of the loop that must hold it (``sequential=False``: the decoupled channel of
:meth:`~uuv_envs.analysis.Linearization.channel` instead).

Each channel is shaped in the manner of MATLAB's ``pidtune``: the kernel's parallel PID
``C(s) = kp + ki / s + kd N s / (s + N)`` (:func:`~uuv_envs.analysis.lti.pid_response`, the plant's
filter rate ``N``) is solved exactly so that ``L(j w_c) = G C`` has unit magnitude and a phase of
``-180 + phase_margin_deg``: two real equations in three non-negative gains, closed by the
classical split ``ki = kp w_c / integral_ratio`` (the integral corner a fixed ratio below the
crossover) where it is feasible, else by the feasible ``kd`` with the best worst margin. The
crossovers lie on a log grid up to ``max_crossover``; a design at one of them is feasible if

* ``kp, ki, kd >= 0``;
* the loop, measured on its frequency response (:func:`~uuv_envs.analysis.lti.crossings`), keeps
  at least ``min_margin_deg`` at every other gain crossover (a lightly damped attitude resonance
  crosses 1 again) and the SISO closed loop has no unstable mode of its own;
* the proportional kick of the paper's step, ``kp * step``, fits in the thrusters' headroom at
  the trim along the loop's allocation column (:func:`available_command`); the derivative kick
  ``N kd step`` of the original's derivative on the error saturates the thrusters for a few
  milliseconds for any ``kd > 0`` and is not constrained;
* if the channel has an unstable mode of its own, the crossover is at least
  ``unstable_pole_factor`` times its modulus (the loop-shaping rule ``w_c > 2 |p|`` for a
  right-half-plane pole, the dual of ``w_c < z / 2`` for a zero). A mode is the channel's own if
  its modal term carries at least :data:`MODAL_WEIGHT` of the channel's response at its
  frequency: a mode another loop owns, seen through a weak coupling, is not this loop's to move.

If no crossover meets these with the target margin, the target is lowered in steps of 5 deg down
to ``phase_margin_floor_deg`` and the first that can be met is kept (:attr:`LoopDesign.phase_margin`);
as for ``pidtune``, a fast enough crossover can restrict the margin reachable. Among the feasible
designs (the integral corner ``ki / kp`` at or below the crossover; if none keeps it there, the
search is repeated without that limit) the one with the smallest predicted IAE of the paper's
step is chosen: the sampled SISO loop with its command saturated at the available force
(:func:`predicted_iae`), which is how the thruster limits enter - a design relying on the
derivative kick is slow once the kick is cut. The reasons for these choices and the variants
rejected are in ``docs/decisions/model_based.md``.

Needs python-control (the ``analysis`` extra).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields, replace

import numpy as np

from uuv_envs.analysis.coupling import pid_controller
from uuv_envs.analysis.linearize import linearization
from uuv_envs.analysis.lti import crossings, frequency_response, pid_matrices, pid_response, zoh
from uuv_envs.gains import DOFS, dof_index
from uuv_envs.params import PlantConfig
from uuv_envs.tasks import STEP_AMPLITUDES
from uuv_envs.validation import check_bool, check_real

__all__ = [
    "ORDER",
    "MODAL_WEIGHT",
    "DesignOptions",
    "LoopDesign",
    "available_command",
    "design_loop",
    "design_gains",
    "predicted_iae",
]

#: Smallest share of a channel's response (at the mode's own frequency) that makes an unstable
#: mode the channel's own.
MODAL_WEIGHT = 0.01

#: Loop-closing order of the sequential design: attitude, then positions (the paper's order, and
#: the one :func:`tuners.propose_plan` finds for VITA-1 with the manual gains).
ORDER: tuple[str, ...] = ("roll", "pitch", "yaw", "z", "x", "y")

#: The frequency grid on which a design's crossings are searched, rad/s.
_GRID = np.logspace(-3, 3, 1200)


@dataclass(frozen=True, kw_only=True)
class DesignOptions:
    """Options of the loop-shaping design (module docstring).

    Parameters
    ----------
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

    phase_margin_deg: float = 60.0
    integral_ratio: float = 5.0
    max_crossover: float = 50.0
    min_margin_deg: float = 15.0
    sequential: bool = True
    phase_margin_floor_deg: float = 30.0
    unstable_pole_factor: float = 2.0

    def __post_init__(self) -> None:
        owner = "the model-based design"
        pm = check_real(self.phase_margin_deg, "phase_margin_deg", owner, low=0.0, low_open=True, high=89.0)
        checked = {
            "phase_margin_deg": pm,
            "integral_ratio": check_real(self.integral_ratio, "integral_ratio", owner, low=0.0, low_open=True),
            "max_crossover": check_real(self.max_crossover, "max_crossover", owner, low=0.0, low_open=True),
            "min_margin_deg": check_real(self.min_margin_deg, "min_margin_deg", owner, low=0.0, high=pm),
            "sequential": check_bool(self.sequential, "sequential", owner),
            "phase_margin_floor_deg": check_real(self.phase_margin_floor_deg, "phase_margin_floor_deg", owner, low=0.0, high=pm),
            "unstable_pole_factor": check_real(self.unstable_pole_factor, "unstable_pole_factor", owner, low=0.0),
        }
        for f in fields(self):
            object.__setattr__(self, f.name, checked[f.name])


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
        Phase margin at the crossover (the target the design reached), deg.
    kick : float
        ``kp * step`` relative to the available force or moment along the loop (<= 1).
    worst_margin : float
        Smallest phase margin over every gain crossover of the loop, deg.
    n_crossings : int
        Number of gain crossovers.
    unstable_pole : float
        Modulus of the channel's fastest unstable pole of its own, 1/s (0 if none); the crossover
        is at least ``unstable_pole_factor`` times above it.
    """

    loop: str
    gains: np.ndarray
    crossover: float
    phase_margin: float
    kick: float
    worst_margin: float = math.nan
    n_crossings: int = 1
    unstable_pole: float = 0.0


def available_command(plant: PlantConfig, thrust: np.ndarray, i: int) -> float:
    """Largest ``|command|`` along DOF ``i`` that keeps every thruster within its limits from ``thrust``
    (either sign), N or N m."""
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


def _abcd(channel) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    return (np.asarray(channel.A), np.asarray(channel.B), np.asarray(channel.C), float(np.asarray(channel.D).item()))


def _modal_weights(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> list[tuple[complex, float]]:
    """``(lambda, |modal term / G|)`` at ``s = j |lambda|`` for every eigenvalue with Re > 1e-6.

    The modal term of eigenvalue ``lambda`` is ``(c v)(w b) / (s - lambda)`` with ``v`` and ``w``
    its right and left eigenvectors (``w v = 1``).
    """
    lam, right = np.linalg.eig(a)
    left = np.linalg.inv(right)
    out = []
    for k in np.flatnonzero(lam.real > 1e-6):
        res = complex((c @ right[:, k]).item() * (left[k] @ b).item())
        w = abs(lam[k])
        g = complex(frequency_response((a, b, c, 0.0), w)[0])
        weight = abs(res / (1j * w - lam[k])) / max(abs(g), 1e-300)
        out.append((complex(lam[k]), float(weight)))
    return out


def _own_unstable_poles(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> list[complex]:
    """The unstable poles (Re > 1e-6 1/s) whose modal term carries at least :data:`MODAL_WEIGHT` of
    the response at their frequency (the integrators at 0 are not counted)."""
    return [lam for lam, weight in _modal_weights(a, b, c) if lam.real > 1e-6 and weight >= MODAL_WEIGHT]


def _has_own_unstable_mode(a: np.ndarray, b: np.ndarray, c: np.ndarray, tol: float = 1e-7) -> bool:
    """True if the SISO system has an unstable mode of its own (:func:`_own_unstable_poles`) or a
    neutral one (|Re| <= 1e-6) that its input reaches and its output sees (PBH test).

    The SISO channel carries the states of the whole vehicle; modes of other channels that this
    loop neither excites nor observes (the other positions' integrators), or sees only through a
    weak coupling, are not its to stabilise.
    """
    if _own_unstable_poles(a, b, c):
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


def _closed_loop(g_abcd, pid_abcd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C)`` of the unity-feedback closed loop of ``L = G C`` (``G`` strictly proper)."""
    ag, bg, cg, dg = g_abcd
    ac, bc, cc, dc = pid_abcd
    ng, nc = ag.shape[0], ac.shape[0]
    a = np.block([[ag, bg @ cc], [np.zeros((nc, ng)), ac]])
    b = np.vstack([bg * dc, bc])
    c = np.hstack([cg, dg * cc])
    return a - b @ c, b, c


def predicted_iae(g_abcd, gains, nf: float, step: float, available: float, horizon: float = 19.0, dt: float = 0.01) -> float:
    """IAE of the SISO loop's step of size ``step`` with the command saturated at ``+-available``.

    Parameters
    ----------
    g_abcd : tuple of ndarray
        ``(A, B, C, D)`` of the channel (``D = 0``).
    gains : array_like, shape (3,)
        ``kp, ki, kd``.
    nf : float
        Derivative filter rate, 1/s.
    step, available : float
        Step size (m or deg) and the command limit (N or N m).
    horizon, dt : float
        Length of the simulated step and the sample period, s.

    Returns
    -------
    float
        The IAE, m s or deg s (``inf`` if the loop diverges).

    Notes
    -----
    The plant is sampled exactly (:func:`~uuv_envs.analysis.lti.zoh`); the PID is the kernel's,
    advanced with the error held over the sample (its filter exactly). The saturation is what
    makes the derivative kick of the original's derivative on the error matter.
    """
    ag, bg, cg, _ = g_abcd
    phi, gam = zoh(ag, bg, dt)
    gam = gam[:, 0]
    cg = cg.reshape(-1)
    kp, ki, kd = gains
    decay = math.exp(-nf * dt)
    x = np.zeros(ag.shape[0])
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

    Parameters
    ----------
    channel : control.StateSpace
        Strictly proper SISO channel.
    loop : str
        The loop's name (recorded in the design).
    filter_rate : float
        Derivative filter rate ``N``, 1/s.
    available : float
        Largest command the thrusters can add at the trim, N or N m.
    step : float
        The paper's step of this loop, m or deg.
    phase_margin_deg, integral_ratio, max_crossover, min_margin_deg, phase_margin_floor_deg, unstable_pole_factor
        As :class:`DesignOptions`.

    Raises
    ------
    ValueError
        If no crossover on the grid meets the constraints at any target down to the floor.
    """
    g_abcd = _abcd(channel)
    pole = max((abs(p) for p in _own_unstable_poles(*g_abcd[:3])), default=0.0)
    min_crossover = unstable_pole_factor * pole
    targets = [phase_margin_deg]
    while targets[-1] - 5.0 >= phase_margin_floor_deg - 1e-9:
        targets.append(targets[-1] - 5.0)
    for target in targets:
        for corner_limit in (True, False):
            best = _search(
                channel,
                loop=loop,
                nf=float(filter_rate),
                available=available,
                step=step,
                phase_margin_deg=target,
                integral_ratio=integral_ratio,
                max_crossover=max_crossover,
                min_margin_deg=min_margin_deg,
                corner_limit=corner_limit,
                min_crossover=min_crossover,
            )
            if best is not None:
                return replace(best, unstable_pole=pole)
    raise ValueError(
        f"No PID for the {loop!r} loop reaches a phase margin of {phase_margin_floor_deg:g} deg or more within "
        f"the thruster limits at crossovers from {min_crossover:.3g} up to {max_crossover:g} rad/s."
    )


def _search(
    channel,
    *,
    loop: str,
    nf: float,
    available: float,
    step: float,
    phase_margin_deg: float,
    integral_ratio: float,
    max_crossover: float,
    min_margin_deg: float,
    corner_limit: bool,
    min_crossover: float,
) -> LoopDesign | None:
    """The feasible design with the smallest predicted step IAE at one target margin, or None.

    ``corner_limit`` keeps the integral corner ``ki / kp`` at or below the crossover.
    """
    g_abcd = _abcd(channel)
    target = math.radians(-180.0 + phase_margin_deg)
    g_grid = frequency_response(channel, _GRID)

    candidates: list[LoopDesign] = []
    for wc in np.logspace(-2, math.log10(max_crossover), 60):
        if wc < min_crossover:
            continue
        g = complex(frequency_response(channel, wc)[0])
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

            def loop_response(w, k=(kp, ki, kd)):
                return frequency_response(channel, w) * pid_response(*k, nf, w)

            found = crossings(loop_response, _GRID, g_grid * pid_response(kp, ki, kd, nf, _GRID))
            worst = min((pm for _, pm in found), default=-1.0)
            if worst < min_margin_deg or not found:
                continue
            if _has_own_unstable_mode(*_closed_loop(g_abcd, pid_matrices(kp, ki, kd, nf))):
                continue
            if choice is None or worst > choice.worst_margin + 1e-9:
                choice = LoopDesign(
                    loop=loop,
                    gains=np.array([kp, ki, kd]),
                    crossover=wc,
                    phase_margin=phase_margin_deg,
                    kick=kick,
                    worst_margin=worst,
                    n_crossings=len(found),
                )
            if n_try == 0 and classical:
                break  # the classical split is feasible: keep it
        if choice is not None:
            candidates.append(choice)
    if not candidates:
        return None
    return min(candidates, key=lambda c: predicted_iae(g_abcd, c.gains, nf, step, available))


@functools.lru_cache(maxsize=4)
def _linearization(plant: PlantConfig):
    return linearization(plant)


@functools.lru_cache(maxsize=16)
def _design_all(plant: PlantConfig, options: DesignOptions) -> dict[str, LoopDesign]:
    import control

    lin = _linearization(plant)
    gains = np.zeros(18)
    out = {}
    for loop in ORDER:
        i = dof_index(loop)
        if options.sequential:  # the full linear model with the loops designed so far closed
            channel = control.feedback(lin.system, pid_controller(gains, plant.derivative_filter_rate))[i, i]
        else:
            channel = lin.channel(loop)
        out[loop] = design_loop(
            channel,
            loop=loop,
            filter_rate=plant.derivative_filter_rate,
            available=available_command(plant, lin.trim.thrust_n, i),
            step=STEP_AMPLITUDES[loop],
            phase_margin_deg=options.phase_margin_deg,
            integral_ratio=options.integral_ratio,
            max_crossover=options.max_crossover,
            min_margin_deg=options.min_margin_deg,
            phase_margin_floor_deg=options.phase_margin_floor_deg,
            unstable_pole_factor=options.unstable_pole_factor,
        )
        gains[3 * i : 3 * i + 3] = out[loop].gains
    return out


def design_gains(
    plant: PlantConfig | None = None, *, loops: tuple[str, ...] = DOFS, **options: object
) -> tuple[np.ndarray, dict[str, LoopDesign]]:
    """The model-based gains of ``loops`` (kp, ki, kd each, in the given order) and each loop's design.

    Parameters
    ----------
    plant : PlantConfig, optional
        Default the nominal plant.
    loops : tuple of str
        The loops returned; all six are designed (sequential closing needs them), once per plant
        and options in a process.
    **options
        The fields of :class:`DesignOptions`.

    Returns
    -------
    gains : ndarray, shape (3 len(loops),)
        With the default ``loops`` the 18-gain vector x .. yaw.
    designs : dict
        Loop name -> :class:`LoopDesign`.
    """
    plant = PlantConfig() if plant is None else plant
    if not isinstance(plant, PlantConfig):
        raise TypeError(f"The 'plant' parameter of design_gains must be a PlantConfig. Got {plant!r} instead.")
    d = _design_all(plant, DesignOptions(**options))
    return np.concatenate([d[loop].gains for loop in loops]), {loop: d[loop] for loop in loops}
