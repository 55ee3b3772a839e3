"""The ``bo`` backend and its numerics (tuners.gp.warping, .acquisition, .trust_region, .map_hyper).

Reference values come from independent sources: high-precision evaluation (mpmath) for log EI,
the definitions for the warping and the trust-region rule, and analytic problems with a known
optimum for the improvement over random search.
"""

from __future__ import annotations

import math
import types

import mpmath
import numpy as np
import pytest
from threadpoolctl import threadpool_limits

import tuners
from tuners.backends.bo import BO
from tuners.gp.acquisition import log_expected_improvement, log_expected_improvement_grad, log_h
from tuners.gp.posterior import expected_improvement
from tuners.gp.trust_region import TrustRegion, box_candidates, perturbation_candidates
from tuners.gp.warping import normal_scores, warp

if "bo" not in tuners.optimizer_names():  # before the registry lists it
    tuners.register_optimizer("bo", "tuners.backends.bo:BO", overwrite=True)


def _context(dim: int, budget: int = 100) -> types.SimpleNamespace:
    return types.SimpleNamespace(dim=dim, budget=budget, observation=np.zeros(18), log_reward=False)


@pytest.fixture(autouse=True)
def _one_blas_thread():
    """As in tuners.loop.run_stage: small matrices, and results independent of the thread count."""
    with threadpool_limits(limits=1):
        yield


def _run(opt, f, budget: int) -> tuple[np.ndarray, np.ndarray]:
    xs, ys = [], []
    while len(ys) < budget:
        u = np.asarray(opt.ask(budget - len(ys)))
        c = f(u)
        opt.tell(u, c, np.log(c))
        xs.append(u)
        ys.extend(c.tolist())
    return np.vstack(xs), np.asarray(ys)


# --------------------------------------------------------------------------- analytic problems


def valley_beside_cliff(u: np.ndarray) -> np.ndarray:
    """The attitude landscape in miniature (3-D unit cube; minimum 2.0 at u0 = 0.06, u2 = 0.08, any u1).

    A plateau near 30 over most of the box, a narrow valley (about 0.25 % of the box below 5)
    and, right beside it at u2 < 0.025, divergence: costs from 200 up to 1200.
    """
    u = np.atleast_2d(u)
    valley = np.exp(-(((u[:, 0] - 0.06) / 0.15) ** 2) - (((u[:, 2] - 0.08) / 0.05) ** 2))
    f = 2.0 + (28.0 + 3.0 * u[:, 1]) * (1.0 - valley)
    cliff = u[:, 2] < 0.025
    f[cliff] = 200.0 + 1000.0 * (0.025 - u[cliff, 2]) / 0.025
    return f


def shifted_ellipsoid_18d(u: np.ndarray) -> np.ndarray:
    """18-D ellipsoid, minimum 1.0 at a fixed interior point, weights 1 .. 10 (log-spaced)."""
    u = np.atleast_2d(u)
    c = np.linspace(0.2, 0.8, 18)[np.random.default_rng(7).permutation(18)]
    w = np.logspace(0, 1, 18)
    return 1.0 + (w * (u - c) ** 2).sum(1)


def test_valley_minimum_and_its_neighbourhood_are_as_documented():
    g = np.random.default_rng(0).random((200_000, 3))
    f = valley_beside_cliff(g)
    assert valley_beside_cliff(np.array([[0.06, 0.3, 0.08]]))[0] == pytest.approx(2.0)
    assert f.min() >= 2.0 - 1e-12
    assert 0.001 < np.mean(f < 5.0) < 0.005  # a narrow valley
    assert np.mean(f > 200) > 0.01  # the cliff


