"""The ``uuv-tune`` command: end-to-end runs at 5 % of the budgets, and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from tuners import PlanResult
from tuners.cli import main

PNG = b"\x89PNG\r\n\x1a\n"
ROOT = Path(__file__).resolve().parents[2]


def _check_run_dir(run_dir: Path) -> PlanResult:
    for name in ("result.json", "best_so_far.png", "closing_square.png"):
        assert (run_dir / name).is_file(), name
    for name in ("best_so_far.png", "closing_square.png"):
        assert (run_dir / name).read_bytes()[:8] == PNG and (run_dir / name).stat().st_size > 5000
    json.loads((run_dir / "result.json").read_text())
    return PlanResult.load(run_dir / "result.json")


def test_paper_staged_end_to_end(tmp_path, capsys):
    code = main(
        ["--plan", "paper-staged", "--optimizer", "gp-bo", "--seed", "0", "--out", str(tmp_path), "--budget-scale", "0.05",
         "--no-progress", "--options", '{"transform": "log"}']
    )  # fmt: skip
    assert code == 0
    run_dir = tmp_path / "paper-staged_gp-bo_seed0"
    res = _check_run_dir(run_dir)
    assert res.plan == "paper-staged" and res.optimizer == "gp-bo" and res.seed == 0
    assert res.options == {"transform": "log"}
    assert [s.stage for s in res.stages] == ["roll", "pitch", "yaw", "x", "y", "z"]
    assert [s.max_evaluations for s in res.stages] == [10, 10, 10, 5, 5, 5]
    for s in res.stages:
        assert s.n_evaluations == s.max_evaluations or s.stop_reason == "threshold"
    assert [c.label for c in res.closing] == ["tuned", "manual"] and res.closing[0].cap_s == 300.0
    out = capsys.readouterr().out
    for word in ("stage", "roll", "pitch", "yaw", "total", "closing square evaluation (cap 300 s)", "tuned", "manual"):
        assert word in out
    assert f"wrote {run_dir / 'result.json'}" in out
    assert "completion 158.95 s" in out  # the manual gains on the square (paper: 158.9 s)


def test_paper_simultaneous_end_to_end(tmp_path, capsys):
    code = main(
        ["--plan", "paper-simultaneous", "--optimizer", "cmaes", "--seed", "2", "--out", str(tmp_path),
         "--budget-scale", "0.05", "--no-progress", "--closing-cap", "200"]
    )  # fmt: skip
    assert code == 0
    res = _check_run_dir(tmp_path / "paper-simultaneous_cmaes_seed2")
    (s,) = res.stages
    assert s.env_id == "UUVSquare" and s.max_evaluations == 50 and s.n_evaluations == 50
    assert res.closing[0].cap_s == 200.0
    assert "square" in capsys.readouterr().out


def test_toml_plan_through_the_cli(tmp_path):
    plan = tmp_path / "mine.toml"
    plan.write_text(
        'name = "mine"\n[[stages]]\nname = "yaw"\nenv = "UUVStep-yaw"\nenv_kwargs = { duration_s = 5.0 }\nmax_evaluations = 4\n'
    )
    assert (
        main(["--plan", str(plan), "--optimizer", "random", "--out", str(tmp_path / "o"), "--no-progress", "--closing-cap", "50"])
        == 0
    )
    res = _check_run_dir(tmp_path / "o" / "mine_random_seed0")
    assert res.stages[0].n_evaluations == 4


def test_python_dash_m_tuners(tmp_path):
    out = subprocess.run([sys.executable, "-m", "tuners", "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "--budget-scale" in out.stdout and "uuv-tune" in out.stdout


def test_uuv_tune_console_script_is_declared():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts.get("uuv-tune") == "tuners.cli:main"


def _fails(args, capsys, *, must_name):
    with pytest.raises(SystemExit) as info:
        main(args)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert must_name in err, err
    return err


@pytest.mark.parametrize(
    "args, must_name",
    [
        (["--optimizer", "gp_bo"], "Did you mean 'gp-bo'?"),
        (["--optimizer", "bayes"], "'bayes'"),
        (["--plan", "paper-stagged"], "Did you mean 'paper-staged'?"),
        (["--plan", "nowhere.toml"], "nowhere.toml"),
        (["--seed", "-1"], "--seed must be >= 0. Got -1"),
        (["--seed", "one"], "--seed"),
        (["--workers", "0"], "--workers must be >= 1. Got 0"),
        (["--budget-scale", "0"], "'scale'"),
        (["--budget-scale", "nan"], "'scale'"),
        (["--closing-cap", "-5"], "--closing-cap"),
        (["--closing-cap", "inf"], "--closing-cap"),
        (["--options", "[1, 2]"], "--options must be a JSON object"),
        (["--options", "{transform: log}"], "--options must be a JSON object"),
        (["--seeds", "0"], "--seeds"),
    ],
)
def test_bad_arguments_exit_with_code_2(tmp_path, capsys, args, must_name):
    _fails(["--out", str(tmp_path), "--no-progress", *args], capsys, must_name=must_name)
    assert list(tmp_path.iterdir()) == []  # nothing was run or written


def test_unwritable_out_exits_with_code_2(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    _fails(["--out", str(blocker / "runs"), "--budget-scale", "0.05", "--no-progress"], capsys, must_name="--out")


def test_malformed_plan_file_exits_with_code_2(tmp_path, capsys):
    plan = tmp_path / "bad.toml"
    plan.write_text('name = "p"\n[[stages]]\nname = "roll"\nenv = "UUVStep-rol"\nmax_evaluations = 5\n')
    _fails(["--plan", str(plan), "--out", str(tmp_path / "o")], capsys, must_name="Did you mean 'UUVStep-roll'?")


@pytest.mark.parametrize("value", ["1.5", '"10"'])
def test_plan_file_type_error_exits_with_code_2(tmp_path, capsys, value):
    plan = tmp_path / "bad.toml"
    plan.write_text(f'name = "p"\n[[stages]]\nname = "roll"\nenv = "UUVStep-roll"\nmax_evaluations = {value}\n')
    _fails(["--plan", str(plan), "--out", str(tmp_path / "o")], capsys, must_name="'max_evaluations'")


@pytest.mark.parametrize("options, name", [('{"transform": "cube"}', "'transform'"), ('{"trasnform": "log"}', "trasnform")])
def test_bad_backend_options_exit_with_code_2(tmp_path, capsys, options, name):
    _fails(["--options", options, "--budget-scale", "0.05", "--out", str(tmp_path), "--no-progress"], capsys, must_name=name)
