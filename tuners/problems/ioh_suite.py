"""The instances as IOHprofiler problems (``ioh.wrap_problem``), for IOH's loggers and IOHanalyzer.

Each instance becomes a real-valued minimisation problem named by its id (``uuv.<id>`` with the
slashes as dots, so that IOH's file names stay in one folder: ``uuv.vita1.paper-staged.roll``), IOH
instance 1 (an instance here is one fixed function: the vehicle, plan, stage and variant are in
the name), of the instance's dimension, with its own box as ``problem.bounds`` (per gain). Where
the instance has a target (the log of its plan's threshold) it is IOH's optimum ``y``, with the
best known gains (or the box's centre) as its ``x``: ``state.final_target_found`` then says that a
run reached the paper's target, not that it found a minimiser. The specification's constraints
are IOH constraints with ``HIDDEN`` enforcement: IOH evaluates and reports their violation
(``max(value, 0)``), and the objective stays the log cost.

IOH keeps wrapped problems in a registry by name and gives each name the next free problem id;
this module registers every instance's name on import, in the order of
:data:`~tuners.problems.INSTANCES`, so that the ids are the same in every process that imports it
before wrapping anything else (1121 onwards with ioh 0.4.2: ``ioh_problem_ids``). Wrapping a name
again (each :func:`to_ioh`) keeps its id and replaces its function. :mod:`tuners.problems`
imports this module on first use of :func:`to_ioh`.
"""

from __future__ import annotations

import numpy as np

from tuners.problems.function import Function
from tuners.problems.instances import INSTANCES, Instance, get

try:
    import ioh
except ImportError as exc:  # pragma: no cover - the extra is installed by `make test`
    raise ImportError(
        "tuners.problems.to_ioh needs the 'ioh' package (IOHprofiler): pip install 'uuv-tune[harness]'."
    ) from exc

__all__ = ["to_ioh", "ioh_name", "ioh_problem_ids"]

#: The prefix of the IOH names of the instances.
PREFIX = "uuv."


def ioh_name(instance_id: str) -> str:
    """The IOH problem name of an instance: ``uuv.<id>``, the id's slashes as dots (an id holds no dot)."""
    return PREFIX + instance_id.replace("/", ".")


def _unbuilt(x: np.ndarray) -> float:
    raise RuntimeError("This IOH problem was registered by tuners.problems.ioh_suite; build it with to_ioh(instance_id).")


def _register_all() -> dict[str, int]:
    """Register every instance's IOH name, in the order of INSTANCES; returns name -> IOH problem id."""
    ids = {}
    for iid in INSTANCES:
        p = ioh.wrap_problem(_unbuilt, name=ioh_name(iid), problem_class=ioh.ProblemClass.REAL,
                             dimension=get(iid).dimension, instance=1)
        ids[iid] = int(p.meta_data.problem_id)
    return ids


def _optimum(inst: Instance) -> tuple[np.ndarray, float] | None:
    if inst.target is None:
        return None
    best = inst.best_known
    x = np.asarray(best.gains if best is not None else inst.bounds.mean(axis=1), dtype=float)
    return x, float(inst.target)


def to_ioh(instance_id: str, *, seed: int = 0, function: Function | None = None):
    """The instance ``instance_id`` as an ``ioh.iohcpp.problem.RealSingleObjective``.

    Parameters
    ----------
    instance_id : str
        One of :data:`tuners.problems.INSTANCES`.
    seed : int
        Seeds the noise of a robust instance (:meth:`~tuners.problems.Instance.function`).
    function : Function, optional
        The built function to wrap (``get(instance_id).function(seed)`` if None); keep it to read
        each evaluation's details (``function.evaluate(x)`` of the last point is cached).

    Returns
    -------
    ioh problem
        Call it on gains (shape (d,), in ``problem.bounds``); attach a logger with
        ``problem.attach_logger(ioh.logger.Analyzer(...))``.
    """
    inst = get(instance_id)
    if function is not None and not isinstance(function, Function):
        raise TypeError(
            f"The 'function' parameter of to_ioh must be a tuners.problems.Function or None. Got {function!r} instead."
        )
    if function is not None and function.instance.id != instance_id:
        raise ValueError(
            f"The 'function' parameter of to_ioh is the function of {function.instance.id!r}, not of {instance_id!r}."
        )
    fn = Function(inst, seed=seed) if function is None else function
    optimum = _optimum(inst)
    constraints = [
        ioh.RealConstraint(
            (lambda x, k=name: max(fn.evaluate(x).constraints[k], 0.0)),
            enforced=ioh.ConstraintEnforcement.HIDDEN,
            name=name,
        )
        for name in inst.constraint_names
    ]
    problem = ioh.wrap_problem(
        lambda x: fn(x),
        name=ioh_name(instance_id),
        problem_class=ioh.ProblemClass.REAL,
        dimension=inst.dimension,
        instance=1,
        optimization_type=ioh.OptimizationType.MIN,
        lb=0.0,
        ub=1.0,
        calculate_objective=None if optimum is None else (lambda _instance, _dim: optimum),
        constraints=constraints,
    )
    problem.bounds.lb = inst.bounds[:, 0].copy()
    problem.bounds.ub = inst.bounds[:, 1].copy()
    return problem


_IDS = _register_all()


def ioh_problem_ids() -> dict[str, int]:
    """Instance id -> IOH problem id in this process."""
    return dict(_IDS)
