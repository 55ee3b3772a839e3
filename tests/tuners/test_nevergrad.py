"""The nevergrad:<Name> backends: Nevergrad's ask/tell optimisers over the unit cube.

Every call into nevergrad runs in a subprocess with a hard timeout (nevergrad's recaster threads
can deadlock the interpreter), one subprocess per member doing all of that member's checks.

Independent references: uniform random search on the same problems and seeds (the baseline each
member must beat), the analytic optima of a shifted sphere (3-D) and a rotated ellipsoid (18-D),
and the thread list of the process.

The probe that sorted nevergrad's registry into MEMBERS and EXCLUDED is :func:`probe` below; run
it again after a nevergrad, numpy or scipy upgrade::

    python -m tests.tuners.test_nevergrad probe OnePlusOne NGOpt Cobyla ...
    python -m tests.tuners.test_nevergrad measure        # the improvement figures of every member
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from tuners.backends.nevergrad_backend import EXCLUDED, MEMBERS, factory_for

ROOT = Path(__file__).resolve().parents[2]

#: Problems of the improvement check: (dimension, budget). Seeds 0, 1, 2.
PROBLEMS = ((3, 100), (18, 150))
SEEDS = (0, 1, 2)


# --------------------------------------------------------------------------- problems


def optimum(d: int) -> np.ndarray:
    """The minimiser of the test problem in d dimensions (inside the cube, off its centre)."""
    return 0.2 + 0.55 * np.linspace(0.0, 1.0, d) ** 1.5


def problem(u: np.ndarray) -> np.ndarray:
    """f(u) >= 0, zero at optimum(d): a shifted sphere in 3-D, a rotated ellipsoid (condition 1e3) otherwise."""
    u = np.atleast_2d(u)
    d = u.shape[1]
    z = u - optimum(d)
    if d <= 3:
        return (z**2).sum(axis=1)
    q, _ = np.linalg.qr(np.random.default_rng(12345).standard_normal((d, d)))
    w = 10.0 ** (3.0 * np.arange(d) / (d - 1))
    return ((z @ q) ** 2 * w).sum(axis=1)


def random_best(d: int, budget: int, seed: int) -> float:
    """Best value of uniform random search at the same budget and seed."""
    return float(problem(np.random.default_rng(seed).random((budget, d))).min())


# --------------------------------------------------------------------------- in the subprocess


def _drive(name: str, d: int, budget: int, seed: int, num_workers: int = 1, ask_sizes=(1,)) -> tuple[np.ndarray, list]:
    """Asked points (budget, d) of nevergrad:<name> on ``problem``, and the size of each ask."""
    import types

    ctx = types.SimpleNamespace(dim=d, budget=budget)
    opt = factory_for(name)(context=ctx, seed=seed, num_workers=num_workers)
    pts, shapes = [], []
    try:
        while len(pts) < budget:
            n = min(ask_sizes[len(shapes) % len(ask_sizes)], budget - len(pts))
            u = opt.ask(n)
            shapes.append((n, *u.shape))
            c = problem(u)
            opt.tell(u, c, np.log(c + 1e-300))
            pts.extend(u)
    finally:
        opt.close()
    return np.array(pts), shapes


def member_report(name: str) -> dict:
    """Everything the tests check about one member, as plain data (runs in a subprocess)."""
    import threading

    before = {t.ident for t in threading.enumerate()}
    out: dict = {"name": name}
    # contract: shapes, bounds; sequential and batch (num_workers=4) asks
    x1, s1 = _drive(name, 3, 20, 7)
    x4, s4 = _drive(name, 3, 20, 7, num_workers=4, ask_sizes=(10, 3, 1, 100))
    out["shapes_seq"] = s1
    out["shapes_batch"] = s4
    out["in_cube"] = bool(all(np.all((x >= 0) & (x <= 1) & np.isfinite(x)) for x in (x1, x4)))
    # seeded reproducibility
    a, _ = _drive(name, 3, 20, 11)
    b, _ = _drive(name, 3, 20, 11)
    c, _ = _drive(name, 3, 20, 12)
    out["same_seed_same_points"] = bool(np.array_equal(a, b))
    out["other_seed_max_diff"] = float(np.abs(a - c).max())
    # improvement over random search at equal budgets
    out["best"] = {}
    for d, budget in PROBLEMS:
        out["best"][str(d)] = [float(problem(_drive(name, d, budget, s)[0]).min()) for s in SEEDS]
    out["new_threads"] = [t.name for t in threading.enumerate() if t.ident not in before and t.is_alive()]
    return out


def probe_one(name: str, d: int, budget: int, num_workers: int) -> dict:
    """Run nevergrad's own ``registry[name]`` by ask/tell (not through the backend); report what happened."""
    import threading
    import time
    import warnings

    import nevergrad as ng

    before = {t.ident for t in threading.enumerate()}
    out: dict = {"name": name, "d": d, "budget": budget, "num_workers": num_workers}
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            param = ng.p.Array(shape=(d,), lower=0.0, upper=1.0)
            param.random_state = np.random.RandomState(0)
            opt = ng.optimizers.registry[name](parametrization=param, budget=budget, num_workers=num_workers)
            done = 0
            while done < budget:
                cands = [opt.ask() for _ in range(min(num_workers, budget - done))]
                for cand in cands:
                    opt.tell(cand, float(np.log(problem(np.asarray(cand.value))[0] + 1e-12)))
                done += len(cands)
        out["ok"] = True
    except Exception as exc:
        out["ok"] = False
        out["error"] = f"{type(exc).__name__}: {exc}"[:300]
    out["seconds"] = round(time.perf_counter() - t0, 2)
    out["threads"] = [t.name for t in threading.enumerate() if t.ident not in before and t.is_alive()]
    return out


