"""Robust tuning: the paper's plans on training scenario sets, and the closing flight over a held-out set.

* :func:`paper_staged_robust` - the six stages of ``paper-staged``, each on a training scenario
  set with a CVaR cost (``env_kwargs`` carry the serialisable ``{"name", "n", "seed"}`` form,
  so a plan, its TOML and its checkpoint fingerprint hold the whole definition);
* :func:`square_robust` - the square stage of ``paper-simultaneous`` the same way;
* :func:`closing_over_scenarios` - final gains flown on the square over a held-out set:
  the completion rate, the distribution of completion times and the worst case
  (:class:`tuners.results.ScenarioClosing`); :func:`check_closing_scenarios` validates the
  held-out set of ``run_plan(..., closing_scenarios=...)`` and ``uuv-tune --closing-scenarios``;
* :func:`run_robust_plan` - :func:`tuners.runner.run_plan` of a robust plan.

The training sets are sampled with ``seed`` 0 and the held-out ones with another seed (the
benchmark uses 1000), so that the held-out scenarios are not the ones tuned on.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from tuners.paper import SIMULTANEOUS, STAGED
from tuners.plans import PLANS, Plan, Stage
from tuners.results import ScenarioClosing
from uuv_envs.gains import GAIN_LABELS
from uuv_envs.scenarios import SET_NAMES, ScenarioEvaluator, as_scenario_set, parse_aggregate
from uuv_envs.tasks import SquareTask
from uuv_envs.validation import as_gain_array, check_choice, check_int, check_real

__all__ = [
    "ROBUST_STAGED",
    "ROBUST_SQUARE",
    "paper_staged_robust",
    "square_robust",
    "ScenarioClosing",
    "HELDOUT_N",
    "HELDOUT_SEED",
    "check_closing_scenarios",
    "closing_over_scenarios",
    "run_robust_plan",
]

ROBUST_STAGED = "paper-staged-robust"
ROBUST_SQUARE = "paper-simultaneous-robust"
#: Default size and sampling seed of a held-out set (the training sets use seed 0).
HELDOUT_N = 200
HELDOUT_SEED = 1000


def _scenario_kwargs(scenarios: str, n: int, seed: int, aggregate: str, owner: str) -> dict[str, Any]:
    check_choice(scenarios, "scenarios", owner, SET_NAMES)
    n = check_int(n, "n", owner, low=1)
    seed = check_int(seed, "seed", owner, low=0)
    agg = parse_aggregate(aggregate, owner).label
    return {"scenarios": {"name": scenarios, "n": n, "seed": seed}, "aggregate": agg}


def _robust(plan: Plan, name: str, kwargs: dict[str, Any], thresholds: bool) -> Plan:
    stages = tuple(
        replace(
            st,
            env_kwargs={**dict(st.env_kwargs), **kwargs},
            cost_threshold=st.cost_threshold if thresholds else None,
        )
        for st in plan.stages
    )
    return Plan(name=name, stages=stages)


def paper_staged_robust(
    scenarios: str = "all", n: int = 16, seed: int = 0, aggregate: str = "cvar:0.9", *, thresholds: bool = True
) -> Plan:
    """``paper-staged`` with every stage on ``n`` training scenarios of the named set, costed by ``aggregate``.

    Parameters
    ----------
    scenarios : str
        A set name (:data:`uuv_envs.scenarios.SET_NAMES`).
    n : int
        Training scenarios per stage (every evaluation flies all of them in one batched call).
    seed : int
        Sampling seed of the training set.
    aggregate : str
        ``"mean"``, ``"worst"`` or ``"cvar:<level>"`` (default the mean of the worst 10 %).
    thresholds : bool
        Keep the paper's stop thresholds (SPEC 4.4), now on the aggregate cost (harder to reach
        than the nominal cost); False runs every stage to its budget.
    """
    kw = _scenario_kwargs(scenarios, n, seed, aggregate, "paper_staged_robust")
    return _robust(PLANS[STAGED], ROBUST_STAGED, kw, thresholds)


def square_robust(
    scenarios: str = "all", n: int = 16, seed: int = 0, aggregate: str = "cvar:0.9", *, thresholds: bool = True
) -> Plan:
    """``paper-simultaneous`` (all 18 gains on the square) on a training scenario set (see :func:`paper_staged_robust`)."""
    kw = _scenario_kwargs(scenarios, n, seed, aggregate, "square_robust")
    return _robust(PLANS[SIMULTANEOUS], ROBUST_SQUARE, kw, thresholds)


def check_closing_scenarios(
    scenarios: object, n: object = None, seed: object = None, owner: str = "run_plan"
) -> dict[str, Any] | None:
    """The held-out set ``{"name", "n", "seed"}`` of a closing over scenarios, or None for none.

    Parameters
    ----------
    scenarios : str or None
        A set name (:data:`uuv_envs.scenarios.SET_NAMES`); None asks for no scenario closing,
        and then ``n`` and ``seed`` must be None too.
    n : int, optional
        Held-out scenarios (default :data:`HELDOUT_N`), >= 1.
    seed : int, optional
        Their sampling seed (default :data:`HELDOUT_SEED`), >= 0.

    Raises
    ------
    TypeError
        For a set name that is not a str, or ``n`` / ``seed`` that are not ints.
    ValueError
        For an unknown set name (with a "did you mean"), ``n < 1``, a negative seed, or ``n`` /
        ``seed`` given without ``scenarios``.
    """
    if scenarios is None:
        given = [k for k, v in (("closing_n", n), ("closing_seed", seed)) if v is not None]
        if given:
            raise ValueError(
                f"The {' and '.join(repr(g) for g in given)} parameter{'s' if len(given) > 1 else ''} of {owner} "
                f"need{'' if len(given) > 1 else 's'} 'closing_scenarios' (the held-out set to fly, one of "
                f"{', '.join(map(repr, SET_NAMES))}). Got closing_scenarios=None."
            )
        return None
    if not isinstance(scenarios, str):
        raise TypeError(f"The 'closing_scenarios' parameter of {owner} must be a set name (str) or None. "
                        f"Got {scenarios!r} instead.")
    check_choice(scenarios, "closing_scenarios", owner, SET_NAMES)
    n = check_int(HELDOUT_N if n is None else n, "closing_n", owner, low=1)
    seed = check_int(HELDOUT_SEED if seed is None else seed, "closing_seed", owner, low=0)
    return {"name": scenarios, "n": n, "seed": seed}


def closing_over_scenarios(
    gains: object,
    scenarios: object = "all",
    n: int = HELDOUT_N,
    seed: int = HELDOUT_SEED,
    *,
    cap_s: float = 300.0,
    label: str = "tuned",
    noise_seed: int = 0,
) -> ScenarioClosing:
    """Fly ``gains`` (18) on the square (cap ``cap_s``) over ``n`` held-out scenarios in one batched call.

    ``scenarios`` is a set name (sampled with ``n`` and ``seed``) or anything
    :func:`uuv_envs.scenarios.as_scenario_set` takes (then ``n`` and ``seed`` are unused).
    """
    owner = "closing_over_scenarios"
    g = as_gain_array(gains, GAIN_LABELS, owner, name="gains")
    cap_s = check_real(cap_s, "cap_s", owner, low=0.0, low_open=True)
    if isinstance(scenarios, str) and scenarios in SET_NAMES:
        scenarios = {"name": scenarios, "n": n, "seed": seed}
    sset = as_scenario_set(scenarios, owner)
    ev = ScenarioEvaluator(SquareTask(max_duration_s=cap_s), sset, owner=owner)
    res = ev.run(g[None, :], ev.draw_seeds(np.random.default_rng(check_int(noise_seed, "noise_seed", owner, low=0))))
    t = res.completion_time_s[0]
    # sample quantiles (the inverted empirical CDF: always one of the times, inf included)
    qs = {f"q{round(q * 100)}": float(np.quantile(t, q, method="inverted_cdf")) for q in (0.1, 0.25, 0.5, 0.75, 0.9)}
    worst = int(np.argmax(res.log_cost[0]))
    return ScenarioClosing(
        label=label,
        gains=tuple(float(v) for v in g),
        scenarios=sset.name,
        cap_s=cap_s,
        completion_rate=float(np.mean(res.completed[0])),
        completion_times_s=tuple(float(v) for v in t),
        median_completion_s=qs["q50"],
        worst_completion_s=float(np.max(t)),
        quantiles_s=qs,
        n_crashed=int(np.sum(res.crashed[0])),
        worst_scenario=res.names[worst],
        worst_log_cost=float(res.log_cost[0, worst]),
    )


def run_robust_plan(plan: Plan | str, optimizer: str = "tpe", **kwargs: Any):
    """:func:`tuners.runner.run_plan` of a robust plan (a Plan or a plan name).

    Stages are evaluated through their environments (:meth:`tuners.loop.StageContext.evaluate`),
    so the scenarios, aggregate and objective in a stage's ``env_kwargs`` are what it is tuned
    on; ``"paper-staged-robust"`` and ``"paper-simultaneous-robust"`` are built-in plans.
    """
    from tuners.runner import run_plan

    return run_plan(plan, optimizer, **kwargs)


def stage_with(stage: Stage, **env_kwargs: Any) -> Stage:
    """A copy of ``stage`` with extra ``env_kwargs`` (e.g. ``objective=``, ``scenarios=``)."""
    return replace(stage, env_kwargs={**dict(stage.env_kwargs), **env_kwargs})
