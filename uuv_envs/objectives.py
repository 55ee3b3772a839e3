"""Objective design: the cost an environment returns, by name or as a weighted sum of terms.

Terms (all computed by the kernel in the same episode; units in brackets):

* step tasks: ``"iae"`` (the paper's: IAE of the stepped DOF, m s or deg s), ``"ise"`` (m^2 s or
  deg^2 s), ``"itae"`` (m s^2 or deg s^2), ``"overshoot"`` (%), ``"settling-time"`` (s; the
  episode length if the response never settles),
  ``"effort"`` (thrust integral, N s);
* the square: ``"etxiae"`` (the paper's: the integral of e^t times the L1 error), ``"path-iae"``
  (the L1 error without the e^t weight), ``"completion-time"`` (s; the cap if not completed),
  ``"energy"`` (thrust integral, N s).

``"effort"`` and ``"energy"`` are the same term and both names work on both tasks.

The square also has the objective ``"progress"`` (:mod:`uuv_envs.progress`): the paper's
eTxIAE for a completed square, and for an unfinished one a finite cost above every completed
one, ranked by how far along the path the vehicle got (docs/objectives.md). It is a whole
objective, not a term: it takes no weight and mixes with nothing.

An objective is a name (``"itae"``: that term with weight 1), the preset ``"path-iae+time"``
(path IAE plus 1 per second of completion time), or a mapping of terms to weights (``{"iae": 1,
"overshoot": 0.1}``), the weighted sum of the terms. A crashed episode (the kernel stops it)
gets for every term a finite value above anything an episode that does not crash can reach
(twice the bound of the term, from :func:`uuv_envs.kernel.crash_penalty`), as the paper's cost
already does. The paper's own objective (``"iae"`` / ``"etxiae"`` with weight 1) passes the
kernel's cost and log cost through unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from uuv_envs.episode import EpisodeBatch
from uuv_envs.kernel import crash_penalty
from uuv_envs.params import PlantConfig
from uuv_envs.progress import progress_log_cost
from uuv_envs.tasks import StepTask, Task
from uuv_envs.validation import check_real, did_you_mean

__all__ = ["Objective", "as_objective", "STEP_TERMS", "SQUARE_TERMS", "PRESETS", "PROGRESS"]

STEP_TERMS: tuple[str, ...] = ("iae", "ise", "itae", "overshoot", "settling-time", "effort", "energy")
SQUARE_TERMS: tuple[str, ...] = ("etxiae", "path-iae", "completion-time", "energy", "effort")
#: Named objectives beyond the single terms.
PRESETS: dict[str, dict[str, float]] = {"path-iae+time": {"path-iae": 1.0, "completion-time": 1.0}}
#: The square's progress objective (:mod:`uuv_envs.progress`), a whole objective of its own.
PROGRESS = "progress"


@dataclass(frozen=True)
class Objective:
    """A weighted sum of cost terms of one task kind.

    Attributes
    ----------
    weights : tuple of (term, weight)
        Terms (see the module text) and their weights (finite, >= 0, not all 0).
    step : bool
        True for step tasks, False for the square.
    """

    weights: tuple[tuple[str, float], ...]
    step: bool

    @property
    def native(self) -> bool:
        """True if this is the task's own cost with weight 1 (the paper's objective)."""
        return self.weights == ((("iae" if self.step else "etxiae"), 1.0),)

    @property
    def progress(self) -> bool:
        """True for the square's progress objective (:mod:`uuv_envs.progress`)."""
        return self.weights == ((PROGRESS, 1.0),)

    @property
    def label(self) -> str:
        """A readable form, e.g. ``"iae + 0.1 overshoot"``."""
        return " + ".join(t if w == 1.0 else f"{w:g} {t}" for t, w in self.weights)

    def terms(self, batch: EpisodeBatch, task: Task, plant: PlantConfig) -> dict[str, np.ndarray]:
        """Each term's values over the batch (crashed rows get the term's crash value)."""
        crashed = np.asarray(batch.crashed)
        t_end = task.duration_s
        n_thr = plant.thrusters.n_thrusters
        fmax = max(abs(plant.thrusters.max_thrust_n), abs(plant.thrusters.min_thrust_n))
        effort_crash = 2.0 * n_thr * fmax * t_end
        out: dict[str, np.ndarray] = {}
        for term, _ in self.weights:
            if term in ("effort", "energy"):
                out[term] = np.where(crashed, effort_crash, batch.thrust_effort_ns)
                continue
            if self.step:
                pen, _ = crash_penalty(task, plant)
                bound = pen / (2.0 * t_end)
                if term == "iae":
                    v, c = batch.cost, pen
                elif term == "ise":
                    v, c = batch.ise, 2.0 * bound**2 * t_end
                elif term == "itae":
                    v, c = batch.itae, 2.0 * bound * t_end**2
                elif term == "overshoot":
                    v, c = batch.step_metrics["overshoot"], 200.0 * bound / max(abs(task.step_size), 1e-12)
                else:  # settling-time: the episode length if it never settles
                    st = batch.step_metrics["settling_time"]
                    v, c = np.where(np.isfinite(st), st, t_end), 2.0 * t_end
            else:
                _, log_pen = crash_penalty(task, plant)
                if term == "etxiae":
                    v, c = batch.cost, math.exp(log_pen) if log_pen < 709.0 else math.inf
                elif term == "path-iae":
                    v, c = batch.path_iae, math.exp(log_pen - t_end) * t_end
                else:  # completion-time: the cap when not completed
                    v = np.where(batch.completed, batch.completion_time_s, t_end)
                    c = 2.0 * t_end
            out[term] = np.where(crashed, c, v)
        return out

    def evaluate(self, batch: EpisodeBatch, task: Task, plant: PlantConfig) -> tuple[np.ndarray, np.ndarray]:
        """``(cost, log_cost)`` arrays of the objective over the batch.

        ``plant`` sets the crash values; pass the plant whose runaway bound is largest (the one
        the task was packed with).
        """
        if self.native:
            return batch.cost.copy(), batch.log_cost.copy()
        if self.progress:
            log_cost = progress_log_cost(batch, task, plant)
            with np.errstate(over="ignore"):
                cost = np.where(batch.completed & ~np.asarray(batch.crashed), batch.cost, np.exp(log_cost))
            return cost, log_cost
        terms = self.terms(batch, task, plant)
        rest = np.zeros(len(batch))
        log_ex = None
        for term, w in self.weights:
            if term == "etxiae" and w > 0:
                _, log_pen = crash_penalty(task, plant)
                lc = np.where(batch.crashed, log_pen, batch.log_cost)
                log_ex = math.log(w) + lc
            else:
                rest = rest + w * terms[term]
        with np.errstate(divide="ignore"):
            log_rest = np.log(np.maximum(rest, 1e-300))
        if log_ex is None:
            return rest, log_rest
        log_cost = np.logaddexp(log_ex, np.where(rest > 0, log_rest, -np.inf))
        with np.errstate(over="ignore"):
            cost = np.exp(log_cost)
        return cost, log_cost


