"""Scenarios: perturbed plants, named and sampled sets of them, and robust aggregates of their costs.

* :class:`Scenario` - one perturbation (current, mass, buoyancy, hydrodynamics, thrusters,
  sensors), :meth:`Scenario.apply` gives the perturbed :class:`~uuv_envs.params.PlantConfig`;
* :class:`ScenarioSet` - named sets sampled from a seed (``nominal``, ``currents``,
  ``uncertain-10``, ``thruster-faults``, ``all``) or read from TOML;
* :func:`evaluate_scenarios` / :class:`ScenarioEvaluator` - gain sets over a set in one
  batched kernel call;
* :func:`parse_aggregate` - ``"mean"``, ``"worst"``, ``"cvar:<level>"``.
"""

from uuv_envs.scenarios.aggregate import AGGREGATES, Aggregate, parse_aggregate
from uuv_envs.scenarios.evaluate import ScenarioEvaluator, ScenarioResult, evaluate_scenarios
from uuv_envs.scenarios.scenario import SCENARIO_FIELDS, Scenario
from uuv_envs.scenarios.sets import SET_NAMES, ScenarioSet, as_scenario_set

__all__ = [
    "Scenario",
    "SCENARIO_FIELDS",
    "ScenarioSet",
    "SET_NAMES",
    "as_scenario_set",
    "Aggregate",
    "AGGREGATES",
    "parse_aggregate",
    "ScenarioEvaluator",
    "ScenarioResult",
    "evaluate_scenarios",
]
