"""Linear analysis of the plant: linearisation, the shared LTI helpers, loop coupling, the sampled loop, PID design.

* :mod:`~uuv_envs.analysis.linearize`: the linear model around an operating point, from the compiled kernel;
* :mod:`~uuv_envs.analysis.lti`: the LTI helpers every analysis uses (the kernel's PID as a frequency
  response and as matrices, the zero-order hold, the Pade delay, gain crossings and margins);
* :mod:`~uuv_envs.analysis.coupling`: the RGA at crossover and the empirical interaction matrix;
* :mod:`~uuv_envs.analysis.sampled`: the linear model closed by the kernel's sampled controller;
* :mod:`~uuv_envs.analysis.design`: the loop-shaping PID design (the ``model-based`` gains).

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
)
from uuv_envs.analysis.design import DesignOptions, LoopDesign, design_gains, design_loop
from uuv_envs.analysis.linearize import INPUTS, OUTPUTS, Linearization, OperatingPoint, Trim, linearization, linearize
from uuv_envs.analysis.lti import siso_crossings, siso_margins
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
    "siso_crossings",
    "crossover_frequencies",
    "rga",
    "rga_at_crossover",
    "interaction_matrix",
    "Analysis",
    "analyze",
    "sampled_step_response",
    "saturation_free_amplitude",
    "DesignOptions",
    "LoopDesign",
    "design_loop",
    "design_gains",
]
