"""The benchmark's runs as the report sees them, read through :class:`tuners.PlanResult`.

A :class:`Run` is one finished record (optimiser x plan x seed); its :class:`StageRun` items
are the stages of the plan, each a *problem* of the statistics (``(plan, stage, seed)``).
Step stages are scored on their cost (IAE); the square stage on ``ln eTxIAE``, whose raw
values span hundreds of orders of magnitude.
"""

from __future__ import annotations

import functools
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from benchmarks.grid import DEFAULT_OPTIMIZERS, vehicle_digest
from tuners.paper import SIMULINK_S_PER_EVAL, SIMULTANEOUS, STAGED
from tuners.results import ClosingEvaluation, PlanResult, StageResult
from uuv_envs.vehicles import VEHICLE_NAMES

__all__ = [
    "Run",
    "StageRun",
    "load_runs",
    "label_runs",
    "vehicles_of",
    "plans_of",
    "optimizers_of",
    "stage_problems",
    "stage_order",
    "has_specification",
    "PLAN_LABEL",
]

#: Short labels of the paper's plans in tables.
PLAN_LABEL = {STAGED: "staged", SIMULTANEOUS: "simultaneous"}


@dataclass(frozen=True, kw_only=True)
class StageRun:
    """One stage of one run, on the report's scale.

    Attributes
    ----------
    plan, optimizer, stage, env_id : str
    seed : int
    dim : int
        Number of tuned gains.
    budget : int
        The stage's evaluation budget.
    threshold : float or None
        The cost threshold on the report's scale (``ln`` of it for the square stage).
    log_scale : bool
        True for the square stage (values are ``ln eTxIAE``), False for step stages (IAE).
    values : ndarray
        Every evaluation's value on the report's scale, shape (n,).
    time : ndarray
        Cumulative simulation plus optimiser time after each evaluation, s, shape (n,).
    evals_to_target : int or None
        1-based evaluation at which the value first fell below the threshold (None: never).
        A stage run without its threshold (``<plan>-full-budget``) is measured against the
        threshold of the built-in plan it came from, so runs at full budget keep the figure.
    evals_to_completion : int or None
        Square stages: 1-based evaluation of the first gains that completed the square (None:
        never, and always for step stages).
    feasible : ndarray of bool
        Per evaluation, whether it met the stage's specification (all True without one), shape (n,).
    safe : ndarray of bool or None
        Per evaluation, whether it stayed inside the vehicle's safety envelope, shape (n,); None
        when the record holds no envelope values (made before the envelope was judged) and they
        were not recomputed (:mod:`benchmarks.report.judging`).
    specification : tuple of str
        The stage's specification as recorded (empty for none).
    best_feasible : bool
        True if the stage's best evaluation (the gains it handed on) met the specification.

    The threshold counts only for a feasible evaluation, as the loop's stop does.
    """

    plan: str
    optimizer: str
    seed: int
    stage: str
    env_id: str
    dim: int
    budget: int
    threshold: float | None
    log_scale: bool
    values: np.ndarray
    time: np.ndarray
    evals_to_target: int | None
    evals_to_completion: int | None = None
    feasible: np.ndarray | None = None
    safe: np.ndarray | None = None
    specification: tuple[str, ...] = ()
    best_feasible: bool = True

    def __post_init__(self) -> None:
        if self.feasible is None:  # a stage without a specification: every evaluation meets it
            object.__setattr__(self, "feasible", np.ones(len(self.values), bool))

    @property
    def n(self) -> int:
        """Evaluations used."""
        return len(self.values)

    @property
    def judged(self) -> bool:
        """True if every evaluation's safety is known."""
        return self.safe is not None

    @property
    def n_unsafe(self) -> int | None:
        """Evaluations outside the safety envelope (None: not judged)."""
        return None if self.safe is None else int(np.count_nonzero(~self.safe))

    @property
    def unsafe_curve(self) -> np.ndarray | None:
        """Unsafe evaluations so far after each evaluation, shape (n,) (None: not judged)."""
        return None if self.safe is None else np.cumsum(~self.safe)

    @property
    def first_feasible(self) -> int | None:
        """1-based evaluation that first met the specification (None: none did)."""
        hit = np.flatnonzero(self.feasible)
        return int(hit[0]) + 1 if len(hit) else None

    @property
    def best_feasible_value(self) -> float:
        """The best value of a feasible evaluation on the report's scale (inf: none was feasible)."""
        v = self.values[self.feasible]
        return float(np.min(v)) if v.size else math.inf

    @property
    def curve(self) -> np.ndarray:
        """Best value so far after each evaluation, shape (n,)."""
        return np.minimum.accumulate(self.values)

    @property
    def best(self) -> float:
        return float(np.min(self.values)) if self.n else math.nan

    @property
    def reached(self) -> bool:
        return self.evals_to_target is not None

    @classmethod
    def from_stage(cls, s: StageResult, *, plan: str, optimizer: str, seed: int) -> StageRun:
        log_scale = s.env_id == "UUVSquare"
        cost = np.array([e.cost for e in s.evaluations], float)
        values = np.array([e.log_cost for e in s.evaluations], float) if log_scale else cost
        feasible = np.array([e.feasible for e in s.evaluations], bool)
        safe = [e.safe for e in s.evaluations]
        thr = s.cost_threshold if s.cost_threshold is not None else _source_threshold(plan, s.stage)
        hit = np.flatnonzero((cost < thr) & feasible) if thr is not None else np.zeros(0, int)
        done = np.flatnonzero([e.completed for e in s.evaluations]) if log_scale else np.zeros(0, int)
        return cls(
            plan=plan,
            optimizer=optimizer,
            seed=seed,
            stage=s.stage,
            env_id=s.env_id,
            dim=len(s.best_gains),
            budget=int(s.max_evaluations),
            threshold=None if thr is None else (math.log(thr) if log_scale else float(thr)),
            log_scale=log_scale,
            values=values,
            time=np.cumsum([e.sim_time_s + e.opt_time_s for e in s.evaluations]),
            evals_to_target=int(hit[0]) + 1 if len(hit) else None,
            evals_to_completion=int(done[0]) + 1 if len(done) else None,
            feasible=feasible,
            safe=None if any(v is None for v in safe) else np.array(safe, bool),
            specification=tuple(s.specification),
            best_feasible=bool(0 <= s.best_index < len(feasible) and feasible[s.best_index]),
        )


