"""Whether a backend name leads to a factory of an :class:`~tuners.optimizer.Optimizer`, checked before a run.

A ``'module:attribute'`` name imports whatever the user names: ``os:system`` or ``builtins:print``
are callables too, and would only fail (or, worse, do something) when the loop calls them with
``context=`` and ``seed=``. The command-line tools call :func:`check_factory` first, so such a
name is a usage error (exit 2) before any stage runs, not a traceback or a failed benchmark run.
"""

from __future__ import annotations

import inspect

from tuners.optimizer import OPTIMIZER_METHODS, Factory, load_factory

__all__ = ["check_factory"]


def check_factory(name: str) -> Factory:
    """Load the factory of backend ``name`` and check that it can build an optimiser; returns it.

    A factory must accept the call ``factory(context=..., seed=...)`` (further options as
    keywords with defaults), and a class must have the methods of the contract
    (:data:`tuners.optimizer.OPTIMIZER_METHODS`).
    Nothing is called: a plain function's return value cannot be checked before a run.

    Raises
    ------
    ValueError
        For an unknown name, an attribute that is not callable, or a callable that is not a
        factory (naming ``name`` and the expected call).
    ImportError
        If the backend's module (or its library) is not installed.
    """
    factory = load_factory(name)
    expected = (
        "a factory is called as factory(*, context, seed, **options) and returns an object with the methods "
        + ", ".join(OPTIMIZER_METHODS)
        + " (see tuners.Optimizer)"
    )
    try:
        signature = inspect.signature(factory)
    except (TypeError, ValueError):  # a builtin without a signature: not a factory of ours
        raise ValueError(f"The optimizer {name!r} is not a factory of an Optimizer: {expected}.") from None
    try:
        signature.bind(context=None, seed=0)
    except TypeError as exc:
        raise ValueError(
            f"The optimizer {name!r} is not a factory of an Optimizer: it cannot be called with the keywords "
            f"context and seed ({exc}); {expected}."
        ) from None
    if inspect.isclass(factory):
        missing = [m for m in OPTIMIZER_METHODS if not callable(getattr(factory, m, None))]
        if missing:
            raise ValueError(
                f"The optimizer {name!r} is not a factory of an Optimizer: the class {factory.__name__} has no "
                f"{', '.join(missing)} method; {expected}."
            )
    return factory
