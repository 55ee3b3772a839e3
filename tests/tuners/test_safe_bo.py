"""The ``safe-bo`` backend: certified asks only, the safe seed first, +inf and crashes as unsafe data, its options.

The synthetic problem has a known safe set: the disc of radius 0.3 about (0.5, 0.5) in the unit
square (safety value ``|u - c|^2 / 0.09 - 1 <= 0``), a cost whose minimum (0.85, 0.85) lies
outside it, and a seed inside. The safety value is smooth (one quadratic, well inside the GP's
reach) and Lipschitz in the L-infinity distance over the square with constant
max |grad|_1 = 2 (0.5 + 0.5) / 0.09 = 22.2, so the backend's Lipschitz rule with ``lipschitz=25``
holds there (a true constant: the deterministic guarantee) and so does its default 250.
"""

from __future__ import annotations

import types
import warnings

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

import tuners
from tuners import SearchSpace, Stage
from tuners.gp.columns import parse_columns
from tuners.gp.posterior import Posterior
from tuners.gp.safe_set import cap_of, expansion_counts, metric_targets

CENTRE, RADIUS = np.array([0.5, 0.5]), 0.3
SEED_POINT = (0.45, 0.55)


def safety_value(u: np.ndarray) -> np.ndarray:
    """<= 0 inside the disc of radius 0.3 about (0.5, 0.5)."""
    return ((np.atleast_2d(u) - CENTRE) ** 2).sum(1) / RADIUS**2 - 1.0


def cost(u: np.ndarray) -> np.ndarray:
    return 0.1 + ((np.atleast_2d(u) - 0.85) ** 2).sum(1)


def fake_context(budget: int = 30, names=("c0<=0",), kinds=("envelope",), safe=SEED_POINT, dim: int = 2):
    """A stand-in for StageContext: a physical box [0, 10]^d, so that the seed is mapped by the space."""
    labels = tuple(f"g{i}" for i in range(dim))
    space = SearchSpace(names=labels, low=(0.0,) * dim, high=(10.0,) * dim)
    return types.SimpleNamespace(
        dim=dim,
        budget=budget,
        observation=np.zeros(18),
        log_reward=False,
        space=space,
        constraint_names=names,
        constraint_kinds=kinds,
        safe_gains=None if safe is None else 10.0 * np.asarray(safe, dtype=float),
    )


def run_synthetic(seed: int, budget: int, **options):
    """Drive safe-bo on the disc problem; the asked points and each ask's certificate."""
    opt = tuners.make_optimizer("safe-bo", context=fake_context(budget), seed=seed, **options)
    points, certs = [], []
    with threadpool_limits(limits=1):
        while len(points) < budget:
            u = opt.ask(budget - len(points))
            assert u.shape == (1, 2)
            certs.append(opt.last_certificate)
            c = cost(u)
            opt.tell(u, c, np.log(c), constraints=safety_value(u)[:, None])
            points.append(u[0])
    return np.array(points), certs, opt


def test_registered_and_constrained():
    assert "safe-bo" in tuners.optimizer_names()
    factory = tuners.optimizer.load_factory("safe-bo")
    assert factory.constrained is True


def test_first_ask_is_the_safe_seed_mapped_by_the_space():
    opt = tuners.make_optimizer("safe-bo", context=fake_context(), seed=0)
    np.testing.assert_allclose(opt.ask(5), [SEED_POINT])


def test_initial_points_are_observed_before_the_seed_is_asked():
    opt = tuners.make_optimizer("safe-bo", context=fake_context(), seed=0)
    x0 = np.array([[0.5, 0.5], [0.52, 0.48]])
    c = cost(x0)
    opt.observe(x0, c, np.log(c), constraints=safety_value(x0)[:, None])
    np.testing.assert_allclose(opt.ask(1), [SEED_POINT])
    assert len(opt._z) == 2