def _source_threshold(plan: str, stage: str) -> float | None:
    """The threshold of ``stage`` in the built-in plan a ``<plan>-full-budget`` run came from (else None)."""
    from tuners.plans import PLANS
    from tuners.plans.model import FULL_BUDGET_SUFFIX

    base = plan[: -len(FULL_BUDGET_SUFFIX)] if plan.endswith(FULL_BUDGET_SUFFIX) else None
    if base is None or base not in PLANS:
        return None
    try:
        return PLANS[base].stage(stage).cost_threshold
    except KeyError:
        return None


@dataclass(frozen=True, kw_only=True)
class Run:
    """One finished benchmark run: its record's key and spec, its result and its stages.

    ``plan`` and ``vehicle`` are the labels the report shows: the names, unless two different
    contents share a name in the runs loaded together (two plan files of one name, a vehicle file
    edited between runs, a file named like a shipped vehicle, two budget scales); then each
    content's label carries a short digest or its budget scale, so that no table pools them.
    ``plan_content`` and ``vehicle_content`` are what identifies each. ``closing_feasible`` is
    whether the final gains met the plan's square specification on the closing flight (None:
    not flown, or no such specification; :mod:`benchmarks.report.judging`).
    """

    key: str
    optimizer: str
    seed: int
    result: PlanResult
    stages: tuple[StageRun, ...]
    provenance: dict[str, Any] | None = None
    spec: dict[str, Any] = field(default_factory=dict)
    plan: str = ""
    vehicle: str = ""
    plan_content: tuple[Any, ...] = ()
    vehicle_content: tuple[Any, ...] = ()
    closing_feasible: bool | None = None

    @property
    def n(self) -> int:
        return self.result.n_evaluations

    @property
    def judged(self) -> bool:
        """True if the safety of every evaluation of every stage is known."""
        return all(st.judged for st in self.stages)

    @property
    def n_unsafe(self) -> int | None:
        """Unsafe evaluations over all stages (None: not judged)."""
        return sum(st.n_unsafe for st in self.stages) if self.judged else None  # type: ignore[misc]

    def with_safety(self, safe: Sequence[np.ndarray | None] | None = None, closing_feasible: bool | None = None) -> Run:
        """A copy whose stages carry ``safe`` (one array or None per stage) and whose closing flight is judged.

        A stage whose ``safe`` is None keeps its own; ``closing_feasible`` (None: unknown) is whether
        the final gains met the plan's square specification on the closing flight.
        """
        stages = self.stages
        if safe is not None:
            stages = tuple(st if s is None else replace(st, safe=np.asarray(s, bool)) for st, s in zip(stages, safe))
        return replace(self, stages=stages, closing_feasible=closing_feasible)

    @property
    def wall(self) -> float:
        return float(self.result.wall_time_s)

    @property
    def sim(self) -> float:
        return float(self.result.sim_time_s)

    @property
    def opt(self) -> float:
        return float(self.result.opt_time_s)

    @property
    def simulink_h(self) -> float:
        """Evaluations times the original Simulink model's wall time per evaluation, h."""
        return sum(st.n * SIMULINK_S_PER_EVAL["square" if st.log_scale else "step"] for st in self.stages) / 3600

    def closing(self, label: str) -> ClosingEvaluation | None:
        try:
            return self.result.closing_of(label)
        except KeyError:
            return None

    @property
    def tuned(self) -> ClosingEvaluation | None:
        return self.closing("tuned")

    @property
    def manual(self) -> ClosingEvaluation | None:
        return self.closing("manual")

    @classmethod
    def from_record(cls, record: dict[str, Any], result: PlanResult | None = None) -> Run:
        """A run from an ``ok`` record (``result`` saves parsing ``record['result']`` again), labelled by name."""
        result = PlanResult.from_dict(record["result"]) if result is None else result
        spec = dict(record["spec"])
        optimizer = spec["optimizer"]  # the name asked for (a user factory's path, say)
        seed = int(spec["seed"])
        stages = tuple(StageRun.from_stage(s, plan=result.plan, optimizer=optimizer, seed=seed) for s in result.stages)
        return cls(key=record["key"], optimizer=optimizer, seed=seed, result=result, stages=stages,
                   provenance=record.get("provenance"), spec=spec, plan=result.plan, vehicle=result.vehicle,
                   plan_content=plan_content_key(record, result), vehicle_content=vehicle_content_key(record, result))


