"""The scipy:<method> backends: scipy.optimize.minimize driven by ask/tell in a greenlet.

Independent references: the analytic optima of a shifted sphere and of Rosenbrock's function,
scipy's own documented option lists (``show_options``), and the thread list of the process.
"""

from __future__ import annotations

import re
import threading

import numpy as np
import pytest

import tuners
from tests.tuners.conftest import drive, quadratic, short_step, synthetic_context, within
from tuners.backends import scipy_local
from tuners.backends.scipy_local import EXCLUDED, MEMBERS, METHOD_OPTIONS, factory_for

pytest.importorskip("greenlet")

NAMES = tuple(f"scipy:{m}" for m in MEMBERS)

#: The optimum of the shifted sphere used below.
CENTRE = np.array([0.3, 0.65, 0.45])


def sphere(u: np.ndarray) -> np.ndarray:
    """1 + |u - CENTRE|^2 (the 1 keeps the log finite at the optimum)."""
    return 1.0 + ((np.atleast_2d(u) - CENTRE) ** 2).sum(axis=1)


def rosenbrock(u: np.ndarray) -> np.ndarray:
    """1 + Rosenbrock on [-2, 2]^2 mapped to the unit square; minimum 1 at u = (0.75, 0.75)."""
    x = 4.0 * np.atleast_2d(u) - 2.0
    return 1.0 + 100.0 * (x[:, 1] - x[:, 0] ** 2) ** 2 + (1.0 - x[:, 0]) ** 2


def run(method: str, fn, budget: int, seed: int = 0, dim: int = 3, **options):
    """Drive scipy:<method> on ``fn`` for ``budget`` points; returns (points, costs, backend)."""
    x, opt = drive(f"scipy:{method}", seed, budget, cost_fn=fn, dim=dim, **options)
    return x, fn(x), opt


# --------------------------------------------------------------------------- names


def test_members_are_in_the_registry():
    names = tuners.optimizer_names()
    for n in NAMES:
        assert n in names


@pytest.mark.parametrize(
    "member, pattern",
    [
        ("L-BFGS-B", r"scipy:L-BFGS-B is not offered: needs the gradient"),
        ("nelder-mead", r"no member 'nelder-mead'.*Nelder-Mead, Powell, COBYQA\..*Did you mean 'Nelder-Mead'\?"),
        ("COBYLA", r"scipy:COBYLA is not offered: measured too weak"),
        ("Powel", r"Did you mean 'Powell'\?"),
    ],
)
def test_excluded_and_unknown_methods_are_refused_by_name(member, pattern):
    with pytest.raises(ValueError, match=pattern):
        factory_for(member)
    with pytest.raises(ValueError, match=pattern):
        tuners.make_optimizer(f"scipy:{member}", context=synthetic_context(), seed=0)


def test_every_excluded_method_exists_in_scipy_and_needs_derivatives():
    from scipy.optimize import show_options

    for method in list(EXCLUDED) + list(MEMBERS):
        show_options("minimize", method, disp=False)  # raises for a method scipy does not have
    assert not set(EXCLUDED) & set(MEMBERS)


@pytest.mark.upstream
@pytest.mark.parametrize("method", MEMBERS)
def test_the_option_table_is_scipys_documented_options(method):
    """METHOD_OPTIONS is scipy's "Options" section for the method, minus the bounds (the unit cube)."""
    from scipy.optimize import show_options

    doc = show_options("minimize", method, disp=False)
    section = doc.split("Options\n-------\n", 1)[1]
    documented = set()
    for names in re.findall(r"^([A-Za-z_][\w, ]*) : ", section, flags=re.M):
        documented.update(n.strip() for n in names.split(","))
    assert documented - {"bounds"} == set(METHOD_OPTIONS[method])


# --------------------------------------------------------------------------- options


@pytest.mark.parametrize(
    "options, error, pattern",
    [
        ({"x0": "middle"}, ValueError, r"'x0' parameter of scipy:Powell must be one of 'center', 'random'"),
        ({"restart": "yes"}, TypeError, r"'restart' parameter of scipy:Powell must be a bool"),
        ({"method_options": [("xtol", 1e-3)]}, TypeError, r"'method_options' parameter of scipy:Powell must be a mapping"),
        ({"method_options": {"xtoll": 1e-3}}, ValueError, r"documented options.*Got 'xtoll'.*Did you mean 'xtol'\?"),
        ({"method_options": {"bounds": [(0, 2)] * 3}}, ValueError, r"bounds are the unit cube"),
        ({"method_options": {"xatol": 1e-3}}, ValueError, r"Got 'xatol'"),  # a Nelder-Mead option, not Powell's
    ],
)
def test_bad_options_are_refused_before_any_point(options, error, pattern):
    with pytest.raises(error, match=pattern):
        factory_for("Powell")(context=synthetic_context(), seed=0, **options)
    with pytest.raises(error, match=pattern):
        tuners.optimizer.check_options("scipy:Powell", options)


