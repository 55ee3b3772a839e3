"""The registry: names, families, user factories, and options checked against each backend's ``Options``."""

from __future__ import annotations

import subprocess
import sys

import pytest

import tuners
from tests.tuners.conftest import synthetic_context
from tuners import optimizer as registry
from tuners.optimizer import check_optimizer_name, check_options, load_factory, register_family

# --------------------------------------------------------------------------- declared options

OWN = ("tpe", "cmaes", "random", "rl")


@pytest.mark.parametrize("name", OWN)
def test_every_own_backend_declares_frozen_options(name):
    import dataclasses

    spec = load_factory(name).Options
    assert dataclasses.is_dataclass(spec)
    opts = spec()
    if dataclasses.fields(spec):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(opts, dataclasses.fields(spec)[0].name, None)


@pytest.mark.parametrize(
    "name, options, exc, message",
    [
        # the scikit-learn form, word for word (common rules)
        ("cmaes", {"population_size": 0}, ValueError,
         "The 'population_size' parameter of CMAES must be an int in the range [2, inf). Got 0 instead."),
        ("cmaes", {"population_size": "16"}, TypeError, "The 'population_size' parameter of CMAES must be an int. Got '16'"),
        ("cmaes", {"population_size": 6.0}, TypeError, "'population_size'"),
        ("cmaes", {"sigma0": 0.0}, ValueError, "The 'sigma0' parameter of CMAES must be a finite float in the range (0, 1]"),
        ("cmaes", {"sigma0": "0.2"}, TypeError, "'sigma0'"),
        ("tpe", {"batch_size": 0}, ValueError, "The 'batch_size' parameter of TPE must be an int in the range [1, inf)"),
        ("tpe", {"batch_size": True}, TypeError, "'batch_size'"),
        ("tpe", {"sampler_options": {"n_startup_trials": "5"}}, TypeError, "'n_startup_trials'"),
        ("tpe", {"sampler_options": [1]}, TypeError, "'sampler_options'"),
        ("tpe", {"sampler_options": {"seed": 3}}, ValueError, "cannot set 'seed'"),
        ("rl", {"algorithm": "a2c"}, ValueError, "The 'algorithm' parameter of RL must be one of 'td3'"),
        ("rl", {"reward": "raw"}, ValueError, "'reward'"),
        ("rl", {"algorithm_options": 3}, TypeError, "'algorithm_options'"),
    ],
)  # fmt: skip
def test_bad_option_types_and_values(name, options, exc, message):
    with pytest.raises(exc) as info:
        check_options(name, options)
    assert message in str(info.value)


@pytest.mark.parametrize(
    "name, key, valid, suggestion",
    [
        ("cmaes", "popsize", ("'sigma0'", "'population_size'"), "population_size"),
        ("tpe", "batchsize", ("'batch_size'", "'sampler_options'"), "batch_size"),
        ("rl", "algorithms", ("'algorithm'", "'reward'", "'algorithm_options'"), "algorithm"),
        ("random", "seed_points", (), None),
    ],
)
def test_unknown_option_names_the_key_and_lists_the_valid_ones(name, key, valid, suggestion):
    with pytest.raises(ValueError) as info:
        check_options(name, {key: 1})
    text = str(info.value)
    assert f"{key!r} is not an option" in text
    for v in valid:
        assert v in text
    if suggestion:
        assert f"Did you mean {suggestion!r}?" in text


def test_a_sampler_keyword_given_flat_is_pointed_to_sampler_options():
    with pytest.raises(ValueError, match=r"'n_startup_trials' is a parameter of TPESampler: pass it as \{'sampler_options'"):
        check_options("tpe", {"n_startup_trials": 5})


def test_unknown_sampler_keyword_lists_the_samplers_own_parameters():
    with pytest.raises(ValueError) as info:
        check_options("optuna:CmaEsSampler", {"sampler_options": {"pop_size": 8}})
    text = str(info.value)
    assert "'pop_size' is not a parameter of optuna.samplers.CmaEsSampler" in text
    assert "'popsize'" in text and "'sigma0'" in text and "Did you mean 'popsize'?" in text


def test_unknown_rl_algorithm_keyword_lists_the_sb3_keywords():
    pytest.importorskip("stable_baselines3")
    with pytest.raises(ValueError, match=r"'learnin_rate'.*TD3.*'learning_rate'.*Did you mean 'learning_rate'\?"):
        check_options("rl", {"algorithm_options": {"learnin_rate": 1e-3}})


def test_check_options_builds_no_environment_and_no_model(monkeypatch):
    """Valid options of every own backend pass without gym.make and without constructing a backend."""
    import gymnasium as gym

    def forbidden(*a, **k):
        raise AssertionError("check_options built something")

    monkeypatch.setattr(gym, "make", forbidden)
    for name, options in [
        ("cmaes", {"population_size": 12, "sigma0": 0.3}),
        ("tpe", {"batch_size": 2, "sampler_options": {"n_startup_trials": 4}}),
        ("random", {}),
        ("rl", {"algorithm": "ppo", "reward": "env"}),
        ("optuna:QMCSampler", {"sampler_options": {"qmc_type": "halton"}}),
    ]:
        monkeypatch.setattr(load_factory(name), "__init__", forbidden)
        check_options(name, options)