def plan_content_key(record: dict[str, Any], result: PlanResult) -> tuple[Any, ...]:
    """What identifies the plan a record ran: its name, the digest of a plan file's content, the budget scale."""
    spec = record.get("spec") or {}
    return (result.plan, spec.get("plan_digest"), float(spec.get("budget_scale", 1.0)))


#: The content digest (:func:`benchmarks.grid.vehicle_digest`) of the shipped vehicle files that changed, by the
#: project version that shipped the older content. bluerov2-heavy until 0.4.0: all four vertical thrusters pushing up
#: (docs/vehicles.md section 3.1). VITA-1's file is unchanged since vehicles became files (0.4.0), and its plant since 0.1.
SHIPPED_BEFORE: dict[tuple[str, str], str] = {("bluerov2-heavy", "0.4.0"): "d47764b4d6a9"}


def vehicle_content_key(record: dict[str, Any], result: PlanResult) -> tuple[Any, ...]:
    """What identifies the vehicle a record flew: its name and the digest of its content.

    Records carry ``vehicle_digest`` (:func:`benchmarks.grid.vehicle_digest`). For older ones, a
    shipped vehicle of a built-in plan is the file the version in the record's provenance shipped
    (:data:`SHIPPED_BEFORE`, else the file of this checkout), and a plan file's vehicle is identified
    by the plan's digest (its content is not recorded: such runs are never flown again).
    """
    digest = record.get("vehicle_digest")
    if digest is None:
        plan_digest = (record.get("spec") or {}).get("plan_digest")
        if plan_digest is None and result.vehicle in VEHICLE_NAMES:
            version = (record.get("provenance") or {}).get("version")
            digest = SHIPPED_BEFORE.get((result.vehicle, str(version)), _shipped_digest(result.vehicle))
        else:
            digest = f"plan {plan_digest}"
    return (result.vehicle, digest)


@functools.cache
def _shipped_digest(name: str) -> str:
    return vehicle_digest(name)