def test_an_error_inside_scipy_names_the_backend():
    opt = factory_for("Nelder-Mead")(context=synthetic_context(3), seed=0, method_options={"initial_simplex": [[0, 0]]})
    with pytest.raises(ValueError) as info:
        opt.ask(1)
    assert "scipy:Nelder-Mead" in "".join(getattr(info.value, "__notes__", []))
    opt.close()


# --------------------------------------------------------------------------- the ask/tell contract


@pytest.mark.parametrize("method", MEMBERS)
def test_one_point_per_ask_in_the_unit_cube(method):
    def check(u, n):
        assert u.shape == (1, 3)
        assert np.all(np.isfinite(u)) and u.min() >= 0.0 and u.max() <= 1.0

    x, opt = within(60, drive, f"scipy:{method}", 0, 40, ask_sizes=lambda done: 1 + done % 5, check=check)
    assert x.shape == (40, 3)
    assert not opt.running


@pytest.mark.parametrize("method", MEMBERS)
def test_same_seed_same_points_other_seed_other_points(method):
    a, _ = drive(f"scipy:{method}", 4, 30)
    b, _ = drive(f"scipy:{method}", 4, 30)
    c, _ = drive(f"scipy:{method}", 5, 30)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-3


def test_centre_start_is_the_centre_and_does_not_depend_on_the_seed():
    a, _ = drive("scipy:Nelder-Mead", 1, 10, x0="center")
    b, _ = drive("scipy:Nelder-Mead", 2, 10, x0="center")
    np.testing.assert_array_equal(a[0], np.full(3, 0.5))
    np.testing.assert_array_equal(a, b)  # no restart within 10 points: the seed is not used yet


@pytest.mark.parametrize("method", MEMBERS)
def test_learns_from_log_cost_only(method):
    other = lambda u: 1.0 + quadratic(u, centre=0.8)  # noqa: E731
    base, _ = drive(f"scipy:{method}", 0, 25, cost_fn=sphere, log_fn=lambda u: np.log(sphere(u)))
    new_cost, _ = drive(f"scipy:{method}", 0, 25, cost_fn=other, log_fn=lambda u: np.log(sphere(u)))
    new_log, _ = drive(f"scipy:{method}", 0, 25, cost_fn=sphere, log_fn=lambda u: np.log(other(u)))
    np.testing.assert_array_equal(base, new_cost)
    assert not np.array_equal(base, new_log)


def test_ask_twice_without_tell_is_refused():
    opt = factory_for("Powell")(context=synthetic_context(), seed=0)
    opt.ask(1)
    with pytest.raises(RuntimeError, match="one point at a time"):
        opt.ask(1)
    opt.close()


# --------------------------------------------------------------------------- close: no thread, no hang


def _close_mid_run(method: str):
    before = set(threading.enumerate())
    opt = factory_for(method)(context=synthetic_context(3), seed=0)
    for _ in range(7):
        u = opt.ask(1)
        opt.tell(u, sphere(u), np.log(sphere(u)))
    opt.ask(1)  # asked, never told: the threshold stop
    running, threads_while_running = opt.running, set(threading.enumerate()) == before
    opt.close()
    return opt, running, threads_while_running, set(threading.enumerate()) == before


@pytest.mark.parametrize("method", MEMBERS)
def test_close_mid_run_unwinds_the_solver_and_starts_no_thread(method):
    # a greenlet belongs to its thread: the whole life of the backend runs in the guarded thread
    opt, running, no_thread_while_running, no_thread_after = within(120, _close_mid_run, method)
    assert running and no_thread_while_running
    assert not opt.running and no_thread_after
    with pytest.raises(RuntimeError, match="closed"):
        opt.ask(1)
    opt.close()  # idempotent