# --------------------------------------------------------------------------- the parent side


def in_subprocess(call: str, timeout: float) -> dict:
    """Evaluate ``call`` (an expression of this module) in a fresh interpreter; its JSON result.

    The child leaves with ``os._exit`` so that a leaked non-daemon thread cannot keep it alive,
    and it is killed after ``timeout`` seconds.
    """
    code = (
        "import json, os, sys\n"
        "import tests.tuners.test_nevergrad as T\n"
        f"r = eval({call!r}, vars(T))\n"
        "sys.stdout.write('RESULT ' + json.dumps(r) + '\\n'); sys.stdout.flush(); os._exit(0)\n"
    )
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    try:
        proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"timeout": timeout}
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if not lines:
        return {"crash": proc.returncode, "stderr": proc.stderr[-2000:]}
    return json.loads(lines[-1][len("RESULT ") :])


def probe(names, configs=((3, 50, 1), (3, 300, 1), (18, 50, 1), (18, 300, 1), (18, 300, 4)), timeout=60.0):
    """Probe registry names in subprocesses (2 at a time) with a hard timeout; yields one report per run."""
    jobs = [(n, c) for n in names for c in configs]
    with ThreadPoolExecutor(2) as pool:
        yield from pool.map(
            lambda job: {**in_subprocess(f"probe_one({job[0]!r}, {job[1][0]}, {job[1][1]}, {job[1][2]})", timeout), "job": job},
            jobs,
        )


@pytest.fixture(scope="module")
def reports() -> dict[str, dict]:
    """member -> member_report, computed once, 2 subprocesses at a time.

    Each has 600 s at most: a guard against a hang (a member takes a few seconds on a quiet machine),
    generous enough that a machine busy with other work does not fail the test.
    """
    pytest.importorskip("nevergrad")
    with ThreadPoolExecutor(2) as pool:
        out = pool.map(lambda m: in_subprocess(f"member_report({m!r})", 600.0), MEMBERS)
        return dict(zip(MEMBERS, out))


def _report(reports: dict, member: str) -> dict:
    r = reports[member]
    if "timeout" in r or "crash" in r:
        pytest.fail(f"nevergrad:{member} did not complete its checks: {r}")
    return r


# --------------------------------------------------------------------------- names (no nevergrad call)


def test_members_and_exclusions_are_disjoint_and_in_the_registry():
    import tuners

    assert len(set(MEMBERS)) == len(MEMBERS) >= 10
    assert not set(MEMBERS) & set(EXCLUDED)
    assert {"OnePlusOne", "TwoPointsDE", "DE", "PSO", "DiagonalCMA"} <= set(MEMBERS)
    names = tuners.optimizer_names()
    assert all(f"nevergrad:{m}" in names for m in MEMBERS)


def test_every_name_is_a_name_of_nevergrads_registry():
    ng = pytest.importorskip("nevergrad")
    unknown = [n for n in list(MEMBERS) + list(EXCLUDED) if n not in ng.optimizers.registry]
    assert not unknown


