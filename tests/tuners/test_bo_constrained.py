"""The constrained path of ``bo`` (tuners.backends.bo with tuners.gp.feasibility).

References are independent of the code: the points the backend asked before it was constrained
(recorded from the code of commit 16f8aa6), the same backend with the constraint path disabled,
the volume of a known feasible region (what random search finds), and finite differences for the
gradient. Measured rates and their margins are given at each test.
"""

from __future__ import annotations

import dataclasses
import math
import time
import types

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

import tuners
from tuners.backends.bo import BO
from tuners.gp.columns import parse_columns
from tuners.gp.feasibility import FeasibilityModel
from tuners.gp.map_hyper import HyperPrior
from tuners.loop import run_stage
from tuners.plans.catalogue import staged_plan

#: The told columns of an attitude stage with the specification ["overshoot <= 10"].
STEP_NAMES = ("overshoot<=10", "crashed<=0", "overshoot<=50", "error_growth<=1")
STEP_KINDS = ("specification", "envelope", "envelope", "envelope")
#: The same stage without a specification: the envelope's columns only.
ENVELOPE_NAMES = ("crashed<=0", "overshoot<=50", "error_growth<=1")


@pytest.fixture(autouse=True)
def _one_blas_thread():
    """As in tuners.loop.run_stage: small matrices, and results independent of the thread count."""
    with threadpool_limits(limits=1):
        yield


def _context(names=STEP_NAMES, kinds=STEP_KINDS, dim: int = 3) -> types.SimpleNamespace:
    return types.SimpleNamespace(
        dim=dim, budget=100, observation=np.zeros(18), log_reward=False, constraint_names=names, constraint_kinds=kinds
    )