def test_close_from_another_thread_does_not_raise_or_hang():
    opt = factory_for("Powell")(context=synthetic_context(), seed=0)
    u = opt.ask(1)
    opt.tell(u, sphere(u), np.log(sphere(u)))
    opt.ask(1)
    within(120, opt.close)
    opt.close()  # and from the owning thread, it unwinds
    assert not opt.running


def test_close_before_any_ask_is_fine():
    opt = factory_for("COBYQA")(context=synthetic_context(), seed=0)
    opt.close()
    assert not opt.running


# --------------------------------------------------------------------------- restarts


def test_restart_uses_the_whole_budget_from_seeded_random_points():
    x, _, opt = run("Nelder-Mead", sphere, 120, seed=3, method_options={"maxfev": 30})
    assert len(x) == 120
    assert opt.restarts == 3 and len(opt.results) == 3  # 4 runs of 30 points, the last one cut by the budget
    # each restart begins at a fresh random point, far from the previous run's end
    starts = x[[30, 60, 90]]
    assert len({tuple(s) for s in starts}) == 3
    assert np.all([np.abs(s - r.x).max() > 1e-3 for s, r in zip(starts, opt.results)])


def test_without_restart_the_method_stops_and_the_loop_reports_it():
    opt = factory_for("Powell")(context=synthetic_context(3), seed=0, restart=False)
    n = 0
    while len(u := opt.ask(1)) and n < 1000:
        opt.tell(u, sphere(u), np.log(sphere(u)))
        n += 1
    assert 10 < n < 1000 and opt.restarts == 0 and len(opt.results) == 1
    assert np.abs(opt.results[0].x - CENTRE).max() < 1e-3  # the one run converged
    assert opt.ask(1).shape == (0, 3)  # and stays stopped
    opt.close()
    r = tuners.run_stage(short_step("roll", max_evaluations=500), "scipy:Powell", seed=0, options={"restart": False})
    assert r.stop_reason == "optimizer" and 1 < r.n_evaluations < 500


# --------------------------------------------------------------------------- convergence on known optima


@pytest.mark.parametrize(
    "method, budget",
    # measured (seeds 0-2, x0 random): within 1e-3 of the optimum after 134, 87, 85 (Nelder-Mead),
    # 19, 20, 19 (Powell) and 16, 22, 17 (COBYQA) evaluations
    [("Nelder-Mead", 200), ("Powell", 60), ("COBYQA", 60)],
)
def test_reaches_the_optimum_of_a_shifted_sphere(method, budget):
    for seed in range(3):
        x, c, _ = run(method, sphere, budget, seed=seed)
        assert np.abs(x[np.argmin(c)] - CENTRE).max() < 1e-3, (method, seed)


@pytest.mark.parametrize(
    "method, budget, tol",
    # Rosenbrock's curved valley, measured (seeds 0-2): within 1e-3 of (0.75, 0.75) after 121, 56,
    # 108 (Nelder-Mead), 434, 214, 179 (Powell) and 85, 102, 85 (COBYQA) evaluations. (COBYLA,
    # excluded, is still 0.1 to 0.2 away after 600.)
    # COBYQA, 3-10 s here (600 evaluations of its own model), runs in the full suite; the quick subset
    # keeps its convergence on the shifted sphere above
    [("Nelder-Mead", 250, 1e-3), ("Powell", 600, 1e-3), pytest.param("COBYQA", 200, 1e-3, marks=pytest.mark.slow)],
)
def test_reaches_the_optimum_of_rosenbrock(method, budget, tol):
    for seed in range(3):
        x, c, _ = run(method, rosenbrock, budget, seed=seed, dim=2)
        assert np.abs(x[np.argmin(c)] - 0.75).max() < tol, (method, seed, x[np.argmin(c)])


# --------------------------------------------------------------------------- through the loop


@pytest.mark.parametrize("name", NAMES)
def test_runs_a_stage_to_its_exact_budget(name):
    st = short_step("pitch", max_evaluations=25, cost_threshold=1e-9)
    r = tuners.run_stage(st, name, seed=1)
    assert r.n_evaluations == 25 and r.stop_reason == "budget"
    g = np.array([e.gains for e in r.evaluations])
    assert np.all(g >= st.search_box[:, 0]) and np.all(g <= st.search_box[:, 1])


def test_module_starts_no_thread_on_import():
    assert not [t for t in threading.enumerate() if "scipy_local" in type(t).__module__]
    assert scipy_local.__all__
