"""Optimiser-agnostic staged tuning of the six PID loops: plans, one loop, many backends.

>>> import tuners
>>> result = tuners.run_plan("paper-staged", "gp-bo", seed=0)
>>> result.closing_of("tuned").completion_time_s
"""

from tuners.catalogue import PLANS, get_plan, plan_names
from tuners.closing import closing_evaluation
from tuners.loop import StageContext, run_stage, stage_seed
from tuners.optimizer import (
    Optimizer,
    check_options,
    make_optimizer,
    optimizer_names,
    register_family,
    register_optimizer,
)
from tuners.plan_model import Plan, Stage
from tuners.plan_toml import load_plan
from tuners.propose import propose_plan
from tuners.results import ClosingEvaluation, Evaluation, PlanResult, StageResult
from tuners.runner import run_plan
from tuners.space import SearchSpace

__all__ = [
    "Optimizer",
    "register_optimizer",
    "register_family",
    "make_optimizer",
    "check_options",
    "optimizer_names",
    "Stage",
    "Plan",
    "PLANS",
    "get_plan",
    "load_plan",
    "plan_names",
    "propose_plan",
    "SearchSpace",
    "StageContext",
    "run_stage",
    "stage_seed",
    "run_plan",
    "closing_evaluation",
    "Evaluation",
    "StageResult",
    "ClosingEvaluation",
    "PlanResult",
]