def test_never_outside_the_certified_nor_the_true_safe_set():
    """Over 3 seeds x 20 asks: every ask after the seed certified by the GP (margin <= 0) and truly safe.

    The Lipschitz rule holds with a true constant (see the module docstring), so not one unsafe
    ask is allowed; the run must also move towards the cost's minimum (off the seed).
    """
    unsafe = 0
    for seed in range(3):
        pts, certs, opt = run_synthetic(seed, 20, lipschitz=25.0)
        for i in range(1, len(pts)):
            if certs[i] is None:  # nothing certified: a repeat of an observed safe point
                assert any(np.array_equal(pts[i], pts[j]) and safety_value(pts[j])[0] <= 0 for j in range(i))
            else:
                assert certs[i] <= 0.0
        unsafe += int((safety_value(pts) > 0).sum())
        best = pts[np.argmin(cost(pts))]
        assert np.linalg.norm(best - 0.85) < np.linalg.norm(np.array(SEED_POINT) - 0.85) - 0.1
    assert unsafe == 0


def test_without_geometric_rules_the_gp_alone_stays_safe():
    """The GP certificate alone (no Lipschitz rule, no step limit) on the smooth disc: no unsafe ask in 3 x 25."""
    unsafe = 0
    for seed in range(3):
        pts, certs, _ = run_synthetic(seed, 25, lipschitz=None, max_step=None)
        unsafe += int((safety_value(pts) > 0).sum())
    assert unsafe == 0


@pytest.mark.slow
def test_no_unsafe_ask_over_many_seeds():
    """20 seeds x 30 asks with the defaults (the GP, L = 250 and the step limit all hold here): none unsafe."""
    unsafe = sum(int((safety_value(run_synthetic(seed, 30)[0]) > 0).sum()) for seed in range(20))
    assert unsafe == 0


def test_high_dimension_searches_a_trust_region_and_stays_safe():
    """In 8-D (above ``trust_region_dim``) the asks stay certified and inside a ball of radius 0.4."""
    d = 8
    ctx = fake_context(budget=12, safe=(0.5,) * d, dim=d)
    opt = tuners.make_optimizer("safe-bo", context=ctx, seed=0, lipschitz=50.0)  # max |grad|_1 = 2 * 8 * 0.5 / 0.16
    assert opt.tr is not None
    for _ in range(12):
        u = opt.ask(1)
        g = ((u - 0.5) ** 2).sum(1) / 0.16 - 1.0
        assert g[0] <= 0.0
        assert opt.last_certificate is None or opt.last_certificate <= 0.0
        c = 0.1 + ((u - 0.9) ** 2).sum(1)
        opt.tell(u, c, np.log(c), constraints=g[:, None])


def test_infinite_values_and_crashes_are_unsafe_data():
    cols = parse_columns(("overshoot<=10", "crashed<=0", "overshoot<=50"), ("specification", "envelope", "envelope"), 3)
    over = [c for c in cols if c.metric == "overshoot"]
    values = np.array([[-5.0, 0.0, -45.0], [np.inf, 0.0, np.inf], [np.nan, 0.0, np.nan], [-9.0, 1.0, -49.0]])
    t = metric_targets(over, values, crashed=values[:, 1] > 0)
    assert t[0] == pytest.approx(np.log1p(5.0))
    assert np.all(t[1:] == cap_of(over)) and cap_of(over) == pytest.approx(np.log1p(50.0) + 3.0)
    # and the backend takes them and still asks a point in the cube
    ctx = fake_context(names=("overshoot<=10", "crashed<=0", "overshoot<=50"), kinds=("specification", "envelope", "envelope"))
    opt = tuners.make_optimizer("safe-bo", context=ctx, seed=1)
    u = opt.ask(1)
    opt.tell(u, np.array([1.0]), np.array([0.0]), constraints=np.array([[-2.0, 0.0, -42.0]]))
    x = np.array([[0.9, 0.9], [0.1, 0.9]])
    told = np.array([[np.inf, 0.0, np.inf], [np.nan, 1.0, np.nan]])
    opt.tell(x, np.array([1e9, 1e9]), np.array([20.7, 20.7]), constraints=told)
    u = opt.ask(1)
    assert u.shape == (1, 2) and np.all(np.isfinite(u)) and u.min() >= 0 and u.max() <= 1