#: Seeds, budget and level of the valley test. Below 7 is the valley (its floor is 2.0, its edge on
#: the face u0 = 0 about 6.2; the plateau is 28 to 31): 0.434 % of the box, so random search with
#: 100 points gets there with probability 1 - (1 - 0.00434)^100 = 0.353.
VALLEY_SEEDS, VALLEY_BUDGET, VALLEY_LEVEL = range(12), 100, 7.0
#: Least number of the 12 seeds on which bo must reach the valley. GP trajectories depend on the BLAS
#: kernels, so a seed's outcome can differ between CPUs. Measured (budget 100, one BLAS thread as here)
#: under OPENBLAS_CORETYPE=Haswell, Sandybridge (seeds 0-23) and Prescott (seeds 0-11): bo reached the
#: valley on 19 of 24, 19 of 24 and 12 of 12 seeds, and on all of seeds 0-11 under each kernel. The
#: kernel mostly decides whether bo ends on the valley's floor (2.0) or on its face (6.2), both below
#: 7, so at this level no seed's outcome differed between the kernels (at level 5, 2 of 24 did).
#: The threshold leaves room for 4 seeds to flip from hit to miss on another machine: with a flip rate
#: of 8 % per seed (the one-sided 95 % bound after 0 flips in 36 comparisons), 5 or more flips of 12
#: have probability 0.2 %. Even treating seeds as independent draws at the pooled rate 50 / 60 = 0.83
#: (mean 10, standard deviation 1.3), fewer than 8 hits has probability 4 %. Random search reaches
#: the valley on 3 of these 12 seeds; it gets 8 or more with probability 2.7 %.
VALLEY_MIN_HITS = 8


@pytest.mark.slow
def test_bo_finds_the_narrow_valley_that_random_search_misses():
    bo_hits = rs_hits = 0
    for s in VALLEY_SEEDS:
        _, y = _run(BO(context=_context(3, VALLEY_BUDGET), seed=s), valley_beside_cliff, VALLEY_BUDGET)
        bo_hits += y.min() < VALLEY_LEVEL
        rs = np.random.default_rng(s).random((VALLEY_BUDGET, 3))
        rs_hits += valley_beside_cliff(rs).min() < VALLEY_LEVEL
    assert bo_hits >= VALLEY_MIN_HITS, (bo_hits, rs_hits)
    assert bo_hits > rs_hits


@pytest.mark.slow
def test_bo_trust_region_beats_random_search_in_18d():
    budget = 150
    ctx = _context(18, budget)
    opt = BO(context=ctx, seed=1)
    assert opt.use_tr and opt.n_init == 20  # the documented rule: d > 6 uses the trust region
    _, y = _run(opt, shifted_ellipsoid_18d, budget)
    rs = shifted_ellipsoid_18d(np.random.default_rng(1).random((budget, 18)))
    # the random search's best excess is about 2.6 here; require bo to halve it
    assert y.min() - 1.0 < 0.5 * (rs.min() - 1.0)


def _flat_run(mode: str, budget: int = 110):
    """bo in 18-D on a flat cost (nothing ever improves), with a trust region that collapses fast."""
    opt = BO(
        context=_context(18, budget), seed=3, tr_restart=mode, n_init=10, n_candidates=64, n_polish=0,
        tr_failure_tolerance=2, tr_length_init=0.4, tr_length_min=0.2, refit_every=50,
    )
    x, _ = _run(opt, lambda u: np.full(len(u), 7.0), budget)
    return opt, x


def test_fresh_restart_starts_a_new_space_filling_design_away_from_the_old_region():
    opt, x = _flat_run("fresh")
    assert opt.stats["tr_restarts"] >= 2 and opt.stats["fresh_restarts"] == opt.stats["tr_restarts"]
    life = opt._life
    assert 0 < life < len(x)
    new = x[life : life + opt.n_init]
    # a scrambled Sobol design over the whole cube: about uniform (coordinate std ~ 0.29), not the
    # box of side <= 0.4 around the old centre that the collapsed region sampled
    assert np.all(new.std(0) > 0.15)
    assert np.max(np.abs(new - x[life - 1]).max(1)) > 0.4


def test_incumbent_restart_keeps_the_region_s_life_and_adaptive_moves_on_when_stuck():
    inc, _ = _flat_run("incumbent")
    assert inc.stats["tr_restarts"] >= 2 and inc.stats["fresh_restarts"] == 0 and inc._life == 0
    ada, _ = _flat_run("adaptive")
    # the first life improved on nothing-yet (its best beats +inf): it reopens at its incumbent once;
    # after that nothing improves, so every later collapse starts afresh
    assert ada.stats["tr_restarts"] >= 3
    assert ada.stats["fresh_restarts"] == ada.stats["tr_restarts"] - 1


