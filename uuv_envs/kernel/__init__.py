"""The compiled plant and episode kernel: the only copy of the physics in the package.

One concept per module, in Fossen's notation (the model is documented in docs/model.md):

* :mod:`~uuv_envs.kernel.layout` - the packed vectors and the two state vectors;
* :mod:`~uuv_envs.kernel.packing` - :class:`~uuv_envs.params.PlantConfig` and tasks to vectors;
* :mod:`~uuv_envs.kernel.kinematics` - R(q), the quaternion rate, the measured outputs;
* :mod:`~uuv_envs.kernel.kinetics` - rigid body, added mass, damping, restoring forces, current;
* :mod:`~uuv_envs.kernel.integration` - RK4 with the exact thruster lag;
* :mod:`~uuv_envs.kernel.control` - the six PIDs and thrust allocation;
* :mod:`~uuv_envs.kernel.guidance` - waypoint distances and dense checks;
* :mod:`~uuv_envs.kernel.noise` - the seeded measurement-noise generator;
* :mod:`~uuv_envs.kernel.episode` - the episode driver and the batch across cores.

The environments, the vector environment and the tuners reach it through
:mod:`uuv_envs.simulation`.
"""

from uuv_envs.kernel.episode import SOURCE_KEY, run_batch, run_batch_measured, run_episode, run_episode_measured
from uuv_envs.kernel.packing import crash_penalty, pack_plant, pack_task, runaway_bound_m

__all__ = [
    "run_episode",
    "run_batch",
    "run_episode_measured",
    "run_batch_measured",
    "pack_plant", "pack_task", "crash_penalty", "runaway_bound_m", "SOURCE_KEY"]
