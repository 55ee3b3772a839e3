"""Measured Lipschitz constants of the envelope metrics on the shipped vehicles' step stages.

``safe-bo``'s Lipschitz rule (:mod:`tuners.backends.safe_bo`) certifies a candidate ``x`` from an
observed safe point ``p`` when ``t(p) + L |x - p|_inf <= bound``, with ``t`` the metric as its model
sees it (``log(1 + overshoot)``, ...). One constant for every box is either unsafe where the box is
steep or frozen where it is flat: on the VITA-1's attitude boxes the slope of ``log(1 +
overshoot)`` reaches a few hundred per box width, on its position boxes about ten, and the
error-growth metric's a tenth. ``tuners/data/lipschitz.json`` holds, per shipped vehicle, step
loop and envelope metric, the largest slope measured over a Sobol sample of the vehicle's search
box and the constant ``margin x max_slope`` (made by ``python -m benchmarks.studies.lipschitz_table``;
docs/decisions/safe-bo.md).

:func:`stage_constants` gives a stage's constants in its own unit cube, or nothing when the table
does not describe the stage: the vehicle must be a shipped one *with the shipped contents*
(a file that reuses the name with other numbers gets nothing), the env a nominal step (no
scenario set, the vehicle's own plant), the tuned gains that step loop's three, on a linear box.
A box of other widths than the vehicle's scales the constant by the largest ratio of widths
(``|t(x) - t(p)| <= L max_i |dg_i| / W_i <= L max_i (w_i / W_i) |du|_inf``).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from uuv_envs.gains import gain_labels
from uuv_envs.vehicles import VEHICLE_NAMES, get_vehicle

__all__ = ["TABLE_PATH", "load_table", "stage_constants"]

#: The shipped table (package data).
TABLE_PATH = Path(__file__).resolve().parent.parent / "data" / "lipschitz.json"


@functools.cache
def load_table() -> Mapping[str, Any]:
    """The shipped table's ``vehicles`` entry: vehicle -> loop -> {box, metrics: metric -> {constant, ...}}."""
    if not TABLE_PATH.is_file():
        return {}
    return json.loads(TABLE_PATH.read_text(encoding="utf-8")).get("vehicles", {})


def stage_constants(context: object) -> dict[str, float]:
    """The measured constant of each envelope metric of the stage of ``context``, in its unit cube.

    Parameters
    ----------
    context : OptimizerContext
        Uses ``space`` and ``env`` (a :class:`~uuv_envs.envs.GainTuningEnv`: its vehicle, plant,
        step dof and cost function); a context without them gets nothing.

    Returns
    -------
    dict
        metric -> constant (transformed units per unit-cube width); empty when the table does not
        describe the stage (module docstring).
    """
    env = getattr(context, "env", None)
    space = getattr(context, "space", None)
    vehicle = getattr(env, "vehicle", None)
    dof = getattr(env, "dof", None)
    if env is None or space is None or vehicle is None or dof is None:
        return {}
    name = getattr(vehicle, "name", None)
    if name not in VEHICLE_NAMES or vehicle != get_vehicle(name) or env.plant != vehicle.plant():
        return {}
    if getattr(env.cost_function, "evaluator", None) is not None:
        return {}
    if tuple(space.names) != tuple(gain_labels((dof,))):
        return {}
    if space.scale is not None and any(s != "linear" for s in space.scale):
        return {}
    entry = load_table().get(name, {}).get(dof)
    if not entry:
        return {}
    box = np.asarray(entry["box"], dtype=float)
    ratio = float(np.max((np.asarray(space.high) - np.asarray(space.low)) / (box[:, 1] - box[:, 0])))
    return {metric: float(rec["constant"]) * ratio for metric, rec in entry["metrics"].items()}