# --------------------------------------------------------------------------- contract


def test_ask_is_one_point_in_the_unit_cube_and_seeded():
    def trace(seed):
        opt = BO(context=_context(3, 20), seed=seed, n_candidates=300, n_local=100)
        x, _ = _run(opt, valley_beside_cliff, 14)
        return x

    a, b, c = trace(5), trace(5), trace(6)
    assert a.shape == (14, 3) and a.min() >= 0.0 and a.max() <= 1.0
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_single_precision_screening_picks_the_points_double_precision_picks():
    """The screened ranking (``n_rescore``) changes the cost of an iteration, not its choice."""

    def trace(**opts):
        opt = BO(context=_context(3, 40), seed=2, **opts)
        x, _ = _run(opt, valley_beside_cliff, 40)
        return x

    np.testing.assert_allclose(trace(), trace(n_rescore=0), rtol=0, atol=1e-9)


@pytest.mark.parametrize("dim, tolerance", [(7, 7), (18, 18), (40, 40)])
def test_the_trust_region_halves_after_turbo_s_max_4_d_failures(dim, tolerance):
    bo = BO(context=types.SimpleNamespace(dim=dim), seed=0)
    assert bo.tr.failure_tolerance == tolerance
    assert BO(context=types.SimpleNamespace(dim=18), seed=0, tr_failure_tolerance=9).tr.failure_tolerance == 9
    assert BO(context=types.SimpleNamespace(dim=3), seed=0).tr is None  # the step stages have none
    with pytest.raises(ValueError, match="'tr_failure_tolerance'"):
        BO(context=types.SimpleNamespace(dim=18), seed=0, tr_failure_tolerance=0)


def test_registered_under_bo_and_checked_options():
    from tuners.optimizer import check_options

    check_options("bo", {"warping": "log", "n_polish": 0})
    with pytest.raises(TypeError, match="'n_candidates' parameter of BO must be an int"):
        check_options("bo", {"n_candidates": "16"})
    with pytest.raises(ValueError, match=r"'n_candidates' parameter of BO must be an int in the range \[1, inf\)"):
        check_options("bo", {"n_candidates": 0})
    with pytest.raises(ValueError, match="Did you mean 'rank'"):
        check_options("bo", {"warping": "rnak"})
    with pytest.raises(ValueError, match="Did you mean 'n_candidates'"):
        check_options("bo", {"n_candidate": 10})
    with pytest.raises(ValueError, match=r"'n_rescore' parameter of BO must be an int in the range \[0, inf\)"):
        check_options("bo", {"n_rescore": -1})


def test_told_initial_points_and_crash_penalties_do_not_break_it():
    opt = BO(context=_context(3, 30), seed=0, n_candidates=200, n_local=50)
    x0 = np.array([[0.1, 0.2, 0.3], [0.5, 0.5, 0.5]])
    opt.observe(x0, np.array([1e300, 5.0]), np.log([1e300, 5.0]))
    _, y = _run(opt, valley_beside_cliff, 16)
    assert np.all(np.isfinite(y))


# --------------------------------------------------------------------------- warping


def test_normal_scores_are_monotone_tie_preserving_and_symmetric():
    v = np.array([3.0, 1.0, 2.0, 2.0, 10.0, -1.0])
    s = normal_scores(v)
    order = np.argsort(v, kind="stable")
    assert np.all(np.diff(s[order]) >= 0)
    assert s[2] == s[3]
    assert s.sum() == pytest.approx(0.0, abs=1e-12)
    # distinct values: exactly Phi^-1((r - 1/2) / n)
    w = np.array([0.5, 0.1, 0.9])
    np.testing.assert_allclose(normal_scores(w), [0.0, -0.9674215661017014, 0.9674215661017014], rtol=1e-12)