def as_objective(value: object, task: Task, owner: str = "objective") -> Objective:
    """An :class:`Objective` for ``task`` from None (the paper's), a name or a term -> weight mapping.

    Raises
    ------
    TypeError
        For a value of the wrong type or a weight that is not a real number.
    ValueError
        For an unknown name or term (with a "did you mean"), a term of the other task kind,
        a negative or non-finite weight, or all weights 0.
    """
    step = isinstance(task, StepTask)
    terms = STEP_TERMS if step else SQUARE_TERMS
    kind = "step" if step else "square"
    if value is None:
        return Objective(weights=((("iae" if step else "etxiae"), 1.0),), step=step)
    if isinstance(value, Objective):
        if value.step != step:
            raise ValueError(f"The 'objective' parameter of {owner} is a {'step' if value.step else 'square'} objective; "
                             f"this is a {kind} task.")
        return value
    if isinstance(value, str):
        if value == PROGRESS and not step:
            return Objective(weights=((PROGRESS, 1.0),), step=False)
        if value in terms:
            return Objective(weights=((value, 1.0),), step=step)
        if not step and value in PRESETS:
            return as_objective(PRESETS[value], task, owner)
        names = terms + (() if step else (*PRESETS, PROGRESS))
        other = (*SQUARE_TERMS, PROGRESS) if step else STEP_TERMS
        hint = f" {value!r} is an objective of the {'square' if step else 'step'} task." if value in other else ""
        raise ValueError(
            f"The 'objective' parameter of {owner} must be one of {', '.join(map(repr, names))} for a {kind} task, "
            f"or a mapping of them to weights. Got {value!r} instead.{hint}" + ("" if hint else did_you_mean(value, names))
        )
    if isinstance(value, Mapping):
        if not value:
            raise ValueError(f"The 'objective' parameter of {owner} must hold at least one term. Got {{}} instead.")
        weights = []
        for term, w in value.items():
            if term == PROGRESS and not step:
                raise ValueError(
                    f"The 'objective' parameter of {owner} holds {PROGRESS!r} among weighted terms; {PROGRESS!r} is a "
                    f"whole objective that mixes with nothing: pass objective={PROGRESS!r} alone."
                )
            if term not in terms:
                raise ValueError(
                    f"The 'objective' parameter of {owner} holds the unknown {kind}-task term {term!r}; the terms are "
                    f"{', '.join(map(repr, terms))}." + did_you_mean(str(term), terms)
                )
            weights.append((str(term), check_real(w, f"objective[{term!r}]", owner, low=0.0)))
        if all(w == 0.0 for _, w in weights):
            raise ValueError(f"The 'objective' parameter of {owner} must have a positive weight. Got {dict(value)!r} instead.")
        return Objective(weights=tuple(weights), step=step)
    raise TypeError(
        f"The 'objective' parameter of {owner} must be None, a str or a mapping of terms to weights. Got {value!r} instead."
    )

