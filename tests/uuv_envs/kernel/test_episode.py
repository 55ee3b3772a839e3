"""Whole episodes of the compiled kernel (uuv_envs.kernel.episode): properties at rest and under aggressive gains.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.uuv_envs.kernel.helpers import NEUTRAL_VOLUME
from uuv_envs import MANUAL_GAINS, PlantConfig, StepTask, VehicleParams, simulate


@pytest.mark.parametrize("sound", [False, True], ids=["original", "sound"])
def test_neutral_vehicle_at_rest_stays_at_rest(sound):
    """Weight = buoyancy, no current, zero gains: nothing moves, whatever the reference does."""
    changes = dict(current_mps=(0.0, 0.0, 0.0), vehicle=VehicleParams(volume_m3=NEUTRAL_VOLUME))
    plant = PlantConfig.sound(**changes) if sound else PlantConfig(**changes)
    for dof in ("x", "yaw"):
        ep = simulate(np.zeros(18), StepTask(dof=dof), plant, record_trail=True)
        assert np.abs(ep.trail.measurement).max() < 1e-9
        assert np.abs(ep.trail.thrust_n).max() < 1e-9
        assert ep.thrust_effort_ns < 1e-9
        assert ep.cost == pytest.approx(19.0 * StepTask(dof=dof).step_size, rel=1e-12)  # the unanswered step


def test_neutral_vehicle_with_zero_reference_stays_at_rest_under_control():
    plant = PlantConfig(current_mps=(0.0, 0.0, 0.0), vehicle=VehicleParams(volume_m3=NEUTRAL_VOLUME))
    ep = simulate(MANUAL_GAINS, StepTask(dof="z", amplitude=0.0), plant, record_trail=True)
    assert np.abs(ep.trail.measurement).max() < 1e-9 and ep.cost < 1e-9


def test_attitude_stays_finite_in_a_long_aggressive_episode():
    g = np.full(18, 5.0)
    g[:9] = 1e4
    ep = simulate(g, StepTask(dof="roll", amplitude=170.0, duration_s=60.0), record_trail=True)
    assert np.all(np.isfinite(ep.trail.measurement))
    ang = ep.trail.measurement[:, 3:]
    assert np.abs(ang[:, [0, 2]]).max() <= 180.0 and np.abs(ang[:, 1]).max() <= 90.0


def test_the_cache_key_covers_every_kernel_module(tmp_path):
    """numba keys its cache by the entry function's own file; the kernel keys it by all of its modules.

    An edit to any module of the package (here a comment in kinetics.py) must change the key
    that the compiled entry points close over, so that the cache compiles afresh.
    """
    import shutil
    from pathlib import Path

    from uuv_envs.kernel import episode

    folder = Path(episode.__file__).parent
    assert episode.source_key(folder) == episode.SOURCE_KEY
    copy = tmp_path / "kernel"
    shutil.copytree(folder, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert episode.source_key(copy) == episode.SOURCE_KEY
    for name in ("kinetics.py", "control.py", "layout.py"):
        path = copy / name
        original = path.read_text()
        path.write_text(original + "\n# an edit\n")
        assert episode.source_key(copy) != episode.SOURCE_KEY, name
        path.write_text(original)
    # the key is part of each entry point's closure, which numba's cache index includes
    for fn in (episode.run_episode, episode.run_batch):
        cells = [c.cell_contents for c in fn.py_func.__closure__]
        assert episode.SOURCE_KEY in cells


def test_each_compiled_variant_has_cache_files_of_its_own():
    """numba names a cache index after the function's qualified name; two functions sharing one index can
    swap machine code when two cold processes compile them at once (the measured kernel then runs the
    plain one). Each entry point must therefore have its own name, carrying the source hash."""
    from uuv_envs import kernel as K

    entries = (K.run_episode, K.run_episode_measured, K.run_batch, K.run_batch_measured)
    names = [e.py_func.__qualname__ for e in entries]
    assert len(set(names)) == len(entries), names
    assert all(f"{K.SOURCE_KEY:015x}" in n for n in names), names
    assert [("measured" in n) for n in names] == [False, True, False, True]


def test_the_bridges_plant_step_is_cached_under_the_kernels_source_hash():
    """The JSON bridge's :func:`~uuv_envs.kernel.stepper.advance` is an entry point like the episode kernels: cached
    on disk (else every process that runs a bridge compiles it), keyed by the source of the whole kernel package
    (a closure constant) and with cache files of its own."""
    from numba.core.caching import NullCache

    from uuv_envs import kernel as K
    from uuv_envs.kernel.stepper import advance

    assert not isinstance(advance._cache, NullCache)  # njit(cache=True)
    assert K.SOURCE_KEY in [c.cell_contents for c in advance.py_func.__closure__]
    assert f"{K.SOURCE_KEY:015x}" in advance.py_func.__qualname__
