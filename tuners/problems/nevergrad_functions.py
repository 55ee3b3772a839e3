"""The instances as Nevergrad ``ExperimentFunction`` objects, and the experiments of ``python -m nevergrad.benchmark``.

:class:`UUVFunction` is an instance as Nevergrad's benchmark wants a function: its
parametrization is a bounded ``ng.p.Array`` of the instance's gains (physical units, Nevergrad's
default bounding), its descriptors name the instance id, and ``copy()`` rebuilds it from them.
The loss is the instance's objective (the log cost); a specification's constraints are not part
of the loss (a loop of one's own can tell them with ``optimizer.tell(x, loss,
constraint_violation=...)`` from :meth:`tuners.problems.Function.evaluate`).

:func:`experiments` yields Nevergrad ``Experiment`` objects for any instances, optimisers and
budget; ``tuners/problems/nevergrad_experiments.py`` registers a few named ones, for
``python -m nevergrad.benchmark <name> --imports tuners/problems/nevergrad_experiments.py``
(docs/problems.md section 4). This module imports :mod:`nevergrad.functions` only, which needs
none of ``nevergrad.benchmark``'s own dependencies (opencv, torchvision, pyproj, gym).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

from tuners.problems.function import Function
from tuners.problems.instances import get
from uuv_envs.validation import check_int

try:
    import nevergrad as ng
    from nevergrad.functions import ExperimentFunction
except ImportError as exc:  # pragma: no cover - the dfo extra is installed by `make test`
    raise ImportError("tuners.problems.nevergrad_functions needs nevergrad: pip install 'uuv-tune[dfo]'.") from exc

__all__ = ["UUVFunction", "experiments"]


class UUVFunction(ExperimentFunction):
    """An instance of :data:`tuners.problems.INSTANCES` as a Nevergrad benchmark function.

    Parameters
    ----------
    instance_id : str
        The instance (``"vita1/paper-staged/roll"``, ...).
    noise_seed : int
        Seeds the noise of a robust instance (not ``seed``: Nevergrad's benchmark records its own
        experiment seed under that name beside the function's descriptors).

    Examples
    --------
    >>> import nevergrad as ng
    >>> f = UUVFunction("vita1/paper-staged/roll")
    >>> opt = ng.optimizers.OnePlusOne(parametrization=f.parametrization, budget=5)
    >>> rec = opt.minimize(f)
    >>> f.evaluation_function(rec) > 0
    True
    """

    def __init__(self, instance_id: str, noise_seed: int = 0) -> None:
        inst = get(instance_id)
        self._fn = Function(inst, seed=check_int(noise_seed, "noise_seed", "UUVFunction", low=0))
        box = inst.bounds
        param = ng.p.Array(shape=(inst.dimension,), lower=box[:, 0], upper=box[:, 1]).set_name("gains")
        super().__init__(self._loss, param)
        self.add_descriptors(noisy=inst.noisy)

    def _loss(self, x: np.ndarray) -> float:
        # Nevergrad's bounded Array keeps every candidate in the box (checked: 6,300 asks of
        # seven optimisers); one outside would be refused by name, not clipped
        return self._fn(x)

    @property
    def instance_function(self) -> Function:
        """The :class:`~tuners.problems.Function` this loss calls (evaluation details, the counter)."""
        return self._fn


def experiments(
    instances: Sequence[str], optimizers: Sequence[str], budget: int | None = None, seed: int | None = None
) -> Iterator[object]:
    """Nevergrad ``Experiment`` objects: every instance with every optimiser, one worker.

    Parameters
    ----------
    instances : sequence of str
        Instance ids.
    optimizers : sequence of str
        Names in ``nevergrad.optimizers.registry`` (``"OnePlusOne"``, ``"TwoPointsDE"``, ...).
    budget : int, optional
        Evaluations per run; None is each instance's plan budget.
    seed : int, optional
        Nevergrad's experiment seed (``python -m nevergrad.benchmark --seed``).
    """
    from nevergrad.benchmark.xpbase import Experiment  # needs nevergrad.benchmark's dependencies

    unknown = [o for o in optimizers if o not in ng.optimizers.registry]
    if unknown:
        raise ValueError(
            f"The 'optimizers' parameter of experiments must name optimizers of nevergrad.optimizers.registry. "
            f"Got {unknown[0]!r} instead."
        )
    if budget is not None:
        check_int(budget, "budget", "experiments", low=1)
    for iid in instances:
        func = UUVFunction(iid)
        n = get(iid).budget if budget is None else budget
        for opt in optimizers:
            yield Experiment(func, opt, budget=n, num_workers=1, seed=seed)