def _problem(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cost ``0.1 + |u - 0.8|^2`` (unconstrained minimum at u = 0.8) and told values of :data:`STEP_NAMES`.

    The overshoot is ``100 u0`` (%): ``overshoot <= 10`` holds for u0 <= 0.1 only (10 % of the
    box), the envelope's ``overshoot <= 50`` for u0 <= 0.5.
    """
    cost = 0.1 + ((u - 0.8) ** 2).sum(1)
    over = 100.0 * u[:, 0]
    c = np.column_stack([over - 10.0, np.full(len(u), -0.0), over - 50.0, np.full(len(u), -0.5)])
    return cost, c


def _drive(opt, f, budget: int, told=None):
    """Ask and tell ``budget`` points; ``told(c)`` maps the true values to the told ones (None: as they are)."""
    xs, cs = [], []
    for _ in range(budget):
        u = np.asarray(opt.ask(1))
        cost, c = f(u)
        t = c if told is None else told(c)
        if t is None:
            opt.tell(u, cost, np.log(cost))
        else:
            opt.tell(u, cost, np.log(cost), constraints=t)
        xs.append(u)
        cs.append(c)
    return np.vstack(xs), np.vstack(cs)


# --------------------------------------------------------------------------- unchanged without a specification


#: The first 12 yaw gains (kp, ki, kd) of paper-staged's yaw stage with ``bo``, seed 0, asked by the
#: code before the constraint path (commit 16f8aa6): 8 Sobol points, then 4 GP iterations.
RECORDED_YAW_SEED0 = [
    [1.8542894907295704, 4.6889189491048455, 3.409929908812046],
    [4.844633019529283, 0.5152486218139529, 1.5887155197560787],
    [3.27424805611372, 2.557817939668894, 4.8940559476614],
    [0.026788893155753613, 2.041490850970149, 0.10394105687737465],
    [1.0348136071115732, 3.2730420725420117, 2.478131460957229],
    [2.85160890314728, 1.5215696534141898, 2.5220023980364203],
    [4.017272060737014, 4.168941713869572, 0.8377557201310992],
    [2.0962648885324597, 1.230528773739934, 4.1630265628919005],
    [0.6466873397769988, 3.7518138385154094, 2.9827061729858078],
    [1.2703927541181543, 3.080087695144829, 2.4551624781046217],
    [1.3945676777010716, 0.0, 0.9997756415672542],
    [1.3987289735647523, 0.0, 0.0],
]


def _yaw(n: int, **kwargs):
    st = {s.name: s for s in staged_plan().stages}["yaw"]
    return dataclasses.replace(st, max_evaluations=n, cost_threshold=None, **kwargs)


def test_no_specification_asks_the_recorded_points():
    """The 8 design points bit for bit; the 4 GP iterations on OpenBLAS's Haswell kernels only.

    The GP's choices depend on the BLAS kernel's rounding (README, Reproducibility), so on other
    kernels the iterations are left to the next test, which compares with the path disabled in
    the same process.
    """
    r = run_stage(_yaw(12), "bo", seed=0)
    got = np.array([e.gains for e in r.evaluations])
    np.testing.assert_allclose(got[:8], RECORDED_YAW_SEED0[:8], rtol=0, atol=1e-9)
    if _blas_kernels() == {"Haswell"}:
        np.testing.assert_allclose(got[8:], RECORDED_YAW_SEED0[8:], rtol=0, atol=1e-9)


def _blas_kernels() -> set:
    from tuners.provenance import blas_info

    return {p["architecture"] for p in blas_info() if p["user_api"] == "blas"}


class _Plain(BO):
    """``bo`` with the constraint path disabled: the loop tells it the cost alone."""

    constrained = False


def test_no_specification_same_points_as_with_the_path_disabled():
    """The envelope's columns are told on a stage without a specification; bo ignores them."""
    tuners.register_optimizer("bo-plain-test", _Plain, overwrite=True)
    a = run_stage(_yaw(20), "bo", seed=3)
    b = run_stage(_yaw(20), "bo-plain-test", seed=3)
    assert [e.gains for e in a.evaluations] == [e.gains for e in b.evaluations]


def test_envelope_columns_alone_change_nothing():
    """Told envelope values (even unsafe ones) without a specification: the same points as told none."""
    plain = BO(context=_context((), ()), seed=5)
    env = BO(context=_context(ENVELOPE_NAMES, ("envelope",) * 3), seed=5)
    for _ in range(14):
        u1, u2 = plain.ask(1), env.ask(1)
        np.testing.assert_array_equal(u1, u2)
        cost, c = _problem(u1)
        plain.tell(u1, cost, np.log(cost))
        env.tell(u2, cost, np.log(cost), constraints=c[:, 1:])


# --------------------------------------------------------------------------- the constraint binds


def test_binding_constraint_changes_the_choices_and_keeps_them_feasible():
    """Told the values, bo asks mostly feasible points; told that everything is met, it does not.

    After the 8 Sobol points, 20 iterations. Measured (seeds 0, 1, 2): 16, 14 and 17 of the 20
    constrained points with u0 <= 0.1 (the feasible 10 % of the box; the others probe its edge),
    0, 1 and 1 of the 20 others; best feasible cost 0.601, 0.633, 0.603 (optimum 0.59). The bars,
    12 and 6 of 20 and 0.64, are the margins.
    """
    met = lambda c: np.full_like(c, -1.0)  # noqa: E731
    xc, cc = _drive(BO(context=_context(), seed=0), _problem, 28)
    xu, _ = _drive(BO(context=_context(), seed=0), _problem, 28, told=met)
    np.testing.assert_array_equal(xc[:8], xu[:8])  # the same design (no safe gains in this context)
    assert not np.allclose(xc[8:], xu[8:])
    assert int((cc[8:, 0] <= 0).sum()) >= 12
    assert int((xu[8:, 0] <= 0.1).sum()) <= 6
    # the best feasible cost approaches the constrained optimum (u0 = 0.1, u1 = u2 = 0.8): 0.59
    feasible = cc[:, 0] <= 0
    best = (0.1 + ((xc[feasible] - 0.8) ** 2).sum(1)).min()
    assert best < 0.59 + 0.05


def test_feasibility_first_when_nothing_is_feasible():
    """With no feasible point yet, the next point is the one most likely feasible, not the best EI."""
    opt = BO(context=_context(), seed=1)
    x = np.array([[0.9, 0.5, 0.5], [0.7, 0.2, 0.9], [0.5, 0.9, 0.1], [0.8, 0.8, 0.8], [0.6, 0.4, 0.3],
                  [0.95, 0.1, 0.6], [0.75, 0.6, 0.2], [0.55, 0.3, 0.7]])
    cost, c = _problem(x)
    opt.tell(x, cost, np.log(cost), constraints=c)
    u = opt.ask(1)[0]
    assert u[0] < 0.55  # towards less overshoot (every told u0 >= 0.5; EI alone would stay near 0.8)


def _problem_10d(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_problem` in 10-D with the overshoot ``100 u0 / 3``: feasible for u0 <= 0.3."""
    cost, c = _problem(u)
    over = 100.0 * u[:, 0] / 3.0
    c[:, 0], c[:, 2] = over - 10.0, over - 50.0
    return cost, c


def test_trust_region_is_centred_on_the_best_feasible_point():
    """In high dimension (trust region on), the region follows the best feasible point.

    12 Sobol points, then 16 iterations. Measured at 24 iterations (seeds 0, 1, 2): 24, 24 and 24
    of the constrained points feasible (u0 <= 0.3, 30 % of the box), 0, 3 and 3 of those told that
    everything is met. Bars (12 and 6 of 16) are the margins.
    """
    ctx = _context(dim=10)
    met = lambda c: np.full_like(c, -1.0)  # noqa: E731
    _, cc = _drive(BO(context=ctx, seed=0, trust_region="on"), _problem_10d, 28)
    _, cu = _drive(BO(context=ctx, seed=0, trust_region="on"), _problem_10d, 28, told=met)
    assert int((cc[12:, 0] <= 0).sum()) >= 12
    assert int((cu[12:, 0] <= 0).sum()) <= 6


# --------------------------------------------------------------------------- values and errors


def test_infinite_and_nan_values_are_handled():
    names = ("settling_time<=8",) + ENVELOPE_NAMES
    kinds = ("specification",) + ("envelope",) * 3
    opt = BO(context=_context(names, kinds), seed=2)
    for i in range(12):
        u = opt.ask(1)
        assert u.shape == (1, 3) and np.all(np.isfinite(u)) and u.min() >= 0 and u.max() <= 1
        cost = np.array([1.0 + float(u.sum())])
        settle = math.inf if u[0, 0] > 0.5 else 6.0 + u[0, 1]
        c = np.array([[settle - 8.0, 0.0, math.inf if i % 3 == 0 else -10.0, math.nan if i == 5 else -0.5]])
        opt.tell(u, cost, np.log(cost), constraints=c)


def test_told_none_on_a_specification_stage_is_refused():
    opt = BO(context=_context(), seed=0)
    u = opt.ask(1)
    with pytest.raises(ValueError, match="'constraints' parameter of BO.tell"):
        opt.tell(u, np.ones(1), np.zeros(1))


def test_observe_passes_the_values_on():
    a, b = BO(context=_context(), seed=4), BO(context=_context(), seed=4)
    x = np.random.default_rng(0).random((10, 3))
    cost, c = _problem(x)
    a.observe(x, cost, np.log(cost), constraints=c)
    b.tell(x, cost, np.log(cost), constraints=c)
    np.testing.assert_array_equal(a.ask(1), b.ask(1))


@pytest.mark.parametrize(
    "options, error",
    [({"safe_probability": 1.0}, ValueError), ({"safe_probability": "high"}, TypeError),
     ({"envelope_weight": -1.0}, ValueError), ({"feasibility_first": 1}, TypeError), ({"safe_start": "yes"}, TypeError)],
)
def test_options_are_checked(options, error):
    with pytest.raises(error, match="parameter of BO"):
        BO.Options(**options)


def test_log_pof_gradient_matches_finite_differences():
    rng = np.random.default_rng(0)
    x = rng.random((25, 3))
    _, c = _problem(x)
    c[:, 3] = x[:, 1] - 0.6  # error growth varies too
    model = FeasibilityModel(parse_columns(STEP_NAMES, STEP_KINDS), HyperPrior(length_scale_bounds=(0.01, 2.0)))
    model.fit(x, c, refit=True)
    w = {"specification": 1.0, "envelope": 0.5}
    u = np.array([0.2, 0.4, 0.6])
    f, g = model.log_pof_grad(u, w)
    assert f == pytest.approx(float(model.log_pof(u[None], w)[0]), abs=1e-9)
    h = 1e-6
    fd = [(model.log_pof((u + h * e)[None], w)[0] - model.log_pof((u - h * e)[None], w)[0]) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(g, fd, rtol=1e-4, atol=1e-6)


# --------------------------------------------------------------------------- rates over seeds


def _ball(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Feasible in the ball of radius 0.15 about (0.7, 0.3, 0.5) (1.41 % of the box): the told
    ``overshoot <= 10`` is ``10 + 100 (r - 0.15)``; the cost favours the far corner (0, 1, 1)."""
    r = np.linalg.norm(u - np.array([0.7, 0.3, 0.5]), axis=1)
    over = np.maximum(10.0 + 100.0 * (r - 0.15), 0.0)
    c = np.column_stack([over - 10.0, np.zeros(len(u)), over - 50.0, np.full(len(u), -0.5)])
    return 1.0 + ((u - np.array([0.0, 1.0, 1.0])) ** 2).sum(1), c


@pytest.mark.slow
def test_finds_a_small_feasible_region_within_30_evaluations():
    """Random search finds the 1.41 % region in 30 evaluations with probability 1 - 0.9859^30 = 35 %.

    Measured: bo found it in 20 of 20 seeds (0-19), its first feasible evaluation at the median
    14.5th (6th to 27th). The bar, 17 of 20, is the margin (random search: 7 of 20 expected, P(>= 17) < 1e-5).
    """
    found = 0
    for seed in range(20):
        _, c = _drive(BO(context=_context(), seed=seed), _ball, 30)
        found += bool((c[:, 0] <= 0).any())
    assert found >= 17


@pytest.mark.slow
def test_yaw_with_a_specification_finds_a_feasible_point_early():
    """The yaw stage with ["overshoot <= 10"] (paper box; 2.8 % of it inside the envelope, docs/constraints.md).

    Measured (seeds 0-9, 200 evaluations, benchmarks.studies.spec_stages): the first feasible
    evaluation at the 9th or 10th in every seed. Bar: within 20 in each of seeds 0-4.
    """
    stage = _yaw(20, env_kwargs={"constraints": ["overshoot <= 10"]})
    for seed in range(5):
        r = run_stage(stage, "bo", seed=seed)
        assert r.first_feasible is not None and r.first_feasible < 20


@pytest.mark.slow
def test_overhead_per_iteration_is_reported(capsys):
    """Report only: the time of an iteration with the constraint path and without a specification (no bound asserted)."""
    times = {}
    for label, context in (("constrained", _context()), ("unconstrained", _context((), ()))):
        opt = BO(context=context, seed=0)
        told = None if label == "constrained" else (lambda c: None)
        _drive(opt, _problem, 30, told=told)
        t0 = time.perf_counter()
        _drive(opt, _problem, 20, told=told)
        times[label] = (time.perf_counter() - t0) / 20
    with capsys.disabled():
        print(f"\nbo iteration at n = 30-50: constrained {1e3 * times['constrained']:.1f} ms, "
              f"without a specification {1e3 * times['unconstrained']:.1f} ms")
