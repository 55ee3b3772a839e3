"""The ``uuv-tune`` command: end-to-end runs at 5 % of the budgets, and bad input."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from tuners import PlanResult
from tuners.cli import main
from tuners.paper import REPORTED

PNG = b"\x89PNG\r\n\x1a\n"
ROOT = Path(__file__).resolve().parents[2]


def _run_dir(out: Path, prefix: str) -> Path:
    """The one run folder under ``out`` named ``<prefix>_<hash>``.

    ``prefix`` is ``<plan>_<optimizer>_seed<seed>``; a plan read from a file is named
    ``<plan>-<content hash>`` in the folder's name, which the pattern allows.
    """
    plan, _, rest = prefix.partition("_")
    pattern = re.escape(plan) + r"(-[0-9a-f]{8})?_" + re.escape(rest) + r"_[0-9a-f]{8}"
    (found,) = [p for p in out.iterdir() if re.fullmatch(pattern, p.name)]
    return found


def _check_run_dir(run_dir: Path) -> PlanResult:
    for name in ("result.json", "best_so_far.png", "closing_square.png"):
        assert (run_dir / name).is_file(), name
    for name in ("best_so_far.png", "closing_square.png"):
        assert (run_dir / name).read_bytes()[:8] == PNG and (run_dir / name).stat().st_size > 5000
    json.loads((run_dir / "result.json").read_text())
    return PlanResult.load(run_dir / "result.json")


#: The manual gains finish the square in 158.9 s in the paper (docs/model.md section 6.4); 0.5 s (0.3 %) allows
#: for the paper's one-decimal rounding and our integrator against Simulink's (the same
#: tolerance as tests/tuners/test_runner.py::test_closing_evaluation_of_tuned_and_manual_gains).
MANUAL_COMPLETION_TOLERANCE_S = 0.5


@pytest.mark.slow
def test_paper_staged_end_to_end_prints_the_manual_gains_papers_completion_time(tmp_path, capsys):
    code = main(
        ["--plan", "paper-staged", "--optimizer", "gp-bo", "--seed", "0", "--out", str(tmp_path), "--budget-scale", "0.05",
         "--no-progress", "--options", '{"transform": "log"}']
    )  # fmt: skip
    assert code == 0
    run_dir = _run_dir(tmp_path, "paper-staged_gp-bo_seed0")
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
    (manual,) = re.findall(r"manual .*completion ([0-9.]+) s", out)
    assert float(manual) == pytest.approx(REPORTED["manual"]["completion_s"], abs=MANUAL_COMPLETION_TOLERANCE_S)
    assert sorted(p.stem for p in (run_dir / "stages").glob("*.json")) == sorted(s.stage for s in res.stages)


@pytest.mark.slow
def test_paper_simultaneous_end_to_end_with_a_shorter_closing_cap(tmp_path, capsys):
    code = main(
        ["--plan", "paper-simultaneous", "--optimizer", "cmaes", "--seed", "2", "--out", str(tmp_path),
         "--budget-scale", "0.05", "--no-progress", "--closing-cap", "200"]
    )  # fmt: skip
    assert code == 0
    res = _check_run_dir(_run_dir(tmp_path, "paper-simultaneous_cmaes_seed2"))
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
    res = _check_run_dir(_run_dir(tmp_path / "o", "mine_random_seed0"))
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


@pytest.mark.parametrize(
    "optimizer, options, message",
    [
        ("gp-bo", '{"transform": "cube"}', "'transform'"),
        ("gp-bo", '{"trasnform": "log"}', "'trasnform' is not an option"),
        ("cmaes", '{"population_size": 0}',
         "The 'population_size' parameter of CMAES must be an int in the range [2, inf). Got 0 instead."),
        ("cmaes", '{"population_size": "16"}', "The 'population_size' parameter of CMAES must be an int. Got '16'"),
        ("cmaes", '{"popsize": 8}', "its options are 'sigma0', 'population_size'. Did you mean 'population_size'?"),
        ("optuna:GPSampler", '{"sampler_options": {"n_startup": 3}}', "Did you mean 'n_startup_trials'?"),
        ("optuna:GridSampler", "{}", "optuna:GridSampler is not offered"),
    ],
)  # fmt: skip
def test_bad_backend_options_exit_with_code_2_and_leave_nothing(tmp_path, capsys, optimizer, options, message):
    args = ["--optimizer", optimizer, "--options", options, "--budget-scale", "0.05", "--out", str(tmp_path / "o")]
    _fails([*args, "--no-progress"], capsys, must_name=message)
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- plan files


def _plan_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "plan.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "text, message",
    [
        ('name = "../../evil"\n[[stages]]\nname = "a"\nenv = "UUVStep-roll"\nmax_evaluations = 3\n',
         "'name' parameter of Plan must be a file name"),
        ('name = "p"\n[[stages]]\nname = "../a"\nenv = "UUVStep-roll"\nmax_evaluations = 3\n',
         "'name' parameter of Stage must be a file name"),
        ('name = "p"\n[[stages]]\nname = "a"\nenv = "UUVStep-roll"\nenv_kwargs = { duraton_s = 5.0 }\nmax_evaluations = 3\n',
         "'duraton_s', which is not an argument of UUVStepEnv"),
        ('name = "p"\n[[stages]]\nname = "a"\nenv = "UUVStep-roll"\nenv_kwargs = { dt = -1.0 }\nmax_evaluations = 3\n',
         "Stage 'a' of plan 'p'"),
    ],
)  # fmt: skip
def test_unsafe_names_and_bad_env_kwargs_exit_with_code_2_and_write_nothing(tmp_path, capsys, text, message):
    plan = _plan_file(tmp_path, text)
    out = tmp_path / "deep" / "out"
    _fails(["--plan", str(plan), "--optimizer", "random", "--out", str(out), "--no-progress"], capsys, must_name=message)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["plan.toml"]  # nothing inside or outside --out


def test_the_run_folder_depends_on_options_budget_scale_and_cap(tmp_path, no_figures):
    stage = 'name = "a"\nenv = "UUVStep-roll"\nenv_kwargs = { duration_s = 5.0 }\nmax_evaluations = 4\n'
    plan = _plan_file(tmp_path, f'name = "p"\n[[stages]]\n{stage}')
    base = ["--plan", str(plan), "--optimizer", "cmaes", "--out", str(tmp_path / "o"), "--no-progress", "--closing-cap", "20"]
    runs = [
        ["--options", '{"population_size": 4}'],
        ["--options", '{"population_size": 5}'],
        ["--budget-scale", "2"],
        ["--closing-cap", "21"],
    ]
    for extra in runs:
        assert main([*base, *extra]) == 0
    folders = sorted((tmp_path / "o").iterdir())
    assert len(folders) == len(runs) and all(re.fullmatch(r"p-[0-9a-f]{8}_cmaes_seed0_[0-9a-f]{8}", f.name) for f in folders)
    assert main([*base, "--options", '{"population_size": 4}']) == 0  # the same arguments: the same folder
    assert len(list((tmp_path / "o").iterdir())) == len(runs)


class _Broken:
    """A backend whose first ask fails (a run that stops before any stage finishes)."""

    def __init__(self, *, context, seed):
        pass

    def ask(self, n):
        raise RuntimeError("broken backend")

    def tell(self, x, cost, log_cost):  # pragma: no cover
        pass

    def observe(self, x, cost, log_cost):  # pragma: no cover
        pass

    def close(self):
        pass


def test_a_run_that_fails_before_any_stage_finishes_leaves_no_folder(tmp_path):
    with pytest.raises(RuntimeError, match="broken backend"):
        main(["--plan", "paper-staged", "--optimizer", f"{__name__}:_Broken", "--out", str(tmp_path / "a" / "b"),
              "--no-progress", "--budget-scale", "0.05"])  # fmt: skip
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- interruption and resume

#: Stage 'a' (10 quick evaluations) finishes at once; stage 'b' (40 evaluations of 10 s pitch
#: steps) inherits from it. The interrupted runs pause on cue (tests/tuners/pausing_optimizer.py).
RESUME_PLAN = """\
name = "resume"
[[stages]]
name = "a"
env = "UUVStep-roll"
env_kwargs = { duration_s = 5.0 }
max_evaluations = 10
[[stages]]
name = "b"
env = "UUVStep-pitch"
env_kwargs = { duration_s = 10.0 }
inherit = ["a"]
max_evaluations = 40
"""

#: cmaes, delegated call for call, pausing on the first ask of one stage when asked to.
PAUSING = "tests.tuners.pausing_optimizer:PausingCMAES"


def _start(args: list[str], pause_in: str | None = None, marker: Path | None = None) -> subprocess.Popen:
    """``uuv-tune *args`` in its own process group; with ``pause_in``, a :data:`PAUSING` run stops in that stage."""
    from tests.tuners.pausing_optimizer import FILE_VAR, STAGE_VAR

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop(STAGE_VAR, None)
    env.pop(FILE_VAR, None)
    if pause_in is not None:
        env.update({STAGE_VAR: pause_in, FILE_VAR: str(marker)})
    return subprocess.Popen(
        [sys.executable, "-m", "tuners", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=ROOT,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )


def _wait_for(marker: Path, proc: subprocess.Popen, timeout: float = 600.0) -> None:
    """Wait until ``marker`` exists (the run has paused); fail if the run ends first or after ``timeout`` s."""
    t0 = time.monotonic()
    while not marker.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, f"{marker} did not appear"
        time.sleep(0.02)


@pytest.mark.slow
def test_sigint_saves_finished_stages_and_a_rerun_resumes_to_the_uninterrupted_result(tmp_path, capsys, no_figures):
    plan = _plan_file(tmp_path, RESUME_PLAN)
    common = ["--plan", str(plan), "--seed", "3", "--no-progress", "--closing-cap", "20"]
    args = [*common, "--optimizer", PAUSING]
    out, marker = tmp_path / "out", tmp_path / "paused"
    proc = _start([*args, "--out", str(out)], pause_in="b", marker=marker)
    try:
        _wait_for(marker, proc)  # stage a is saved and stage b is running
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole foreground group
        _, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:  # pragma: no cover - only if the run hung
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    (run_dir,) = out.glob("resume*_seed3_*")  # the one run folder
    assert "interrupted (SIGINT). 1 of 2 stages are saved" in err and "run the same command again" in err
    assert [p.name for p in (run_dir / "stages").iterdir()] == ["a.json"] and not (run_dir / "result.json").exists()
    saved = (run_dir / "stages" / "a.json").read_text()

    assert main([*args, "--out", str(out)]) == 0  # the same command resumes (no pause: cmaes itself)
    printed = capsys.readouterr().out
    assert "resuming in" in printed and "resumed: a loaded from" in printed
    assert (run_dir / "stages" / "a.json").read_text() == saved  # loaded, not rerun
    resumed = PlanResult.load(run_dir / "result.json")

    assert main([*common, "--optimizer", "cmaes", "--out", str(tmp_path / "fresh")]) == 0  # uninterrupted cmaes
    (fresh_dir,) = (tmp_path / "fresh").glob("resume*_cmaes_seed3_*")
    fresh = PlanResult.load(fresh_dir / "result.json")
    for a, b in zip(resumed.stages, fresh.stages, strict=True):
        assert [(e.gains, e.cost) for e in a.evaluations] == [(e.gains, e.cost) for e in b.evaluations]
    assert resumed.final_gains == fresh.final_gains
    assert [c.cost for c in resumed.closing] == [c.cost for c in fresh.closing]


@pytest.mark.slow
def test_sigterm_before_any_stage_finishes_ends_cleanly_and_leaves_no_folder(tmp_path):
    plan = _plan_file(tmp_path, RESUME_PLAN)
    out, marker = tmp_path / "new" / "out", tmp_path / "paused"
    proc = _start(["--plan", str(plan), "--optimizer", PAUSING, "--no-progress", "--out", str(out)], pause_in="a", marker=marker)
    try:
        _wait_for(marker, proc)  # the first stage is running
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:  # pragma: no cover
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted (SIGTERM) before any stage finished; nothing was saved" in err
    assert not (tmp_path / "new").exists()


@pytest.mark.slow
def test_analyze_and_propose_are_subcommands_of_uuv_tune(tmp_path):
    """``uuv-tune analyze`` and ``uuv-tune propose`` reach the analysis entry points."""
    from tuners.cli import main
    from tuners.plans import load_plan
    from uuv_envs.gains import DOFS

    with pytest.raises(SystemExit) as exc:
        main(["analyze", "--help"])
    assert exc.value.code == 0
    plan_path = tmp_path / "plan.toml"
    assert main(["propose", "--gains", "zero", "--out", str(plan_path)]) == 0
    plan = load_plan(plan_path)
    # zero gains couple nothing: six independent step stages, one per loop
    assert len(plan.stages) == 6 and sorted(d for s in plan.stages for d in s.loops) == sorted(DOFS)
    assert main(["analyze", "--gains", "no-such-gains", "--out", str(tmp_path / "a")]) == 2