def _distinct(names: dict[tuple[Any, ...], str], describe) -> dict[tuple[Any, ...], str]:
    """content -> label: the name, or ``name [what differs]`` where contents share a name."""
    by_name: dict[str, list[tuple[Any, ...]]] = defaultdict(list)
    for content, name in names.items():
        by_name[name].append(content)
    out = {}
    for name, contents in by_name.items():
        for c in contents:
            out[c] = name if len(contents) == 1 else f"{name} [{describe(c, contents)}]"
    return out


def _plan_difference(c: tuple[Any, ...], group: list[tuple[Any, ...]]) -> str:
    parts = []
    if len({g[1] for g in group}) > 1:
        parts.append(f"plan {c[1]}" if c[1] is not None else "built-in")
    if len({g[2] for g in group}) > 1:
        parts.append(f"budget x{c[2]:g}")
    if not parts and len({g[3] for g in group}) > 1:
        parts.append(f"vehicle {str(c[3][1])[:12]}")
    return ", ".join(parts)


def _vehicle_difference(c: tuple[Any, ...], group: list[tuple[Any, ...]]) -> str:
    return f"vehicle {str(c[1])[:12]}"


def label_runs(runs: Iterable[Run]) -> list[Run]:
    """``runs`` with their plan and vehicle labels made unique per content (:class:`Run`)."""
    runs = list(runs)
    plans = _distinct({(*r.plan_content, r.vehicle_content): r.result.plan for r in runs}, _plan_difference)
    vehicles = _distinct({r.vehicle_content: r.result.vehicle for r in runs}, _vehicle_difference)
    return [replace(r, plan=plans[(*r.plan_content, r.vehicle_content)], vehicle=vehicles[r.vehicle_content])
            for r in runs]


def load_runs(records: Iterable[Any]) -> list[Run]:
    """Runs of the ``ok`` records, labelled per content (:func:`label_runs`), sorted by (plan, optimizer, seed).

    ``records`` holds :class:`benchmarks.store.StoredRecord` items or plain record dicts.
    """
    out = []
    for rec in records:
        record, result = (rec.record, rec.result) if hasattr(rec, "record") else (rec, None)
        if record.get("status") == "ok":
            out.append(Run.from_record(record, result))
    out = label_runs(out)
    out.sort(key=lambda r: (r.plan, r.optimizer, r.seed))
    return out


def plans_of(runs: Iterable[Run]) -> list[str]:
    """Plans present, the paper's two first."""
    names = {r.plan for r in runs}
    return [p for p in (STAGED, SIMULTANEOUS) if p in names] + sorted(names - {STAGED, SIMULTANEOUS})


def vehicles_of(runs: Iterable[Run]) -> list[str]:
    """Vehicles present, VITA-1 first, then by name."""
    names = {r.vehicle for r in runs}
    return [v for v in ("vita1",) if v in names] + sorted(names - {"vita1"})


def optimizers_of(runs: Iterable[Run]) -> list[str]:
    """Optimisers present, in the default grid's order, then by name."""
    order = list(DEFAULT_OPTIMIZERS)
    return sorted({r.optimizer for r in runs}, key=lambda o: (order.index(o) if o in order else len(order), o))


def has_specification(runs: Iterable[Run], plan: str | None = None) -> bool:
    """True if a stage of the runs (of ``plan``, when given) has a specification (the ``-spec`` plans)."""
    return any(st.specification for r in runs if plan is None or r.plan == plan for st in r.stages)


def stage_order(runs: Iterable[Run], plan: str) -> list[str]:
    """The stages of ``plan`` in the plan's order (as run)."""
    seen: dict[str, None] = {}
    for r in runs:
        if r.plan == plan:
            for st in r.stages:
                seen.setdefault(st.stage)
    return list(seen)


def stage_problems(runs: Iterable[Run]) -> dict[tuple[str, str], dict[str, list[StageRun]]]:
    """(plan, stage) -> optimizer -> the stage's runs (one per seed, seed order)."""
    out: dict[tuple[str, str], dict[str, list[StageRun]]] = defaultdict(lambda: defaultdict(list))
    for r in runs:
        for st in r.stages:
            out[(r.plan, st.stage)][r.optimizer].append(st)
    return out
