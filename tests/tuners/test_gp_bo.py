"""GP numerics (posterior, gradients, expected improvement, hyperparameters) and the GP-BO backend."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.spatial.distance import cdist
from threadpoolctl import threadpool_limits

import tuners
from tests.tuners.conftest import drive, quadratic, synthetic_context
from tuners.backends.gp_bo import GPBO
from tuners.gp.hyper import Hyper, fit_hyper, log_marginal_likelihood
from tuners.gp.posterior import Posterior, expected_improvement, expected_improvement_grad, matern52


@pytest.fixture(autouse=True)
def _one_blas_thread():
    """One BLAS thread, as tuners.run_stage runs every backend (small matrices: threads only wait)."""
    with threadpool_limits(limits=1):
        yield


# --------------------------------------------------------------------------- reference algebra


def _matern_ref(a, b, ls, s2):
    r = cdist(a / ls, b / ls)
    return s2 * (1 + math.sqrt(5) * r + 5 * r**2 / 3) * np.exp(-math.sqrt(5) * r)


def _dense_posterior(x, y, ls, s2, noise, mean, xc):
    k = _matern_ref(x, x, ls, s2) + noise * np.eye(len(x))
    ks = _matern_ref(xc, x, ls, s2)
    mu = mean + ks @ np.linalg.solve(k, y - mean)
    var = s2 - np.einsum("ij,ji->i", ks, np.linalg.solve(k, ks.T))
    return mu, var


@pytest.fixture
def data():
    rng = np.random.default_rng(42)
    x = rng.random((25, 3))
    y = np.sin(4 * x[:, 0]) + np.cos(3 * x[:, 1]) * x[:, 2] + 0.01 * rng.standard_normal(25)
    y = (y - y.mean()) / y.std()
    return x, y, np.array([0.4, 0.7, 1.3]), 1.7, 0.02


def _lml(x, y, h: Hyper) -> float:
    """Log marginal likelihood of standardised y for fixed hyperparameters (dense algebra)."""
    k = _matern_ref(x, x, h.length_scale, h.signal_var) + h.noise_var * np.eye(len(x))
    sign, logdet = np.linalg.slogdet(k)
    return float(-0.5 * y @ np.linalg.solve(k, y) - 0.5 * logdet - 0.5 * len(x) * math.log(2 * math.pi))


# --------------------------------------------------------------------------- posterior


def test_matern52_matches_scikit_learn(data):
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern

    x, _, ls, s2, _ = data
    xc = np.random.default_rng(0).random((7, 3))
    ref = (ConstantKernel(s2) * Matern(length_scale=ls, nu=2.5))(xc, x)
    np.testing.assert_allclose(matern52(xc, x, ls, s2), ref, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("mean", [0.0, 0.8])
def test_posterior_agrees_with_dense_algebra(data, mean):
    x, y, ls, s2, noise = data
    xc = np.random.default_rng(1).random((600, 3))  # more than one block of 256 candidates
    xc[:5] = x[:5]  # and some training points
    post = Posterior(x, y, ls, s2, noise, mean)
    mu, var = post.predict(xc)
    mu_ref, var_ref = _dense_posterior(x, y, ls, s2, noise, mean, xc)
    np.testing.assert_allclose(mu, mu_ref, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(var, np.maximum(var_ref, 0), rtol=1e-6, atol=1e-10)
    mu_only, none = post.predict(xc, return_var=False)
    assert none is None
    np.testing.assert_array_equal(mu_only, mu)
    # the one-point queries of the polishing give the same numbers
    for i in (0, 7, 300):
        m1, _ = post.mean_grad(xc[i])
        m2, v2, _, _ = post.mean_var_grad(xc[i])
        assert m1 == pytest.approx(mu_ref[i], rel=1e-8, abs=1e-10)
        assert m2 == pytest.approx(mu_ref[i], rel=1e-8, abs=1e-10)
        assert v2 == pytest.approx(max(var_ref[i], 0), rel=1e-6, abs=1e-10)


def test_latent_variance_is_small_at_data_and_bounded_by_the_signal(data):
    x, y, ls, s2, noise = data
    post = Posterior(x, y, ls, s2, noise)
    _, var_x = post.predict(x)
    _, var_far = post.predict(np.full((1, 3), 50.0))
    assert np.all(var_x < noise)  # each observation pins the latent value to within the noise
    assert var_far[0] == pytest.approx(s2, rel=1e-9)  # far away: the prior


def test_midpoint_std_grows_when_length_scales_are_divided():
    """The plus rule's premise (TUNERS.md 1.1.6): shorter length scales, more std between observations."""
    x = np.array([[0.2, 0.2, 0.2], [0.8, 0.8, 0.8]])
    y = np.array([-1.0, 1.0])
    mid = np.full((1, 3), 0.5)
    post = Posterior(x, y, np.full(3, 0.6), 1.0, 1e-4)
    stds = [math.sqrt(post.predict(mid)[1][0])]
    for factor in (2.0, 10.0, 100.0):
        mod = post.with_length_scale(post.length_scale / factor)
        stds.append(math.sqrt(mod.predict(mid)[1][0]))
        assert mod.signal_var == post.signal_var and mod.noise_var == post.noise_var
        np.testing.assert_array_equal(mod.x, post.x)
    assert all(b > a for a, b in zip(stds, stds[1:])), stds
    assert stds[0] < 0.7 and stds[-1] == pytest.approx(1.0, abs=1e-6)


