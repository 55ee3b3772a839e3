"""tuners.backends.model_based: the design as a one-point optimiser (its unit-cube point, the box
warning, one ask then none, costs and observed points ignored) and end to end in a stage."""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import pytest

control = pytest.importorskip("control")

import tuners  # noqa: E402
import tuners.backends.model_based as mb  # noqa: E402
from tuners.backends.model_based import ModelBased  # noqa: E402
from tuners.optimizer import OPTIMIZER_METHODS  # noqa: E402
from tuners.plans import Stage  # noqa: E402
from tuners.space import SearchSpace  # noqa: E402
from uuv_envs import PlantConfig  # noqa: E402
from uuv_envs.gains import gain_labels, search_box  # noqa: E402


def _context(loops=("z",)):
    space = SearchSpace.from_box(gain_labels(loops), search_box(loops))
    return SimpleNamespace(space=space, stage=SimpleNamespace(loops=loops), env=SimpleNamespace(plant=PlantConfig()))


@pytest.fixture
def stub_design(monkeypatch):
    """A design whose z gains are known: kp inside the paper's z box, ki and kd outside it."""
    lo, hi = search_box(("z",)).T
    gains = np.array([0.5 * (lo[0] + hi[0]), hi[1] * 2.0 + 1.0, -1.0])
    calls = []

    def design(plant, *, loops, **options):
        calls.append((plant, loops, options))
        return gains.copy(), {}

    monkeypatch.setattr(mb, "design_gains", design)
    return gains, calls


def test_the_point_is_the_design_in_the_unit_cube_clipped_to_the_box(stub_design):
    gains, calls = stub_design
    ctx = _context()
    with pytest.warns(UserWarning, match=r"outside the stage.s box in ki_z = .*, kd_z = -1; it is clipped"):
        opt = ModelBased(context=ctx, seed=0, phase_margin_deg=50.0)
    assert calls[0][1] == ("z",) and calls[0][2]["phase_margin_deg"] == 50.0 and calls[0][2]["sequential"] is True
    x = opt.ask(4)
    np.testing.assert_allclose(x, [[0.5, 1.0, 0.0]])
    assert opt.outside_box == ("ki_z", "kd_z")


def test_one_ask_then_none_and_costs_and_observed_points_change_nothing(stub_design):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        opt = ModelBased(context=_context(), seed=0)
    assert all(callable(getattr(opt, m)) for m in OPTIMIZER_METHODS)
    opt.observe(np.full((2, 3), 0.25), np.array([1.0, 2.0]), np.log([1.0, 2.0]))
    x = opt.ask(1)
    opt.tell(x, np.array([3.0]), np.log([3.0]))
    assert x.shape == (1, 3)
    assert opt.ask(1).shape == (0, 3)
    opt.close()


def test_options_are_validated():
    tuners.register_optimizer("model-based", "tuners.backends.model_based:ModelBased", overwrite=True)
    with pytest.raises(ValueError, match="phase_margin_deg"):
        tuners.check_options("model-based", {"phase_margin_deg": 95.0})
    with pytest.raises(TypeError):
        tuners.check_options("model-based", {"phase_margin_deg": "60"})
    with pytest.raises(ValueError, match="phase_margn_deg.*Did you mean 'phase_margin_deg'"):
        tuners.check_options("model-based", {"phase_margn_deg": 60.0})
    with pytest.raises(ValueError, match="phase_margin_floor_deg"):
        tuners.check_options("model-based", {"phase_margin_floor_deg": 70.0})
    with pytest.raises(ValueError, match="unstable_pole_factor"):
        tuners.check_options("model-based", {"unstable_pole_factor": -1.0})


@pytest.mark.slow
def test_one_point_then_stop_in_a_stage_with_initial_points():
    """The real design in a stage: its initial point is observed (and ignored), then the design's point, then stop."""
    from uuv_envs.analysis.design import design_gains

    tuners.register_optimizer("model-based", "tuners.backends.model_based:ModelBased", overwrite=True)
    stage = Stage(
        name="z", env_id="UUVStep-z", max_evaluations=5, env_kwargs={"duration_s": 5.0}, initial_points=((150.0, 0.01, 100.0),)
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the design may lie outside the paper's narrow z box
        res = tuners.run_stage(stage, "model-based", seed=0)
    assert res.n_evaluations == 2
    assert res.stop_reason == "optimizer"
    lo, hi = search_box(("z",)).T
    np.testing.assert_allclose(res.evaluations[0].gains, (150.0, 0.01, 100.0))
    np.testing.assert_allclose(res.evaluations[1].gains, np.clip(design_gains(loops=("z",))[0], lo, hi), rtol=1e-9)