@pytest.mark.parametrize("name", sorted(EXCLUDED))
def test_every_excluded_name_fails_fast_with_a_named_error(name):
    import tuners

    with pytest.raises(ValueError, match=rf"nevergrad:{name} is excluded: .+") as info:
        factory_for(name)
    assert EXCLUDED[name] in str(info.value)
    with pytest.raises(ValueError, match=rf"nevergrad:{name} is excluded"):
        tuners.make_optimizer(f"nevergrad:{name}", context=None, seed=0)


def test_an_unknown_name_gets_the_members_and_a_suggestion():
    with pytest.raises(ValueError, match=r"nevergrad:TwoPointDE is not a member.*OnePlusOne.*Did you mean 'TwoPointsDE'\?"):
        factory_for("TwoPointDE")


@pytest.mark.parametrize(
    "options, error, pattern",
    [
        ({"num_workers": 0}, ValueError, r"'num_workers' parameter of nevergrad:TwoPointsDE must be an int in the range \[1"),
        ({"num_workers": "4"}, TypeError, r"'num_workers' parameter of nevergrad:TwoPointsDE must be an int"),
        ({"optimizer_options": 3}, TypeError, r"'optimizer_options' parameter of nevergrad:TwoPointsDE must be a mapping"),
        ({"optimizer_options": {"popsiz": 10}}, ValueError, r"parameters of its family.*Got 'popsiz'.*Did you mean 'popsize'\?"),
        (
            {"optimizer_options": {"popsize": "big"}},
            ValueError,
            r"optimizer_options' parameter of nevergrad:TwoPointsDE was refused by nevergrad",
        ),
        (
            {"optimizer_options": {"F1": "x"}},
            TypeError,
            r"'F1' option of nevergrad:TwoPointsDE \(optimizer_options\) must be a real number",
        ),
    ],
)
def test_bad_options_are_refused_by_name(options, error, pattern):
    pytest.importorskip("nevergrad")
    import tuners

    with pytest.raises(error, match=pattern):
        tuners.optimizer.check_options("nevergrad:TwoPointsDE", options)


def test_options_of_a_plain_class_must_be_empty():
    pytest.importorskip("nevergrad")
    import tuners

    with pytest.raises(ValueError, match=r"nevergrad:CMA must be empty: CMA is a plain nevergrad class"):
        tuners.optimizer.check_options("nevergrad:CMA", {"optimizer_options": {"popsize": 10}})


# --------------------------------------------------------------------------- every member, in subprocesses


@pytest.mark.slow
@pytest.mark.parametrize("member", MEMBERS)
def test_member_contract(reports, member):
    r = _report(reports, member)
    assert r["in_cube"]
    assert all(k == 1 and dim == 3 for _, k, dim in r["shapes_seq"])  # one point per ask by default
    # num_workers=4: min(n, 4) points per ask (the last ask is cut by the budget)
    assert all(k == min(n, 4) and dim == 3 for n, k, dim in r["shapes_batch"]), r["shapes_batch"]
    assert r["same_seed_same_points"]
    assert r["other_seed_max_diff"] > 1e-3
    assert r["new_threads"] == []


#: Members that, measured, do not beat uniform random search on a problem (documented, not
#: hidden): dimension -> member -> why. They are left out of the improvement test; an
#: ``upstream`` test notices when nevergrad changes them.
NOT_BETTER_THAN_RANDOM: dict[int, dict[str, str]] = {
    3: {
        "PSO": "nevergrad's PSO: -0.11 decades in 3-D at budget 100 (+0.08 in 18-D at 150); kept as a classic of the field",
        "RandomSearch": (
            "nevergrad's RandomSearch is not uniform: it samples a bell around the centre of the box (a normal of std "
            "about 0.165 mapped into it); -0.26 decades in 3-D, +0.26 in 18-D, where the centre is close to the optimum"
        ),
    },
}


def _log_bests(bests) -> float:
    return float(np.mean(np.log10(np.asarray(bests, dtype=float) + 1e-300)))


@pytest.mark.slow
@pytest.mark.parametrize("member", MEMBERS)
@pytest.mark.parametrize("d, budget", PROBLEMS)
def test_member_improves_on_random_search(reports, member, d, budget):
    """Mean log10 of the best value over seeds 0-2 below uniform random search's at the same budget."""
    r = _report(reports, member)
    ours = _log_bests(r["best"][str(d)])
    rand = _log_bests([random_best(d, budget, s) for s in SEEDS])
    known = NOT_BETTER_THAN_RANDOM.get(d, {}).get(member)
    if known is not None:
        pytest.skip(f"documented as no better than random search in {d}-D: {known}")
    assert ours < rand, (member, d, ours, rand)


