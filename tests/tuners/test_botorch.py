"""The optional BoTorch backend (qLogNEI on a SingleTaskGP): contract, seeding, quality, lazy imports."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import tuners
from tests.tuners.conftest import drive, quadratic, synthetic_context

pytest.importorskip("botorch")

if "botorch" not in tuners.optimizer_names():  # until the registry lists it
    tuners.register_optimizer("botorch", "tuners.backends.botorch_backend:BoTorch", overwrite=True)

#: Small acquisition settings that keep these tests quick on a CPU.
FAST = {"num_restarts": 2, "raw_samples": 64, "mc_samples": 32}


@pytest.fixture(autouse=True)
def _one_torch_thread():
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def test_asks_one_point_in_the_unit_cube_sobol_first():
    seen = []

    def check(u, n):
        seen.append(u.shape)
        assert u.shape == (1, 3) and np.all(np.isfinite(u)) and u.min() >= 0.0 and u.max() <= 1.0

    x, opt = drive("botorch", 0, 8, check=check, n_initial=6, **FAST)
    assert len(seen) == 8 and opt.stats["iterations"] == 2
    # the first 6 are a scrambled Sobol design: spread over every axis
    assert np.all(x[:6].min(0) < 0.35) and np.all(x[:6].max(0) > 0.65)


@pytest.mark.slow
def test_same_seed_same_points_and_other_seed_other_points():
    a, _ = drive("botorch", 0, 8, n_initial=5, **FAST)
    b, _ = drive("botorch", 0, 8, n_initial=5, **FAST)
    c, _ = drive("botorch", 1, 8, n_initial=5, **FAST)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-3
    assert np.abs(a[5:] - c[5:]).max() > 1e-3


def test_learns_from_log_cost_by_default_and_cost_on_request():
    def other(u):
        return 1.0 + quadratic(u, centre=0.8)

    def log_q(u):
        return np.log(quadratic(u))

    kw = {"n_initial": 4, **FAST}
    base, _ = drive("botorch", 0, 5, cost_fn=quadratic, log_fn=log_q, **kw)
    new_cost, _ = drive("botorch", 0, 5, cost_fn=other, log_fn=log_q, **kw)
    new_log, _ = drive("botorch", 0, 5, cost_fn=quadratic, log_fn=lambda u: np.log(other(u)), **kw)
    assert np.array_equal(base, new_cost) and not np.array_equal(base, new_log)
    raw, _ = drive("botorch", 0, 5, cost_fn=quadratic, log_fn=log_q, signal="cost", **kw)
    raw_other, _ = drive("botorch", 0, 5, cost_fn=other, log_fn=log_q, signal="cost", **kw)
    assert not np.array_equal(raw, raw_other)


@pytest.mark.slow
def test_beats_random_search_on_a_shifted_sphere_with_a_known_optimum():
    """f(u) = sum((u - 0.3)^2), minimum 0 at u = 0.3; budget 20 (6 Sobol + 14 qLogNEI points).

    f < 0.01 is a ball of radius 0.1 around the optimum, 4.2e-3 of the cube: random search reaches
    it in 20 evaluations with probability 8.0 % (on both seeds 0.6 %).
    """
    bo = [quadratic(drive("botorch", s, 20, n_initial=6, **FAST)[0]).min() for s in range(2)]
    rs = [quadratic(drive("random", s, 20)[0]).min() for s in range(2)]
    assert max(bo) < 0.01, bo
    assert np.mean(bo) < np.mean(rs), (bo, rs)


@pytest.mark.parametrize(
    "option, value, error",
    [
        ("signal", "logcost", ValueError),
        ("n_initial", -1, ValueError),
        ("n_initial", 2.0, TypeError),
        ("num_restarts", 0, ValueError),
        ("raw_samples", "64", TypeError),
        ("mc_samples", 0, ValueError),
    ],
)
def test_invalid_option_is_refused_by_name(option, value, error):
    from tuners.backends.botorch_backend import BoTorch

    with pytest.raises(error, match=f"'{option}' parameter of BoTorch"):
        BoTorch.Options(**{option: value})
    with pytest.raises(error, match=f"'{option}' parameter of BoTorch"):
        tuners.make_optimizer("botorch", context=synthetic_context(), seed=0, **{option: value})


def test_unknown_option_is_refused_with_a_suggestion():
    with pytest.raises(ValueError, match=r"'restarts' is not an option of BoTorch.*Did you mean 'num_restarts'"):
        tuners.make_optimizer("botorch", context=synthetic_context(), seed=0, restarts=2)


def test_importing_tuners_and_the_backend_module_does_not_import_torch():
    code = (
        "import sys, tuners, tuners.backends.botorch_backend as b; b.BoTorch.Options(); "
        "tuners.optimizer_names(); sys.exit(int('torch' in sys.modules))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