@pytest.mark.parametrize("method", ["rank", "log"])
def test_warp_is_monotone_standardised_and_ties_crashed_episodes(method):
    rng = np.random.default_rng(0)
    z = np.concatenate([np.log(rng.uniform(2, 35, 40)), np.log([400.0, 1600.0, 1e5, 1e5])])  # spikes, crashes
    y = warp(z, method=method, clip_quantile=0.9)
    order = np.argsort(z, kind="stable")
    assert np.all(np.diff(y[order]) >= -1e-12)
    assert y.mean() == pytest.approx(0.0, abs=1e-12) and y.std() == pytest.approx(1.0)
    # every value above the 0.9 quantile, the crashes included, sits at one level
    top = z >= np.quantile(z, 0.9, method="lower")
    assert np.ptp(y[top]) == 0.0
    assert np.all(y[~top] < y[top][0])


def test_rank_warp_ignores_the_size_of_the_spikes_and_log_warp_keeps_resolution_near_the_best():
    base = np.log([2.0, 2.01, 3.0, 30.0, 31.0])
    spiked = np.append(base, np.log(1e6))
    mild = np.append(base, np.log(40.0))
    np.testing.assert_allclose(warp(spiked, method="rank"), warp(mild, method="rank"))
    y = warp(base, method="log")
    # the 0.5 % gap at the best is resolved in proportion to the log gap
    assert (y[1] - y[0]) / (y[4] - y[3]) == pytest.approx(math.log(2.01 / 2.0) / math.log(31.0 / 30.0), rel=1e-9)


def test_warp_of_equal_values_is_all_zero():
    assert np.all(warp(np.full(5, 3.0)) == 0.0)


# --------------------------------------------------------------------------- log EI


def _log_ei_mp(mu: float, sigma: float, best: float) -> float:
    mpmath.mp.dps = 50
    z = (mpmath.mpf(best) - mu) / sigma
    return float(mpmath.log(sigma * (mpmath.npdf(z) + z * mpmath.ncdf(z))))


@pytest.mark.parametrize("z", [3.0, 0.0, -0.5, -1.0, -2.5, -10.0, -38.0, -45.0, -300.0, -1e5, -1e9])
def test_log_ei_matches_high_precision(z):
    sigma = 0.7
    mu = -z * sigma  # best = 0
    got = float(log_expected_improvement(np.array([mu]), np.array([sigma]), 0.0)[0])
    assert got == pytest.approx(_log_ei_mp(mu, sigma, 0.0), rel=1e-12)


def test_log_ei_is_finite_and_ordered_where_ei_underflows():
    mu = np.array([40.0, 60.0, 500.0])
    sigma = np.ones(3)
    assert np.all(expected_improvement(mu, sigma, 0.0) == 0.0)  # plain EI: no ranking left
    lei = log_expected_improvement(mu, sigma, 0.0)
    assert np.all(np.isfinite(lei)) and lei[0] > lei[1] > lei[2]


def test_log_h_is_continuous_across_its_branches():
    eps = 1e-9
    for z0 in (-1.0, -1.0 / math.sqrt(np.finfo(float).eps)):
        a, b = log_h(np.array([z0 - eps * abs(z0), z0 + eps * abs(z0)]))
        assert a == pytest.approx(b, rel=1e-6)