@pytest.mark.slow
@pytest.mark.upstream
@pytest.mark.parametrize(("d", "member"), [(d, m) for d, ms in NOT_BETTER_THAN_RANDOM.items() for m in ms])
def test_members_documented_as_no_better_than_random_search_still_are(reports, d, member):
    """Nevergrad's behaviour, not ours: when it fails, nevergrad improved; update NOT_BETTER_THAN_RANDOM."""
    budget = dict(PROBLEMS)[d]
    ours = _log_bests(_report(reports, member)["best"][str(d)])
    rand = _log_bests([random_best(d, budget, s) for s in SEEDS])
    assert ours >= rand, f"{member} now beats random search in {d}-D: remove it from NOT_BETTER_THAN_RANDOM"


@pytest.mark.slow
@pytest.mark.upstream
def test_ngopt_still_breaks_as_recorded():
    """NGOpt (3-D, budget 300, one worker) raises the meta-model TypeError and leaves a thread behind.

    If nevergrad fixes this, the test fails: then NGOpt can be probed again and moved to MEMBERS.
    """
    pytest.importorskip("nevergrad")
    r = in_subprocess("probe_one('NGOpt', 3, 300, 1)", 600.0)  # a hang guard, not a speed test
    assert r.get("ok") is False and "only 0-dimensional arrays can be converted to Python scalars" in r["error"], r
    assert r["threads"], r


@pytest.mark.slow
def test_one_plus_one_runs_a_real_stage_through_the_loop():
    """nevergrad:OnePlusOne through tuners.run_stage on the yaw step stage (budget 20)."""
    pytest.importorskip("nevergrad")
    r = in_subprocess("stage_report('nevergrad:OnePlusOne', 20)", 600.0)  # a hang guard: under load the child may compile the kernel
    assert "timeout" not in r and "crash" not in r, r
    assert r["n"] == 20 and r["stop_reason"] == "budget" and r["env_id"] == "UUVStep-yaw"
    assert r["in_box"] and r["best"] == min(r["costs"])
    assert len(set(map(tuple, r["gains"]))) == 20  # 20 distinct gain vectors were evaluated
    assert r["best"] < np.median(r["costs"])  # the search improved on its own typical point


def stage_report(name: str, budget: int) -> dict:
    """Run ``name`` on the real UUVStep-yaw stage for ``budget`` evaluations (runs in a subprocess)."""
    import dataclasses

    import tuners

    stage = dataclasses.replace(tuners.get_plan("paper-staged").stage("yaw"), max_evaluations=budget, cost_threshold=None)
    r = tuners.run_stage(stage, name, seed=0)
    g = np.array([e.gains for e in r.evaluations])
    box = np.asarray(stage.search_box)
    return {
        "n": r.n_evaluations,
        "stop_reason": r.stop_reason,
        "env_id": r.env_id,
        "costs": [e.cost for e in r.evaluations],
        "gains": g.tolist(),
        "best": r.best_cost,
        "in_box": bool(np.all(g >= box[:, 0]) and np.all(g <= box[:, 1])),
    }


# --------------------------------------------------------------------------- command line


def _main(argv: list[str]) -> None:  # pragma: no cover - a tool for maintainers
    if argv[:1] == ["probe"]:
        for r in probe(argv[1:]):
            print(json.dumps(r), flush=True)
    elif argv[:1] == ["measure"]:
        rand = {d: np.mean(np.log10([random_best(d, b, s) for s in SEEDS])) for d, b in PROBLEMS}
        with ThreadPoolExecutor(2) as pool:
            for m, r in zip(MEMBERS, pool.map(lambda m: in_subprocess(f"member_report({m!r})", 300.0), MEMBERS)):
                if "best" not in r:
                    print(m, r)
                    continue
                gains = {d: rand[d] - np.mean(np.log10(np.asarray(r["best"][str(d)]) + 1e-300)) for d, _ in PROBLEMS}
                print(m, " ".join(f"{d}-D: {g:+.2f} decades" for d, g in gains.items()), flush=True)
    else:
        print(__doc__)


if __name__ == "__main__":  # pragma: no cover
    _main(sys.argv[1:])