def test_optimizer_module_does_not_import_the_loop_or_the_plans():
    """No import cycle: tuners/optimizer.py imports no tuners module at run time."""
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(registry))
    guarded = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for n in ast.walk(node)
    }
    imported = set()
    for node in ast.walk(tree):
        if id(node) in guarded:
            continue
        if isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module)
        elif isinstance(node, ast.Import):
            imported.update(a.name for a in node.names)
    assert imported and not {m for m in imported if m.startswith("tuners")}, imported


def test_import_tuners_and_the_name_list_stay_light():
    """Neither ``import tuners`` nor optimizer_names() imports a backend library or the bo/botorch modules."""
    code = (
        "import sys, tuners; names = tuners.optimizer_names(); "
        "heavy = ('optuna', 'torch', 'cmaes', 'stable_baselines3', 'nevergrad', 'botorch', "
        "'tuners.backends.bo', 'tuners.backends.botorch_backend', 'tuners.backends.gp_bo'); "
        "print(sorted(m for m in heavy if m in sys.modules)); print(' '.join(names))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    loaded, names = out.stdout.strip().splitlines()
    assert loaded == "[]"
    for name in ("gp-bo", "bo", "botorch", "tpe", "cmaes", "random", "rl", "optuna:TPESampler", "optuna:GPSampler"):
        assert name in names.split()


# --------------------------------------------------------------------------- names and families


def test_registry_lists_plain_names_then_the_optuna_members():
    from tuners.backends.optuna_sampler import MEMBERS

    names = tuners.optimizer_names()
    assert names[:7] == ("gp-bo", "bo", "botorch", "tpe", "cmaes", "random", "rl")
    for m in MEMBERS:
        assert f"optuna:{m}" in names
    assert {"optuna:TPESampler", "optuna:GPSampler", "optuna:CmaEsSampler", "optuna:QMCSampler"} <= set(names)


@pytest.mark.parametrize(
    "name, pattern",
    [
        ("optuna:TPE", r"must be one of 'TPESampler'.*Got 'TPE'"),
        ("optuna:GPSamplr", r"Did you mean 'GPSampler'\?"),
        ("optuna:BruteForceSampler", r"optuna:BruteForceSampler is not offered: it enumerates a finite"),
        ("optuna:GridSampler", r"not offered.*finite grid"),
        ("optuna:PartialFixedSampler", r"not offered"),
        ("tpee", r"'optimizer'.*Did you mean 'tpe'\?"),
        (":x", r"'optimizer'"),
        ("", r"'optimizer'"),
    ],
)
def test_unknown_names_and_members_are_refused(name, pattern):
    with pytest.raises(ValueError, match=pattern):
        check_optimizer_name(name)


def test_a_missing_backend_module_is_a_clear_import_error():
    tuners.register_optimizer("test-missing", "tuners.backends.no_such_backend:Thing")
    try:
        assert check_optimizer_name("test-missing") == "test-missing"  # the name is known
        with pytest.raises(ImportError, match="'tuners.backends.no_such_backend'"):
            tuners.make_optimizer("test-missing", context=synthetic_context(), seed=0)
    finally:
        registry._REGISTRY.pop("test-missing")


class _Plain:
    """A user factory without ``Options`` and without ``**kwargs``."""

    def __init__(self, *, context, seed, step=0.1):
        self.step = step

    def ask(self, n):  # pragma: no cover - not driven here
        raise NotImplementedError

    def tell(self, x, cost, log_cost):  # pragma: no cover
        pass

    def close(self):
        pass


def _loose(*, context, seed, **anything):
    """A user factory that takes any option."""
    return _Plain(context=context, seed=seed)


def test_user_factories_by_path_with_and_without_declared_options():
    path = f"{__name__}:_Plain"
    opt = tuners.make_optimizer(path, context=synthetic_context(), seed=0, step=0.5)
    assert isinstance(opt, _Plain) and opt.step == 0.5
    with pytest.raises(ValueError, match=r"'stepp' is not an option of _Plain.*'step'.*Did you mean 'step'\?"):
        check_options(path, {"stepp": 1})
    check_options(f"{__name__}:_loose", {"whatever": 1})  # accepted as is
    with pytest.raises(ImportError, match="no_such_module"):
        load_factory("no_such_module:factory")


def test_families_take_precedence_over_module_paths():
    """'json:dumps' is the member 'dumps' of a family 'json' once registered, not json.dumps."""
    seen = []

    def resolver(member):
        seen.append(member)
        if member != "dumps":
            raise ValueError(f"unknown member {member!r}")
        return _Plain

    register_family("json", resolver, members=("dumps",))
    try:
        assert "json:dumps" in tuners.optimizer_names()
        assert load_factory("json:dumps") is _Plain and seen == ["dumps"]
        with pytest.raises(ValueError, match="unknown member 'loads'"):
            check_optimizer_name("json:loads")
        with pytest.raises(ValueError, match="already registered"):
            register_family("json", resolver)
        with pytest.raises(ValueError, match="'family'"):
            register_family("a:b", resolver)
    finally:
        registry._FAMILIES.pop("json")
        registry._FAMILY_MEMBERS.pop("json", None)
    import json

    assert load_factory("json:dumps") is json.dumps  # back to the module path
