"""Tuning plans: the plan model, its TOML form and the built-in plans, under one name.

:class:`Stage`, :class:`Plan` and :func:`check_plan` are :mod:`tuners.plan_model`;
:func:`plan_from_dict` and :func:`load_plan` (the TOML schema of the README) are
:mod:`tuners.plan_toml`; :data:`PLANS`, :func:`get_plan` and :func:`plan_names` (the paper's,
the robust, the local and the proposed plans) are :mod:`tuners.catalogue`.
"""

from __future__ import annotations

from tuners.catalogue import PLANS, PROPOSED, STAGED_LOCAL, STAGED_LOCAL_BOX, get_plan, plan_names
from tuners.local_box import LocalBox
from tuners.plan_model import Plan, Stage, check_plan
from tuners.plan_toml import is_plan_path, load_plan, plan_from_dict

__all__ = [
    "Stage",
    "Plan",
    "PLANS",
    "LocalBox",
    "STAGED_LOCAL",
    "STAGED_LOCAL_BOX",
    "PROPOSED",
    "get_plan",
    "is_plan_path",
    "load_plan",
    "plan_from_dict",
    "plan_names",
    "check_plan",
]