def test_the_transform_keeps_the_sign_of_every_constraint():
    rng = np.random.default_rng(0)
    names = ("overshoot<=10", "error_growth<=1", "completion>=1", "c<=0.5", "settling_time<=8")
    cols = parse_columns(names, None, len(names))
    for c in cols:
        v = rng.normal(0.0, 5.0, 500)
        metric = v + c.bound if c.op == "<=" else c.bound - v
        v = v[metric >= 0] if c.log else v  # the magnitudes are never negative
        assert np.array_equal(c.to_model(v) <= c.t_bound, v <= 0)
    assert [c.log for c in cols] == [True, True, False, False, True]


def test_expansion_counts_agree_with_a_refit_posterior():
    """The rank-one optimistic update against a posterior refit with the optimistic observation added."""
    rng = np.random.default_rng(3)
    x = rng.random((6, 2)) * 0.3 + 0.35
    y = safety_value(x) * 0.5 - 0.5
    post = Posterior(x, y, np.array([0.2, 0.25]), 1.0, 1e-4, mean=0.0)
    expanders, outside, beta = rng.random((8, 2)) * 0.6 + 0.2, rng.random((200, 2)), 2.0
    counts = expansion_counts([post], [0.0], expanders, outside, beta)
    for e, n in zip(expanders, counts):
        mu, var = post.predict(e[None, :])
        y_opt = mu - beta * np.sqrt(var)
        refit = Posterior(np.vstack([x, e]), np.append(y, y_opt), post.length_scale, 1.0, 1e-4, mean=0.0)
        m, v = refit.predict(outside)
        assert n == int((m + beta * np.sqrt(v) <= 0.0).sum())
    assert counts.max() > 0


def test_no_safe_point_known_ends_the_stage():
    opt = tuners.make_optimizer("safe-bo", context=fake_context(), seed=0)
    u = opt.ask(1)
    opt.tell(u, cost(u), np.log(cost(u)), constraints=np.array([[1.0]]))
    assert opt.ask(1).shape == (0, 2)


@pytest.mark.parametrize(
    "options, error, match",
    [
        ({"beta": -1.0}, ValueError, "The 'beta' parameter of SafeBO must be"),
        ({"beta": "big"}, TypeError, "The 'beta' parameter of SafeBO must be a real number"),
        ({"delta": 1.0}, ValueError, "The 'delta' parameter of SafeBO must be a float in the range"),
        ({"lipschitz": 0.0}, ValueError, "The 'lipschitz' parameter of SafeBO"),
        ({"max_step": 2.0}, ValueError, "The 'max_step' parameter of SafeBO"),
        ({"safe_seed": (0.5, 1.5)}, ValueError,
         r"The 'safe_seed' parameter of SafeBO must hold finite floats in the range \[0, 1\]"),
        ({"safe_seed": "middle"}, TypeError, "The 'safe_seed' parameter of SafeBO"),
        ({"expand_every": -1}, ValueError, "The 'expand_every' parameter of SafeBO"),
        ({"betta": 2.0}, ValueError, "Did you mean 'beta'"),
    ],
)
def test_options_are_validated(options, error, match):
    with pytest.raises(error, match=match):
        tuners.check_options("safe-bo", options)


def test_a_safe_seed_is_required_and_of_the_right_length():
    with pytest.raises(ValueError, match="SafeBO needs a safe seed"):
        tuners.make_optimizer("safe-bo", context=fake_context(safe=None), seed=0)
    with pytest.raises(ValueError, match="must have 2 coordinates"):
        tuners.make_optimizer("safe-bo", context=fake_context(safe=None), seed=0, safe_seed=(0.1, 0.2, 0.3))
    opt = tuners.make_optimizer("safe-bo", context=fake_context(safe=None), seed=0, safe_seed=(0.2, 0.3))
    np.testing.assert_allclose(opt.ask(1), [[0.2, 0.3]])


