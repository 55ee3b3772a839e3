"""Named experiments for ``python -m nevergrad.benchmark <name> --imports <this file>``.

Importing this file registers, in ``nevergrad.benchmark.registry``:

* ``uuv_pid_pair``: OnePlusOne and TwoPointsDE on ``vita1/paper-staged/roll`` and
  ``vita1/paper-staged/x`` at each stage's plan budget (200 and 100 evaluations);
* ``uuv_pid_steps``: OnePlusOne, TwoPointsDE, CMA and RandomSearch on every nominal 3-D instance
  without a specification, at the plan budgets;
* ``uuv_pid_squares``: the same optimisers on the nominal 18-D squares, 1000 evaluations.

``nevergrad.benchmark`` imports the dependencies of all of its own experiments (opencv,
torchvision, pyproj, gym) at start; docs/problems.md section 4 says how to install them. Any other
set is a few lines with :func:`tuners.problems.nevergrad_functions.experiments`.
"""

from __future__ import annotations

from nevergrad.benchmark import registry

from tuners.problems.instances import get, instance_ids
from tuners.problems.nevergrad_functions import experiments

__all__ = ["uuv_pid_pair", "uuv_pid_steps", "uuv_pid_squares"]

_OPTIMIZERS = ("OnePlusOne", "TwoPointsDE", "CMA", "RandomSearch")


def _nominal(step: bool) -> list[str]:
    return [
        i for i in instance_ids()
        if not get(i).robust and not get(i).constraints and (get(i).dimension == 3) == step
    ]


@registry.register
def uuv_pid_pair(seed=None):
    """Two optimisers on two instances: the roll and the x stage of the paper's staged plan."""
    yield from experiments(["vita1/paper-staged/roll", "vita1/paper-staged/x"], ["OnePlusOne", "TwoPointsDE"], seed=seed)


@registry.register
def uuv_pid_steps(seed=None):
    """Four optimisers on every nominal 3-D instance without a specification."""
    yield from experiments(_nominal(step=True), _OPTIMIZERS, seed=seed)


@registry.register
def uuv_pid_squares(seed=None):
    """Four optimisers on the nominal 18-D squares without a specification."""
    yield from experiments(_nominal(step=False), _OPTIMIZERS, seed=seed)
