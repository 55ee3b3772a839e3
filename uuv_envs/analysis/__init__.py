"""Linear analysis of the plant: linearisation, loop coupling (issue 8).

Needs python-control (the ``analysis`` extra): ``pip install uuv-tune[analysis]``.
"""

from uuv_envs.analysis.coupling import (
    Analysis,
    analyze,
    closed_loop,
    crossover_frequencies,
    interaction_matrix,
    pid_controller,
    rga,
    rga_at_crossover,
    siso_margins,
)
from uuv_envs.analysis.linearize import INPUTS, OUTPUTS, Linearization, OperatingPoint, Trim, linearization, linearize
from uuv_envs.analysis.sampled import sampled_step_response, saturation_free_amplitude

__all__ = [
    "INPUTS",
    "OUTPUTS",
    "OperatingPoint",
    "Trim",
    "Linearization",
    "linearization",
    "linearize",
    "pid_controller",
    "closed_loop",
    "siso_margins",
    "crossover_frequencies",
    "rga",
    "rga_at_crossover",
    "interaction_matrix",
    "Analysis",
    "analyze",
    "sampled_step_response",
    "saturation_free_amplitude",
]
