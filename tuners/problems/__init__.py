"""The benchmark's tuning problems for the harnesses optimiser researchers use.

:data:`INSTANCES` and :func:`get` give every stage of the paper's plan families, on both shipped
vehicles, nominal and robust, with and without the specification, as a plain
:class:`Instance` (id, gain names, box, target, best known value); :meth:`Instance.function`
builds its objective (:class:`Function`). Adapters: :func:`to_ioh` (IOHprofiler,
:mod:`tuners.problems.ioh_suite`), :mod:`tuners.problems.nevergrad_functions` (Nevergrad's
``ExperimentFunction`` and benchmark), and the OptunaHub package ``optunahub/benchmarks/uuv_pid_tuning``
of the repository. docs/problems.md has the table and how each harness runs them.
"""

from __future__ import annotations

from tuners.problems.function import Evaluation, Function
from tuners.problems.instances import INSTANCES, VEHICLES, BestKnown, Instance, get, instance_ids, stage_instance

__all__ = [
    "INSTANCES",
    "VEHICLES",
    "Instance",
    "BestKnown",
    "Function",
    "Evaluation",
    "get",
    "instance_ids",
    "stage_instance",
    "to_ioh",
]


def __getattr__(name: str):
    # ioh is imported only when the IOHprofiler adapter is used
    if name == "to_ioh":
        from tuners.problems.ioh_suite import to_ioh

        return to_ioh
    raise AttributeError(f"module 'tuners.problems' has no attribute {name!r}")
