"""The optimiser contract, and the registry of backends by name.

Every backend is a small adapter with the same ask/tell interface over the unit cube. One
shared loop (:mod:`tuners.loop`) owns the budget, the cost-threshold stop, the timing and the
record of every evaluation; backends only propose points and learn from results.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np

from uuv_envs.validation import did_you_mean

__all__ = [
    "Optimizer",
    "OptimizerContext",
    "register_optimizer",
    "make_optimizer",
    "load_factory",
    "check_options",
    "optimizer_names",
]


class OptimizerContext(Protocol):  # pragma: no cover - typing only
    """What a backend may know about the stage it solves (see :class:`tuners.loop.StageContext`)."""

    dim: int
    budget: int
    observation: np.ndarray
    log_reward: bool


@runtime_checkable
class Optimizer(Protocol):
    """Ask/tell over the unit cube, minimising cost.

    ``ask(n)`` returns an array of shape (k, d) with ``1 <= k <= n`` points in ``[0, 1]^d``
    (backends that work one point at a time return ``k = 1``; batch-capable backends return
    up to ``n``). ``tell(x, cost, log_cost)`` reports the results of points previously asked,
    in the same order: ``cost`` (finite or, for the square task, possibly a huge float) and
    ``log_cost`` (its natural log, always finite). ``close()`` releases resources.
    """

    def ask(self, n: int) -> np.ndarray: ...

    def tell(self, x: np.ndarray, cost: np.ndarray, log_cost: np.ndarray) -> None: ...

    def close(self) -> None: ...


Factory = Callable[..., Optimizer]

# name -> "module:attribute" of a factory ``f(*, context, seed, **options) -> Optimizer``
_REGISTRY: dict[str, str | Factory] = {
    "gp-bo": "tuners.backends.gp_bo:GPBO",
    "tpe": "tuners.backends.optuna_tpe:TPE",
    "cmaes": "tuners.backends.cma_es:CMAES",
    "random": "tuners.backends.random_search:RandomSearch",
    "rl": "tuners.backends.rl:RL",
}


def optimizer_names() -> tuple[str, ...]:
    """Names of the registered backends."""
    return tuple(_REGISTRY)


def register_optimizer(name: str, factory: str | Factory, *, overwrite: bool = False) -> None:
    """Register a user backend under ``name``.

    ``factory`` is a callable ``factory(*, context, seed, **options) -> Optimizer`` or its
    ``"module:attribute"`` path.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"The 'name' parameter of register_optimizer must be a non-empty str. Got {name!r} instead.")
    if name in _REGISTRY and not overwrite:
        raise ValueError(f"An optimizer named {name!r} is already registered; pass overwrite=True to replace it.")
    _REGISTRY[name] = factory


def check_optimizer_name(name: object) -> str:
    """Raise a ValueError with a "did you mean" for an unknown backend name."""
    if name not in _REGISTRY:
        options = ", ".join(repr(n) for n in _REGISTRY)
        raise ValueError(
            f"The 'optimizer' parameter must be one of {options}. Got {name!r} instead." + did_you_mean(str(name), _REGISTRY)
        )
    return str(name)


def load_factory(name: str) -> Factory:
    """The factory of backend ``name``, importing its module (and so its libraries) now."""
    factory = _REGISTRY[check_optimizer_name(name)]
    if isinstance(factory, str):
        module, attr = factory.split(":")
        factory = getattr(importlib.import_module(module), attr)
    return factory


def make_optimizer(name: str, *, context: OptimizerContext, seed: int, **options: Any) -> Optimizer:
    """Instantiate the backend ``name`` for a stage."""
    return load_factory(name)(context=context, seed=seed, **options)


def check_options(name: str, options: dict[str, Any]) -> None:
    """Build (and close) backend ``name`` with ``options`` on a tiny stage; raises on bad options.

    Lets command-line tools reject a misspelt or out-of-range option before any run starts.
    """
    from tuners.loop import StageContext
    from tuners.plans import Stage

    ctx = StageContext.build(Stage(name="probe", env_id="UUVStep-yaw", max_evaluations=2))
    make_optimizer(name, context=ctx, seed=0, **options).close()