def test_beta_from_delta_is_the_union_bound():
    from scipy.stats import norm

    opt = tuners.make_optimizer("safe-bo", context=fake_context(budget=50), seed=0, delta=0.1)
    u = opt.ask(1)
    opt.tell(u, cost(u), np.log(cost(u)), constraints=safety_value(u)[:, None])
    assert norm.sf(opt.beta) * 50 * 1 == pytest.approx(0.1)
    assert tuners.make_optimizer("safe-bo", context=fake_context(), seed=0, beta=2.5).beta == 2.5


def test_runs_through_run_stage_on_a_yaw_stage_from_the_manual_gains():
    stage = Stage(
        name="yaw",
        env_id="UUVStep-yaw",
        env_kwargs={"constraints": ["overshoot <= 10"], "duration_s": 5.0},
        max_evaluations=6,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a short run may meet no specification
        r = tuners.run_stage(stage, "safe-bo", seed=0)
    assert len(r.evaluations) == 6
    np.testing.assert_allclose(r.evaluations[0].gains, [0.04, 0.0, 0.18])  # the manual yaw gains
    assert r.n_unsafe == 0


def _ball_run(seed: int, budget: int, **options):
    """safe-bo in 18-D: the safe set the ball of radius 0.3 about the centre, the cost's minimum at 0.85 outside it.

    The safety value ``|u - c|^2 / 0.09 - 1`` is Lipschitz in the L-infinity distance over the
    cube with constant ``max |grad|_1 = 2 * 18 * 0.5 / 0.09 = 200``, so ``lipschitz=200`` is a true
    constant; at the seed (0.05 from the centre in every coordinate) its margin 0.9 certifies a
    ball of L-infinity radius 0.0045 only, which no trust-region candidate of side 0.2 reaches.
    """
    d = 18
    centre, seed_point = np.full(d, 0.5), np.full(d, 0.45)

    def safety(u):
        return ((np.atleast_2d(u) - centre) ** 2).sum(1) / 0.09 - 1.0

    def f(u):
        return 0.1 + ((np.atleast_2d(u) - 0.85) ** 2).sum(1)

    opt = tuners.make_optimizer("safe-bo", context=fake_context(budget, safe=seed_point, dim=d), seed=seed,
                                lipschitz=200.0, **options)
    pts = []
    with threadpool_limits(limits=1):
        while len(pts) < budget:
            u = opt.ask(1)
            c = f(u)
            opt.tell(u, c, np.log(c), constraints=safety(u)[:, None])
            pts.append(u[0])
    pts = np.array(pts)
    return pts, safety(pts), f(pts)


# seed 0 in the quick subset; seed 1 (another 2-3 s of the same checks) in the full suite
@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow)])
def test_in_18_d_it_leaves_the_seed_along_lines_and_stays_safe(seed):
    """With the trust region alone (``n_lines=0``) every ask after the seed repeats it; the lines move it, safely."""
    pts, safe, f = _ball_run(seed, 40, n_lines=0)
    assert len(np.unique(pts.round(12), axis=0)) == 1  # stuck at the seed: nothing certified
    pts, safe, f = _ball_run(seed, 40)
    assert np.all(safe <= 0.0)
    assert len(np.unique(pts.round(12), axis=0)) > 20
    assert f.min() < f[0] - 0.05  # towards the cost's minimum, inside the ball


