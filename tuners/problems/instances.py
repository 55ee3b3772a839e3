"""The benchmark's tuning problems as plain instances, with stable ids, for outside harnesses.

An instance is one stage of one of the paper's plan families on one vehicle, nominal or on the
robust training set, with or without the specification: ``<vehicle>/<plan>/<stage>``, such as
``vita1/paper-staged/roll`` or ``bluerov2-heavy/bluerov2-simultaneous-spec-progress/square``
(:data:`INSTANCES`). Each is the :class:`~tuners.plans.Stage` the plan runs, with two changes
that make it a fixed function of its gains (docs/problems.md section 1):

* a position stage (x, y, z) flies the vehicle's manual attitude gains in the attitude loops
  (:meth:`uuv_envs.vehicles.Vehicle.base_gains`) instead of the gains its plan's attitude stages
  tuned, which differ from run to run;
* the objective is the natural log of the cost the plan's optimiser is told (``ln IAE`` on a
  step, ``ln eTxIAE`` on the square, ``ln`` of the progress cost on a ``-progress`` plan); its
  stop threshold becomes the instance's target (the log of the threshold), where the objective
  is the threshold's cost.

The function itself is built by :meth:`Instance.function` (:mod:`tuners.problems.function`): the
stage's environment, the one cost path of the tuning loops.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from importlib.resources import files
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from tuners.plans.catalogue import FAMILIES, PLAN_PREFIX, ROBUST_SUFFIX, builder, robust_plan
from tuners.plans.model import Plan, Stage
from uuv_envs.gains import loop_slots
from uuv_envs.validation import did_you_mean

if TYPE_CHECKING:  # pragma: no cover
    from tuners.problems.function import Function

__all__ = ["INSTANCES", "VEHICLES", "Instance", "BestKnown", "get", "instance_ids", "stage_instance"]

#: The vehicles whose plans are instances (the shipped ones).
VEHICLES: tuple[str, ...] = ("vita1", "bluerov2-heavy")


@dataclass(frozen=True)
class BestKnown:
    """The best objective value measured on an instance, the gains that gave it and what found them.

    Attributes
    ----------
    value : float
        The objective (log cost) of :attr:`gains`; on a constrained instance, of a feasible evaluation.
    gains : tuple of float
        The tuned gains, in the order of :attr:`Instance.names` (physical units).
    found_by : str
        The optimiser and seed (or ``"manual"``: the vehicle's manual gains).
    found_on : str
        The instance whose run found the gains: this one, or another of the same vehicle and stage
        (gains tuned to another cost, the specification or the robust set, flown here).
    budget : int
        Evaluations of the run that found them.
    command : str
        The command that measured it.
    """

    value: float
    gains: tuple[float, ...]
    found_by: str
    found_on: str
    budget: int
    command: str = ""


@dataclass(frozen=True)
class Instance:
    """One tuning problem: a stage to minimise over its box.

    Attributes
    ----------
    id : str
        ``<vehicle>/<plan>/<stage>``.
    vehicle : str
        The vehicle's name.
    plan : str
        The plan the stage comes from (a :data:`tuners.PLANS` name or ``<that>-robust``).
    stage : Stage
        The stage as the instance runs it: its context fixed (no inherited loops).
    """

    id: str
    vehicle: str
    plan: str
    stage: Stage

    @property
    def dimension(self) -> int:
        """Number of gains (3 on a step stage, 18 on the square)."""
        return 3 * len(self.stage.loops)

    @property
    def names(self) -> tuple[str, ...]:
        """The gains' names, as the project names them (``kp_roll``, ``ki_roll``, ``kd_roll``, ...)."""
        return tuple(f"{g}_{d}" for d in self.stage.loops for g in ("kp", "ki", "kd"))

    @property
    def bounds(self) -> np.ndarray:
        """The search box, shape (dimension, 2): low and high of each gain (physical units)."""
        return self.stage.search_box.copy()

    @property
    def budget(self) -> int:
        """The plan's evaluation budget for the stage."""
        return self.stage.max_evaluations

    @property
    def progress(self) -> bool:
        """True if the objective is the square's progress cost rather than the paper's eTxIAE."""
        return self.stage.env_kwargs.get("objective") == "progress"

    @property
    def robust(self) -> bool:
        """True if each evaluation flies the training scenario set (the objective is their CVaR)."""
        return "scenarios" in self.stage.env_kwargs

    @property
    def noisy(self) -> bool:
        """True if repeated evaluations of one gain set differ (the robust set holds sensor noise)."""
        return self.robust

    @property
    def objective(self) -> str:
        """What the objective is: ``'ln IAE'``, ``'ln eTxIAE'`` or ``'ln progress'`` (with ``' (CVaR 0.9)'`` when robust)."""
        name = "ln progress" if self.progress else ("ln eTxIAE" if self.stage.env_id == "UUVSquare" else "ln IAE")
        return name + (f" ({self.stage.env_kwargs['aggregate']} over the training set)" if self.robust else "")

    @property
    def constraints(self) -> tuple[str, ...]:
        """The specification's constraints (``"overshoot <= 10"``, ...); empty for none."""
        return self.stage.specification.texts

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """The names of the constraint values an evaluation returns (``<= 0`` met), in the order of :attr:`constraints`."""
        return self.stage.specification.names

    @property
    def threshold(self) -> float | None:
        """The plan's stop threshold of the stage, on the paper's cost (IAE or eTxIAE), or None."""
        return self.stage.cost_threshold

    @property
    def target(self) -> float | None:
        """The target on the objective: ``ln`` of the plan's threshold, or None (none, or the objective is another cost)."""
        t = self.threshold
        return None if t is None or self.progress else math.log(t)

    @property
    def best_known(self) -> BestKnown | None:
        """The best value measured here (``python -m benchmarks.studies.problem_table``), or None."""
        row = _table().get(self.id)
        if row is None or row.get("best_known") is None:
            return None
        b = row["best_known"]
        return BestKnown(value=float(b["value"]), gains=tuple(map(float, b["gains"])), found_by=str(b["found_by"]),
                         found_on=str(b.get("found_on", self.id)), budget=int(b["budget"]),
                         command=str(b.get("command", "")))

    @property
    def ms_per_evaluation(self) -> float | None:
        """The median wall time of one evaluation measured by the same command (ms, its machine), or None."""
        row = _table().get(self.id)
        return None if row is None else row.get("ms_per_evaluation")

    def function(self, seed: int = 0) -> Function:
        """The instance's objective, built: a :class:`tuners.problems.function.Function`.

        ``seed`` seeds the noise of a robust instance (the env's ``reset(seed=...)``); a nominal
        instance is deterministic whatever the seed.
        """
        from tuners.problems.function import Function

        return Function(self, seed=seed)

    def __repr__(self) -> str:
        return f"Instance({self.id!r}, dimension={self.dimension})"


def stage_instance(plan: Plan, stage: str) -> Stage:
    """Stage ``stage`` of ``plan`` with its context fixed: the loops of the stages it inherits from flown at the
    vehicle's manual gains (the context a position stage has before any tuning), and no dependency left.

    A stage that inherits nothing is returned as it is.
    """
    st = plan.stage(stage)
    if not st.inherit:
        return st
    loops = tuple(loop for dep in st.inherit for loop in plan.stage(dep).loops)
    base = np.array(st.base_gains, dtype=float)
    base[loop_slots(loops)] = st.vehicle.manual()[loop_slots(loops)]
    return replace(st, inherit=(), base_gains=tuple(float(v) for v in base))


def _plan_names() -> tuple[tuple[str, str, bool, str], ...]:
    """(vehicle, family, robust, plan name) of every instance plan, in the table's order."""
    out = []
    for vehicle in VEHICLES:
        for robust in (False, True):
            for fam in FAMILIES:
                name = f"{PLAN_PREFIX[vehicle]}-{fam}" + (ROBUST_SUFFIX if robust else "")
                out.append((vehicle, fam, robust, name))
    return tuple(out)


def _stages_of(family: str) -> tuple[str, ...]:
    return ("square",) if family.startswith("simultaneous") else ("roll", "pitch", "yaw", "x", "y", "z")


#: Every instance id, in a stable order: by vehicle, nominal then robust, family, stage.
INSTANCES: tuple[str, ...] = tuple(
    f"{vehicle}/{name}/{stage}" for vehicle, fam, robust, name in _plan_names() for stage in _stages_of(fam)
)
_PLAN_OF = MappingProxyType({name: (vehicle, fam, robust) for vehicle, fam, robust, name in _plan_names()})


@functools.cache
def _plan(name: str) -> Plan:
    vehicle, fam, robust = _PLAN_OF[name]
    plan = builder(fam)(None if vehicle == "vita1" else vehicle)
    return robust_plan(plan) if robust else plan


def instance_ids(pattern: str | None = None) -> tuple[str, ...]:
    """The instance ids matching a shell-style ``pattern`` (``"vita1/paper-staged/*"``; None: all)."""
    if pattern is None:
        return INSTANCES
    if not isinstance(pattern, str):
        raise TypeError(f"The 'pattern' parameter of instance_ids must be a str or None. Got {pattern!r} instead.")
    import fnmatch

    found = tuple(i for i in INSTANCES if fnmatch.fnmatchcase(i, pattern))
    if not found:
        raise ValueError(
            f"The 'pattern' parameter of instance_ids matches no instance id. Got {pattern!r} instead; ids look like "
            f"{INSTANCES[0]!r}." + did_you_mean(pattern, INSTANCES)
        )
    return found


def get(instance_id: str) -> Instance:
    """The instance of id ``instance_id`` (one of :data:`INSTANCES`)."""
    if not isinstance(instance_id, str):
        raise TypeError(
            f"The 'instance_id' parameter of get must be a str such as {INSTANCES[0]!r}. Got {instance_id!r} instead."
        )
    if instance_id not in INSTANCES:
        raise ValueError(
            f"The 'instance_id' parameter of get must be one of the {len(INSTANCES)} ids of tuners.problems.INSTANCES, "
            f"such as {INSTANCES[0]!r}. Got {instance_id!r} instead." + did_you_mean(instance_id, INSTANCES)
        )
    return _get(instance_id)


@functools.cache
def _get(instance_id: str) -> Instance:
    vehicle, name, stage = instance_id.split("/")
    return Instance(id=instance_id, vehicle=vehicle, plan=name, stage=stage_instance(_plan(name), stage))


#: The shipped table of best known values and timings (``python -m benchmarks.studies.problem_table``).
TABLE_FILE = "problems.json"


@functools.cache
def _table() -> Mapping[str, Mapping[str, Any]]:
    path = files("tuners").joinpath("data", TABLE_FILE)
    if not path.is_file():
        return {}
    data = json.loads(path.read_text(encoding="utf-8"))
    return MappingProxyType(data.get("instances", {}))