def test_log_ei_gradient_matches_finite_differences():
    rng = np.random.default_rng(3)
    for z in (1.0, -3.0, -60.0):
        dmu, dsig = rng.normal(size=3), rng.normal(size=3) * 0.1
        mu0, s0 = -z * 0.5, 0.5

        def f(t, mu0=mu0, dmu=dmu, s0=s0, dsig=dsig):
            return float(log_expected_improvement(np.array([mu0 + dmu @ t]), np.array([s0 + dsig @ t]), 0.0)[0])

        _, g = log_expected_improvement_grad(mu0, s0, dmu, dsig, 0.0)
        h = 1e-6
        fd = np.array([(f(h * e) - f(-h * e)) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-8)


# --------------------------------------------------------------------------- trust region


def test_trust_region_doubles_halves_and_restarts_as_documented():
    tr = TrustRegion(length_init=0.4, length_min=0.01, length_max=1.6, success_tolerance=3, failure_tolerance=9)
    for _ in range(3):
        tr.update(True)
    assert tr.length == pytest.approx(0.8)
    for _ in range(6):
        tr.update(True)
    assert tr.length == pytest.approx(1.6)  # capped
    for _ in range(9):
        tr.update(False)
    assert tr.length == pytest.approx(0.8)
    for _ in range(9 * 6):  # 0.8 / 2^6 = 0.0125; one more halving goes below 0.01 and restarts
        tr.update(False)
    assert tr.length == pytest.approx(0.0125)
    for _ in range(9):
        tr.update(False)
    assert tr.length == pytest.approx(0.4) and tr.restarts == 1


def test_trust_region_box_follows_length_scales_and_candidates_stay_inside():
    tr = TrustRegion(length_init=0.4)
    c = np.array([0.5, 0.5, 0.98])
    lo, hi = tr.bounds(c, np.array([1.0, 4.0, 0.25]))
    w = hi - lo
    assert w[1] > w[0] and hi[2] == 1.0  # longer along the smooth gain; clipped at the face
    assert np.prod(np.array([0.4, 1.6, 0.1])) == pytest.approx(0.4**3)  # geometric-mean-1 weights
    rng = np.random.default_rng(0)
    pts = perturbation_candidates(c, lo, hi, 500, 1.0, rng)
    assert np.all((pts >= lo) & (pts <= hi))
    changed = (pts != c).sum(1)
    assert changed.min() >= 1 and changed.mean() < 1.7  # about perturb_coords = 1 coordinate each
    b = box_candidates(np.array([0.99, 0.0, 0.5]), 0.1, 1000, rng, faces=True)
    assert b.min() >= 0.0 and b.max() <= 1.0
    assert np.mean(b[:, 0] == 1.0) > 0.3 and np.mean(b[:, 1] == 0.0) > 0.3  # points on the faces


def test_reflected_box_candidates_stay_uniform_inside_and_off_the_faces():
    rng = np.random.default_rng(1)
    b = box_candidates(np.array([0.99, 0.0, 0.5]), 0.1, 20000, rng)
    assert b.min() > 0.0 and b.max() < 1.0
    # reflection at 1 folds [0.89, 1.09] onto [0.89, 1]: density doubles in [0.91, 1]
    assert np.mean(b[:, 0] > 0.91) == pytest.approx(0.9, abs=0.02)
    assert np.mean(b[:, 1] < 0.1) == pytest.approx(1.0) and np.mean(b[:, 1] < 0.05) == pytest.approx(0.5, abs=0.02)


# --------------------------------------------------------------------------- hyperparameters


def test_log_marginal_likelihood_and_gradient_match_scikit_learn():
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    from tuners.gp.map_hyper import log_marginal_likelihood

    rng = np.random.default_rng(0)
    x = rng.random((40, 3))
    y = np.sin(5 * x[:, 0]) + x[:, 1]
    y = (y - y.mean()) / y.std()
    theta = np.log([1.3, 0.3, 0.7, 2.0, 0.05])
    gpr = GaussianProcessRegressor(
        ConstantKernel(1.3) * Matern([0.3, 0.7, 2.0], nu=2.5) + WhiteKernel(0.05), optimizer=None, alpha=0.0
    ).fit(x, y)
    ref, ref_g = gpr.log_marginal_likelihood(theta, eval_gradient=True)
    got, g = log_marginal_likelihood(theta, x, y)
    assert got == pytest.approx(ref, rel=1e-9)
    np.testing.assert_allclose(g, ref_g, rtol=1e-7)


def test_map_fit_keeps_every_length_scale_inside_its_bounds():
    from tuners.gp.map_hyper import HyperPrior, fit_map_hyper

    rng = np.random.default_rng(2)
    x = rng.random((60, 3))
    y = np.sin(6 * x[:, 0])  # only the first gain matters
    y = (y - y.mean()) / y.std()
    h = fit_map_hyper(x, y, prior=HyperPrior(length_scale_bounds=(0.01, 4.0)))
    assert np.all(h.length_scale >= 0.01 - 1e-12) and np.all(h.length_scale <= 4.0 + 1e-12)
    assert h.length_scale[0] < 0.5 < h.length_scale[1]  # the relevant gain is the short one