def test_line_candidates_lie_on_lines_at_the_geometric_distances():
    from tuners.gp.trust_region import line_candidates

    rng = np.random.default_rng(0)
    anchors = np.array([[0.5] * 18, [0.4] * 18])
    pts = line_candidates(anchors, 6, 5, 1e-3, 0.1, 4.0, rng).reshape(6, 10, 18)
    steps = np.geomspace(1e-3, 0.1, 5)
    for j in range(6):
        delta = pts[j] - anchors[j % 2]
        np.testing.assert_allclose(np.linalg.norm(delta, axis=1), np.concatenate([steps, steps]), rtol=1e-12)
        v = delta[0] / np.linalg.norm(delta[0])  # the first five points go along v, the last five against it
        unit = delta / np.linalg.norm(delta, axis=1, keepdims=True)
        np.testing.assert_allclose(unit, np.vstack([np.tile(v, (5, 1)), np.tile(-v, (5, 1))]), atol=1e-12)
        assert 1 <= np.count_nonzero(v) <= 18
    clipped = line_candidates(np.zeros((1, 3)), 4, 3, 0.1, 2.0, 3.0, rng)
    assert clipped.min() >= 0.0 and clipped.max() <= 1.0


def test_a_lipschitz_constant_per_metric_limits_only_that_metrics_model():
    """``lipschitz={"c0": 25}`` is the float 25 on the disc's one column; a mapping without it leaves the GP alone."""
    a, _, _ = run_synthetic(0, 12, lipschitz=25.0)
    b, _, _ = run_synthetic(0, 12, lipschitz={"c0": 25.0})
    np.testing.assert_array_equal(a, b)
    c, _, _ = run_synthetic(0, 12, lipschitz={"overshoot": 25.0})
    d, _, _ = run_synthetic(0, 12, lipschitz=None)
    np.testing.assert_array_equal(c, d)
    assert not np.array_equal(a, d)


@pytest.mark.parametrize("value, error, match", [
    ({"overshoot": 0.0}, ValueError, r"The \"lipschitz\['overshoot'\]\" parameter of SafeBO"),
    ({1: 2.0}, TypeError, r"The 'lipschitz' parameter of SafeBO must map metric names to floats"),
    ({"overshoot": "big"}, TypeError, r"lipschitz\['overshoot'\]"),
])
def test_a_bad_lipschitz_mapping_names_the_entry(value, error, match):
    with pytest.raises(error, match=match):
        tuners.check_options("safe-bo", {"lipschitz": value})


def test_in_18_d_the_gps_see_the_window_near_the_incumbent_the_newest_and_every_unsafe_point():
    """The window keeps the ``window`` points nearest the incumbent, the ``window_recent`` newest and the unsafe ones."""
    d = 18
    opt = tuners.make_optimizer("safe-bo", context=fake_context(500, safe=np.full(d, 0.45), dim=d), seed=0,
                                window=40, window_recent=5)
    rng = np.random.default_rng(1)
    x = rng.random((200, d))
    r2 = ((x - 0.5) ** 2).sum(1)
    c = (r2 - np.quantile(r2, 0.9))[:, None]  # the farthest tenth unsafe
    unsafe = np.flatnonzero(c[:, 0] > 0)
    assert 0 < len(unsafe) < 40
    opt.tell(x, np.ones(200), np.zeros(200), constraints=c)
    centre = x[17]
    rows = opt._window(centre)
    near = np.argsort(np.abs(x - centre).max(axis=1), kind="stable")[:40]
    assert set(near) | set(unsafe) | set(range(195, 200)) == set(rows)
    low = tuners.make_optimizer("safe-bo", context=fake_context(500), seed=0, window=10)
    u = rng.random((50, 2))
    low.tell(u, np.ones(50), np.zeros(50), constraints=safety_value(u)[:, None])
    np.testing.assert_array_equal(low._window(u[0]), np.arange(50))  # low dimension: every point


def test_in_18_d_a_window_keeps_the_run_safe():
    """The ball run with a window smaller than the run: every ask safe, and it still moves towards the minimum."""
    pts, safe, f = _ball_run(0, 60, window=20, window_recent=5)
    assert np.all(safe <= 0.0)
    assert f.min() < f[0] - 0.05
