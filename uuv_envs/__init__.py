"""Gymnasium environments and a compiled, faithful 6-DOF VITA-1 simulator for PID auto-tuning."""

from uuv_envs import validation
from uuv_envs.episode import Episode, EpisodeBatch, StepMetrics, Trail
from uuv_envs.gains import DOFS, GAIN_LABELS, MANUAL_GAINS, SEARCH_BOX, search_box
from uuv_envs.params import PlantConfig, ThrusterParams, VehicleParams
from uuv_envs.simulation import simulate, simulate_batch
from uuv_envs.tasks import PAPER_WAYPOINTS, SquareTask, StepTask

__all__ = [
    "DOFS",
    "GAIN_LABELS",
    "MANUAL_GAINS",
    "SEARCH_BOX",
    "PAPER_WAYPOINTS",
    "search_box",
    "PlantConfig",
    "ThrusterParams",
    "VehicleParams",
    "StepTask",
    "SquareTask",
    "Episode",
    "EpisodeBatch",
    "StepMetrics",
    "Trail",
    "simulate",
    "simulate_batch",
    "ENV_IDS",
    "plotting",
    "analysis",
    "linearize",
    "validation",
]

def _project_version() -> str:
    # the installed distribution's version: one number for the three packages (pyproject.toml)
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("uuv-tune")
    except PackageNotFoundError:  # pragma: no cover - a source tree on sys.path without an install
        return "0+unknown"


__version__ = _project_version()


def __getattr__(name: str):
    # ``uuv_envs.plotting`` and ``uuv_envs.analysis`` without an explicit import, but matplotlib
    # and python-control only when they are used
    import importlib

    if name in ("plotting", "analysis"):
        return importlib.import_module(f"uuv_envs.{name}")
    if name == "linearize":
        return importlib.import_module("uuv_envs.analysis").linearize
    raise AttributeError(f"module 'uuv_envs' has no attribute {name!r}")

from uuv_envs.envs import ENV_IDS, register_envs  # noqa: E402

register_envs()