def test_mean_and_variance_gradients_match_finite_differences(data):
    x, y, ls, s2, noise = data
    post = Posterior(x, y, ls, s2, noise, 0.3)
    h = 1e-6
    rng = np.random.default_rng(3)
    for z in [rng.random(3), rng.random(3), x[4] + 1e-3]:
        m, g = post.mean_grad(z)
        m2, v, gm, gv = post.mean_var_grad(z)
        assert m == pytest.approx(m2)
        np.testing.assert_allclose(g, gm, rtol=1e-12, atol=1e-14)
        fd_m = np.array([(post.mean_grad(z + h * e)[0] - post.mean_grad(z - h * e)[0]) / (2 * h) for e in np.eye(3)])
        fd_v = np.array(
            [(post.mean_var_grad(z + h * e)[1] - post.mean_var_grad(z - h * e)[1]) / (2 * h) for e in np.eye(3)]
        )
        np.testing.assert_allclose(g, fd_m, rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(gv, fd_v, rtol=1e-4, atol=1e-7)


def test_gradient_is_finite_at_a_training_point(data):
    x, y, ls, s2, noise = data
    post = Posterior(x, y, ls, s2, noise)
    m, v, gm, gv = post.mean_var_grad(x[0].copy())
    assert np.all(np.isfinite(gm)) and np.all(np.isfinite(gv)) and math.isfinite(m) and math.isfinite(v)


# --------------------------------------------------------------------------- expected improvement


def test_expected_improvement_is_nonnegative_and_prefers_lower_means():
    mu = np.linspace(-60.0, 60.0, 200001)
    for sigma in (1e-8, 1e-3, 1.0, 1e3):
        ei = expected_improvement(mu * sigma, np.full_like(mu, sigma), 0.0)
        assert np.all(np.isfinite(ei)) and ei.min() >= 0.0
        # lower mean, same sigma: at least as much improvement (up to denormal round-off far out)
        assert np.all(np.diff(ei) <= 1e-300)
        assert ei[0] > ei[len(ei) // 2] > ei[-10] >= 0.0
    # closed-form values: EI(mu = best) = sigma phi(0); far below best, EI -> best - mu
    assert expected_improvement(np.array([2.0]), np.array([0.5]), 2.0)[0] == pytest.approx(0.5 / math.sqrt(2 * math.pi))
    assert expected_improvement(np.array([-3.0]), np.array([1e-6]), 2.0)[0] == pytest.approx(5.0)
    # larger sigma at equal mean: more improvement
    assert np.all(np.diff(expected_improvement(np.zeros(5), np.array([0.1, 0.5, 1, 2, 5]), -1.0)) > 0)


def test_expected_improvement_gradient_matches_finite_differences(data):
    x, y, ls, s2, noise = data
    post = Posterior(x, y, ls, s2, noise)
    best = float(post.predict(x, return_var=False)[0].min())

    def ei_at(z):
        m, v, _, _ = post.mean_var_grad(z)
        return expected_improvement(np.array([m]), np.array([math.sqrt(v + noise)]), best)[0]

    z = np.array([0.31, 0.62, 0.47])
    m, v, dm, dv = post.mean_var_grad(z)
    s = math.sqrt(v + noise)
    e, de = expected_improvement_grad(m, s, dm, dv / (2 * s), best)
    assert e == pytest.approx(ei_at(z), rel=1e-12)
    h = 1e-6
    fd = np.array([(ei_at(z + h * u) - ei_at(z - h * u)) / (2 * h) for u in np.eye(3)])
    np.testing.assert_allclose(de, fd, rtol=1e-4, atol=1e-9)


# --------------------------------------------------------------------------- hyperparameters


def test_fit_hyper_finds_a_smooth_signal_and_respects_the_noise_floor():
    rng = np.random.default_rng(0)
    x = rng.random((30, 2))
    y = np.sin(3 * x[:, 0])  # depends on x0 only, noiseless
    y = (y - y.mean()) / y.std()
    h = fit_hyper(x, y)
    assert h.length_scale.shape == (2,)
    assert h.noise_var == pytest.approx(1e-4, rel=1e-3)  # at the floor: the data are noiseless
    assert h.length_scale[1] > 10 * h.length_scale[0]  # the irrelevant input gets a long length scale
    pure = rng.standard_normal(30)
    hn = fit_hyper(x, (pure - pure.mean()) / pure.std())
    assert hn.noise_var > 0.5  # pure noise is mostly explained as noise


@pytest.mark.parametrize("n, d", [(20, 2), (80, 6)])
def test_log_marginal_likelihood_and_gradient_match_scikit_learn(n, d):
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    rng = np.random.default_rng(n)
    x = rng.random((n, d))
    y = np.sin(3 * x).sum(1) + 0.05 * rng.standard_normal(n)
    y = (y - y.mean()) / y.std()
    kernel = ConstantKernel(1.7) * Matern(length_scale=rng.uniform(0.1, 3.0, d), nu=2.5) + WhiteKernel(0.02)
    gpr = GaussianProcessRegressor(kernel, optimizer=None).fit(x, y)
    ref, ref_grad = gpr.log_marginal_likelihood(gpr.kernel_.theta, eval_gradient=True)
    lml, grad = log_marginal_likelihood(gpr.kernel_.theta, x, y)
    assert lml == pytest.approx(ref, rel=1e-10)
    np.testing.assert_allclose(grad, ref_grad, rtol=1e-8, atol=1e-8 * np.abs(ref_grad).max())


def test_warm_started_fit_is_not_much_worse_than_a_cold_one():
    rng = np.random.default_rng(3)
    x = rng.random((60, 3))
    y = quadratic(x)
    y = (y - y.mean()) / y.std()
    degenerate = Hyper(signal_var=1.0, length_scale=np.array([1e3, 1e3, 1e-3]), noise_var=1e-4)  # as GP-BO fits at n = 5
    warm, cold = fit_hyper(x, y, init=degenerate), fit_hyper(x, y)
    assert _lml(x, y, cold) > 100  # a noiseless quadratic is explained very well...
    assert _lml(x, y, warm) > _lml(x, y, cold) - 1.0  # ...and the warm start must find that too


# --------------------------------------------------------------------------- the backend


def _noise_gpbo(n: int = 12, seed: int = 0, **options) -> GPBO:
    """A GP-BO built for the plus rule: n/2 points observed twice each, with costs 1 and 2.

    Only noise explains two values at one point, so the fitted noise dwarfs the signal.
    """
    opt = tuners.make_optimizer("gp-bo", context=synthetic_context(3, 60), seed=seed, n_candidates=200, **options)
    rng = np.random.default_rng(100 + seed)
    u = np.repeat(rng.random((n // 2, 3)), 2, axis=0)
    c = 1.0 + np.tile([0.0, 1.0], n // 2)
    opt.tell(u, c, np.log(c))
    return opt


def _run_noise(opt: GPBO, iterations: int) -> None:
    rng = np.random.default_rng(7)
    for _ in range(iterations):
        u = opt.ask(1)
        assert u.shape == (1, 3) and np.all((u >= 0) & (u <= 1))
        c = 1.0 + rng.random(1)
        opt.tell(u, c, np.log(c))


def test_plus_rule_fires_and_gives_up_on_noise():
    opt = _noise_gpbo()
    _run_noise(opt, 8)
    s = opt.stats
    assert s["iterations"] == 8 and s["refits"] == 8
    assert s["plus_fired"] > 0 and s["plus_gave_up"] > 0
    successes = s["plus_fired"] - s["plus_gave_up"]
    extra = s["plus_retries"] - 5 * s["plus_gave_up"]  # each give-up costs exactly 5 retries
    assert successes <= extra <= 5 * successes
    # here the signal is below the noise: no length scale can help, every firing gives up
    assert s["plus_fired"] == s["plus_gave_up"] == s["iterations"] and s["plus_retries"] == 5 * s["plus_gave_up"]


def test_plus_rule_retry_count_follows_max_plus_retries():
    opt = _noise_gpbo(max_plus_retries=2)
    _run_noise(opt, 5)
    s = opt.stats
    assert s["plus_gave_up"] > 0
    successes = s["plus_fired"] - s["plus_gave_up"]
    extra = s["plus_retries"] - 2 * s["plus_gave_up"]
    assert successes <= extra <= 2 * successes


@pytest.mark.parametrize("options", [{"exploration_ratio": 0.0}, {"max_plus_retries": 0}])
def test_plus_rule_can_be_switched_off(options):
    opt = _noise_gpbo(**options)
    _run_noise(opt, 5)
    assert opt.stats["plus_fired"] == opt.stats["plus_retries"] == opt.stats["plus_gave_up"] == 0


def _scripted(opt: GPBO, script):
    """Replace GPBO._acquire: record the length scales, answer with scripted latent stds.

    ``script`` is a list of "ok"/"low" per call: "ok" returns a std above the plus threshold.
    """
    calls = []
    original = opt._acquire

    def fake(post, cand):
        x, _ = original(post, cand)
        calls.append((post.length_scale.copy(), post.signal_var, post.noise_var, x))
        thr = opt.exploration_ratio * math.sqrt(post.noise_var)
        return x, (10.0 * thr if script[len(calls) - 1] == "ok" else 0.1 * thr)

    opt._acquire = fake
    return calls


def _smooth_gpbo(n=10):
    opt = tuners.make_optimizer("gp-bo", context=synthetic_context(3, 60), seed=1, n_candidates=200)
    u = np.random.default_rng(5).random((n, 3))
    c = 1.0 + np.sin(3 * u[:, 0]) + u[:, 1]
    opt.tell(u, c, np.log(c))
    return opt


def test_plus_rule_divides_length_scales_by_iteration_then_by_ten():
    """Each retry: length scales / (n 10^(j-1)); the point of the first good retry is kept."""
    opt = _smooth_gpbo()
    calls = _scripted(opt, ["low", "low", "low", "ok"])
    x = opt.next_point()
    ls0, s2, noise, _ = calls[0]
    assert math.sqrt(s2) >= opt.exploration_ratio * math.sqrt(noise)  # not the shortcut case
    assert len(calls) == 4
    n = 10
    for j, (ls, _, _, _) in enumerate(calls[1:], start=1):
        np.testing.assert_allclose(ls, ls0 / (n * 10.0 ** (j - 1)), rtol=1e-12)
    np.testing.assert_array_equal(x, calls[-1][3])
    assert opt.stats == {
        "iterations": 1,
        "refits": 1,
        "fresh_fits": 1,
        "plus_fired": 1,
        "plus_retries": 3,
        "plus_gave_up": 0,
    }


def test_plus_rule_does_not_fire_when_the_latent_std_clears_the_threshold():
    opt = _smooth_gpbo()
    calls = _scripted(opt, ["ok"])
    opt.next_point()
    assert len(calls) == 1
    assert opt.stats["plus_fired"] == opt.stats["plus_retries"] == 0


def test_plus_rule_gives_up_after_five_retries_and_keeps_the_last_point():
    opt = _smooth_gpbo()
    calls = _scripted(opt, ["low"] * 6)
    x = opt.next_point()
    assert len(calls) == 6
    np.testing.assert_allclose(calls[-1][0], calls[0][0] / (10 * 10.0**4), rtol=1e-12)
    np.testing.assert_array_equal(x, calls[-1][3])
    assert opt.stats["plus_retries"] == 5 and opt.stats["plus_gave_up"] == 1


def test_plus_rule_shortcut_when_the_signal_is_below_the_noise():
    """sigma_F <= sigma_f always, so only the last retry (length scales / (n 1e4)) is computed."""
    opt = _noise_gpbo(n=10)
    calls = _scripted(opt, ["low"] * 6)
    x = opt.next_point()
    ls0, s2, noise, _ = calls[0]
    assert math.sqrt(s2) < opt.exploration_ratio * math.sqrt(noise)
    assert len(calls) == 2
    np.testing.assert_allclose(calls[1][0], ls0 / (10 * 1e4), rtol=1e-12)
    np.testing.assert_array_equal(x, calls[1][3])
    assert opt.stats["plus_retries"] == 5 and opt.stats["plus_gave_up"] == 1


def test_seed_points_come_first_and_observed_points_count():
    opt = tuners.make_optimizer("gp-bo", context=synthetic_context(3, 30), seed=0, n_candidates=200)
    for _ in range(4):
        u = opt.ask(1)
        c = quadratic(u)
        opt.tell(u, c, np.log(c))
    assert opt.stats["iterations"] == 0  # the 4 seed points are random
    opt.ask(1)
    assert opt.stats["iterations"] == 1
    # points observed from outside (a stage's initial points) replace seed points
    other = tuners.make_optimizer("gp-bo", context=synthetic_context(3, 30), seed=0, n_candidates=200)
    u = np.random.default_rng(1).random((4, 3))
    other.observe(u, quadratic(u), np.log(quadratic(u)))
    other.ask(1)
    assert other.stats["iterations"] == 1


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # the xfail below
@pytest.mark.parametrize("transform", ["none", "log"])
@pytest.mark.parametrize("huge", [1e300, math.inf])
def test_huge_and_infinite_costs_keep_the_asks_finite(transform, huge):
    opt = tuners.make_optimizer("gp-bo", context=synthetic_context(3, 30), seed=0, transform=transform, n_candidates=300)
    rng = np.random.default_rng(0)
    for i in range(12):
        u = opt.ask(1) if i >= 6 else rng.random((1, 3))
        assert u.shape == (1, 3) and np.all(np.isfinite(u)) and np.all((u >= 0) & (u <= 1))
        c = quadratic(u)
        lc = np.log(c)
        if i in (2, 7):  # a crash: huge cost (its log stays finite, as the loop guarantees)
            c, lc = np.array([huge]), np.array([700.0])
        opt.tell(u, c, lc)
    post = opt._posterior()
    mu, var = post.predict(rng.random((50, 3)))
    assert np.all(np.isfinite(post.y)) and np.all(np.isfinite(mu)) and np.all(np.isfinite(var))


def test_a_huge_cost_does_not_break_the_standardisation():
    opt = tuners.make_optimizer("gp-bo", context=synthetic_context(3, 30), seed=0, n_candidates=200)
    rng = np.random.default_rng(0)
    u = rng.random((10, 3))
    c = quadratic(u)
    c[3] = math.inf  # e.g. a crashed square episode with a long cap: exp(log_cost) overflows
    opt.tell(u, c, np.log(np.minimum(c, 1e300)))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        post = opt._posterior()
    assert np.abs(post.y).max() < 10.0  # standardised targets
    assert np.std(post.y) == pytest.approx(1.0)


def test_transforms_share_the_seed_points_and_then_differ():
    a, _ = drive("gp-bo", 0, 10, transform="none", n_candidates=300)
    b, _ = drive("gp-bo", 0, 10, transform="log", n_candidates=300)
    np.testing.assert_array_equal(a[:4], b[:4])
    assert not np.allclose(a[4:], b[4:])


@pytest.mark.parametrize(
    "option, value, error",
    [
        ("transform", "logarithm", ValueError),
        ("transform", None, ValueError),
        ("n_seed_points", 0, ValueError),
        ("n_seed_points", 2.5, TypeError),
        ("n_seed_points", "4", TypeError),
        ("active_set", 5, ValueError),
        ("active_set_method", "best", ValueError),
        ("n_candidates", True, TypeError),
        ("n_polish", -1, ValueError),
        ("max_plus_retries", -1, ValueError),
        ("refit", "always", ValueError),
        ("refit_growth", 0.0, ValueError),
        ("noise_std_floor", 1.0, ValueError),
        ("noise_std_floor", 0.0, ValueError),
        ("exploration_ratio", math.nan, ValueError),
        ("exploration_ratio", -0.5, ValueError),
        ("exploration_ratio", "0.5", TypeError),
    ],
)
def test_invalid_option_is_refused_by_name(option, value, error):
    with pytest.raises(error, match=f"'{option}' parameter of GPBO"):
        tuners.make_optimizer("gp-bo", context=synthetic_context(), seed=0, **{option: value})
    with pytest.raises(error, match=f"'{option}' parameter of GPBO"):
        GPBO.Options(**{option: value})


def test_unknown_option_is_refused_with_a_suggestion():
    with pytest.raises(ValueError, match=r"'noise_floor' is not an option of GPBO.*Did you mean 'noise_std_floor'"):
        tuners.make_optimizer("gp-bo", context=synthetic_context(), seed=0, noise_floor=0.1)


def test_defaults_are_matlab_bayesopt_s():
    """NumSeedPoints 4, ExplorationRatio 0.5, 5 retries, GPActiveSetSize 300 drawn at random, refit every iteration."""
    o = GPBO.Options()
    assert (o.n_seed_points, o.exploration_ratio, o.max_plus_retries, o.active_set) == (4, 0.5, 5, 300)
    assert (o.active_set_method, o.refit, o.transform) == ("random", "every", "none")
    assert o.n_candidates >= 2000  # "several thousand"
    with pytest.raises(AttributeError):
        o.active_set = 10  # frozen


def test_random_active_set_is_a_uniform_subset_redrawn_at_every_fit():
    opt = tuners.make_optimizer("gp-bo", context=synthetic_context(3, 60), seed=0, active_set=20, n_candidates=200)
    u = np.random.default_rng(2).random((45, 3))
    c = quadratic(u)
    opt.tell(u, c, np.log(c))
    a, b = opt._posterior(), opt._posterior()
    assert a.x.shape == b.x.shape == (20, 3)
    rows = {tuple(r) for r in u}
    assert {tuple(r) for r in a.x} <= rows and {tuple(r) for r in b.x} <= rows
    assert len({tuple(r) for r in a.x}) == 20  # without replacement
    assert {tuple(r) for r in a.x} != {tuple(r) for r in b.x}  # a new draw for the new fit
    assert opt.stats["refits"] == 2


@pytest.mark.slow
def test_schedule_refits_less_often_than_every_iteration():
    _, sched = drive("gp-bo", 0, 50, n_candidates=300, refit="schedule")
    _, ev = drive("gp-bo", 0, 50, n_candidates=300)
    assert ev.stats["refits"] == ev.stats["iterations"] == 46
    # schedule: every iteration while n < 30 (26 fits), then at n = 30, 31, ... growing by 5 %
    assert sched.stats["iterations"] == 46 and sched.stats["refits"] < ev.stats["refits"]
    assert sched.stats["refits"] >= 26


def test_best_newest_active_set_caps_the_model_and_keeps_the_best_point():
    opt = tuners.make_optimizer(
        "gp-bo", context=synthetic_context(3, 60), seed=0, active_set=20, n_candidates=200, active_set_method="best-newest"
    )
    u = np.random.default_rng(2).random((45, 3))
    c = quadratic(u)
    opt.tell(u, c, np.log(c))
    post = opt._posterior()
    assert post.x.shape == (20, 3)
    assert any(np.array_equal(row, u[np.argmin(c)]) for row in post.x)
    v = opt.ask(1)
    assert v.shape == (1, 3) and np.all((v >= 0) & (v <= 1))


# --------------------------------------------------------------------------- optimisation quality


@pytest.mark.slow
def test_gp_bo_with_a_deterministic_noise_floor_reaches_1e_3_on_the_quadratic():
    """f(u) = sum((u - 0.3)^2) has its analytic minimum 0 at u = 0.3.

    f < 1e-3 is a ball of radius 0.032 around it, 1.3e-4 of the cube: random search hits it in
    60 evaluations with probability 0.8 %. A noiseless bowl with the noise floor of a
    deterministic objective (0.01 std, fitrgp's default) must get there on every seed.
    """
    bests = [quadratic(drive("gp-bo", seed, 60, noise_std_floor=0.01, n_candidates=1000)[0]).min() for seed in range(4)]
    assert max(bests) < 1e-3, bests


@pytest.mark.slow
def test_gp_bo_with_the_default_noise_floor_reaches_5e_3_on_the_quadratic():
    """The default floor (0.1 std, deviation 1) models part of the bowl as noise, so less precision.

    f < 5e-3 is a ball of radius 0.071 around the analytic optimum, 1.5e-3 of the cube: random
    search reaches it in 60 evaluations with probability 8.5 %, on four seeds with 5e-5.
    """
    bests = [quadratic(drive("gp-bo", seed, 60, n_candidates=1000)[0]).min() for seed in range(4)]
    assert max(bests) < 5e-3, bests


def _valley(u: np.ndarray) -> np.ndarray:
    """A narrow valley beside a cliff (the attitude stages' shape), minimum 1.0 at (0.1, 0.25, 0.5).

    A plateau at 30, the valley of width ~0.1 in u0 and u1, and a cliff of 300 below u1 = 0.1.
    """
    u = np.atleast_2d(u)
    r2 = ((u[:, 0] - 0.1) / 0.15) ** 2 + ((u[:, 1] - 0.25) / 0.15) ** 2 + ((u[:, 2] - 0.5) / 0.6) ** 2
    return 1.0 + 29.0 * (1.0 - np.exp(-r2)) + 300.0 * (u[:, 1] < 0.1)


@pytest.mark.slow
def test_gp_bo_beats_random_search_on_a_valley_beside_a_cliff():
    """Equal budgets (40) and seeds: gp-bo's best is lower than random search's on average."""
    gp = [_valley(drive("gp-bo", s, 40, cost_fn=_valley, n_candidates=1000)[0]).min() for s in range(3)]
    rs = [_valley(drive("random", s, 40, cost_fn=_valley)[0]).min() for s in range(3)]
    assert np.mean(gp) < np.mean(rs), (gp, rs)
    assert min(gp) < 5.0  # into the valley (the plateau is at 30)


@pytest.mark.parametrize("noise", [1e-2, 1e-4, 1e-6])
def test_single_precision_screen_agrees_with_dense_algebra(noise):
    """Posterior.screen (float32) against the double-precision dense posterior.

    Float32 carries about 7 digits; the stated bound of 3e-4 (mean, standardised units; variance,
    in units of s2) leaves room for the cancellation in the squared distances and for K's
    conditioning at a noise of 1e-6, measured at up to 2.6e-4. Includes candidates 1e-4 from
    training points, where the variance is smallest.
    """
    rng = np.random.default_rng(3)
    x = rng.random((200, 3))
    y = np.sin(6 * x).sum(1)
    y = (y - y.mean()) / y.std()
    ls, s2 = np.array([0.05, 0.3, 0.2]), 1.3
    xc = np.vstack([rng.random((2500, 3)), x[:20] + 1e-4])  # more than one block of 1024
    mu_ref, var_ref = _dense_posterior(x, y, ls, s2, noise, 0.0, xc)
    mu, var = Posterior(x, y, ls, s2, noise).screen(xc)
    assert mu.dtype == var.dtype == np.float64
    np.testing.assert_allclose(mu, mu_ref, rtol=0, atol=3e-4)
    np.testing.assert_allclose(var, np.maximum(var_ref, 0), rtol=0, atol=3e-4 * s2)
    assert np.all(var >= 0)
