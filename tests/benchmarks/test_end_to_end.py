"""uuv-bench end to end: the --quick grid through the local pool and through Dask, the report,
failing optimisers and retries."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks.cli import main
from tests.benchmarks.failing_optimizer import FLAG_VAR, MESSAGE
from tests.benchmarks.helpers import (
    CSV_FILES,
    OPTIMIZERS,
    PLANS,
    PNG_FILES,
    REPO,
    load_records,
    outcome,
    quick_args,
    quick_grid,
    record_files,
    snapshot,
    stray_files,
)

FAILING = "tests.benchmarks.failing_optimizer:Factory"
FLAKY = "tests.benchmarks.failing_optimizer:Flaky"
QUICK_BUDGETS = {"roll": 10, "pitch": 10, "yaw": 10, "x": 5, "y": 5, "z": 5, "square": 50}


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def stat_of(p: Path) -> tuple[int, bytes]:
    return p.stat().st_mtime_ns, p.read_bytes()


# ------------------------------------------------------------------------- 1. local pool
@pytest.mark.slow
def test_quick_grid_local_pool_one_ok_record_per_key(quick_pool):
    root, specs = quick_pool["root"], quick_pool["specs"]
    assert len(specs) == len(OPTIMIZERS) * len(PLANS) * 2 == 8
    keys = [s.key for s in specs]
    assert len(set(keys)) == len(keys)
    assert [p.stem for p in record_files(root)] == sorted(keys)
    assert stray_files(root) == []
    records = quick_pool["records"]
    for spec in specs:
        rec = records[spec.key]
        assert rec["status"] == "ok", rec.get("error")
        assert rec["spec"] == spec.to_dict() and "plan_digest" not in rec["spec"]  # a built-in plan
        assert rec["started"] <= rec["finished"]
        r = rec["result"]
        assert (r["plan"], r["optimizer"], r["seed"]) == (spec.plan, spec.optimizer, spec.seed)
        # the --quick profile: step stages of 10 / 5 evaluations, square 50
        for st in r["stages"]:
            assert st["max_evaluations"] == QUICK_BUDGETS[st["stage"]]
            assert len(st["evaluations"]) == st["n_evaluations"]
            assert 1 <= st["n_evaluations"] <= st["max_evaluations"]
            if st["stop_reason"] != "threshold":
                assert st["n_evaluations"] == st["max_evaluations"]
        assert r["n_evaluations"] == sum(st["n_evaluations"] for st in r["stages"])
        assert [c["label"] for c in r["closing"]] == ["tuned", "manual"]
        assert len(r["final_gains"]) == 18


@pytest.mark.slow  # about 13-21 s: the full suite runs it, the 2-minute subset does not
def test_quick_grid_local_pool_report_tables(quick_pool):
    root = quick_pool["root"]
    summary = (root / "summary.md").read_text()
    assert "8 finished runs and 0 failed runs" in summary
    assert "## Failed runs" not in summary
    for name in CSV_FILES:
        assert (root / name).is_file(), name
    for name in PNG_FILES:
        data = (root / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, name
        assert f"![{name}]({name})" in summary

    pairs = {(o, p) for o in OPTIMIZERS for p in PLANS}
    cost = read_csv(root / "cost.csv")
    assert sorted((r["optimizer"], r["plan"]) for r in cost) == sorted(pairs)
    assert all(r["runs"] == "2" for r in cost)
    evals = {(r["optimizer"], r["plan"]): (float(r["evaluations mean (std) mean"]), float(r["evaluations mean (std) std"]))
             for r in cost}
    for o in OPTIMIZERS:  # no quick stage reaches the paper thresholds: full budgets, no spread
        assert evals[(o, "paper-staged")] == (45.0, 0.0)
        assert evals[(o, "paper-simultaneous")] == (50.0, 0.0)

    perf = read_csv(root / "performance.csv")
    gains = {"paper-staged": "staged", "paper-simultaneous": "simultaneous"}
    assert [(r["vehicle"], r["gains"]) for r in perf if r["optimizer"] == ""] == [("vita1", "manual")]
    tuned = [r for r in perf if r["gains"] not in ("manual", "designed")]
    assert sorted((r["optimizer"], r["gains"]) for r in tuned) == sorted((o, gains[p]) for o, p in pairs)
    assert all(r["runs"] == "2" for r in tuned)
    assert [r["optimizer"] for r in perf if r["gains"] == "designed"] == ["model-based"]

    runs = read_csv(root / "runs.csv")
    assert sorted(r["key"] for r in runs) == sorted(s.key for s in quick_pool["specs"])
    for r in runs:
        assert int(r["evaluations"]) == quick_pool["records"][r["key"]]["result"]["n_evaluations"]

    tests = read_csv(root / "staged_vs_simultaneous.csv")
    assert sorted(r["optimizer"] for r in tests) == sorted(OPTIMIZERS)
    from scipy.stats import mannwhitneyu

    def closing(opt, plan):  # the tuned gains' closing ln eTxIAE of each run, from the records themselves
        return [next(c["log_cost"] for c in rec["result"]["closing"] if c["label"] == "tuned")
                for rec in quick_pool["records"].values()
                if rec["spec"]["optimizer"] == opt and rec["spec"]["plan"] == plan]

    for r in tests:
        staged, simult = closing(r["optimizer"], "paper-staged"), closing(r["optimizer"], "paper-simultaneous")
        expected = mannwhitneyu(staged, simult, alternative="two-sided").pvalue
        assert float(r["p-value"]) == pytest.approx(expected, rel=1e-12)  # the CSV holds the number, not its text
        assert (r["n staged"], r["n other"]) == ("2", "2")
        assert (float(r["evaluations used (median staged / other) first"]),
                float(r["evaluations used (median staged / other) second"])) == (45.0, 50.0)

    targets = read_csv(root / "targets.csv")
    stages = {"paper-staged": 6, "paper-simultaneous": 1}
    assert len(targets) == sum(stages.values()) * len(OPTIMIZERS)
    assert len(read_csv(root / "scores.csv")) == sum(stages.values())
    win = read_csv(root / "winrate.csv")
    assert sorted(r["optimizer"] for r in win) == sorted(OPTIMIZERS)


@pytest.mark.slow
def test_rerun_of_finished_grid_runs_nothing_and_keeps_records(quick_pool, capsys):
    root = quick_pool["root"]
    before = {p.name: stat_of(p) for p in record_files(root)}
    assert main(quick_args(root, "--workers", "2")) == 0
    out = capsys.readouterr().out
    assert "8 runs in the grid, 8 already finished, 0 to run" in out
    assert {p.name: stat_of(p) for p in record_files(root)} == before


# ------------------------------------------------------------------------- 2. Dask
@pytest.fixture
def dask_cluster():
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None,
                                       processes=True)
    try:
        yield cluster
    finally:
        cluster.close()


@pytest.mark.slow
def test_dask_cluster_gives_records_identical_to_local_pool(quick_pool, dask_cluster, tmp_path, capsys):
    root = tmp_path / "dask"
    address = dask_cluster.scheduler_address
    assert main(quick_args(root, "--scheduler", address)) == 0
    out = capsys.readouterr().out
    assert f"8 runs in the grid, 0 already finished, 8 to run (Dask {address})" in out
    assert stray_files(root) == []
    dask_records = load_records(root)
    assert sorted(dask_records) == sorted(quick_pool["records"])
    for key, rec in dask_records.items():
        assert outcome(rec) == outcome(quick_pool["records"][key]), key
    # the report is built from the Dask records too, one row per optimizer x plan
    assert len(read_csv(root / "cost.csv")) == len(OPTIMIZERS) * len(PLANS)


# ------------------------------------------------------------------------- 4. report
@pytest.mark.slow
def test_report_command_regenerates_identical_report(quick_pool):
    root = quick_pool["root"]
    for name in ["summary.md", *CSV_FILES, *PNG_FILES]:
        (root / name).unlink()
    exe = Path(sys.executable).with_name("uuv-bench")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "benchmarks"]
    res = subprocess.run([*cmd, "report", str(root)], cwd=REPO, capture_output=True, text=True, timeout=600)  # a hang guard
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == str(root / "summary.md")
    regenerated = snapshot(root, ["summary.md", *CSV_FILES])
    for name, data in quick_pool["report"].items():
        assert regenerated[name] == data, name
    for name in PNG_FILES:
        assert (root / name).is_file(), name


@pytest.mark.slow
def test_report_reads_only_the_records_folder(quick_pool, tmp_path):
    """A copy of records/ alone yields the same tables (summary.md differs only in the folder it names)."""
    copy = tmp_path / "copy"
    shutil.copytree(quick_pool["root"] / "records", copy / "records")
    assert main(["report", str(copy)]) == 0
    for name in CSV_FILES:
        assert (copy / name).read_bytes() == quick_pool["report"][name], name
    original = quick_pool["report"]["summary.md"].decode().replace(str(quick_pool["root"]), "<ROOT>")
    assert (copy / "summary.md").read_text().replace(str(copy), "<ROOT>") == original


def test_report_command_without_records_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["report", str(tmp_path / "nothing")])
    assert exc.value.code == 2
    assert "nothing" in capsys.readouterr().err


# ------------------------------------------------------------------------- 5. failing optimiser
@pytest.mark.slow
def test_failing_optimizer_is_recorded_and_retried(tmp_path, capsys):
    root = tmp_path / "out"
    args = quick_args(root, "--seeds", "1", "--workers", "2", optimizers=["random", FAILING], plans=["paper-staged"])
    assert main(args) == 1  # a failed run makes the grid fail
    out = capsys.readouterr().out
    (ok_spec, bad_spec) = quick_grid(1, ["random", FAILING], ["paper-staged"])
    assert "2 runs in the grid, 0 already finished, 2 to run" in out
    assert "1 of 2 runs failed; each traceback is in the 'traceback' field of its record" in out
    assert f"{root / 'records' / bad_spec.key}.json: DeliberateError: {MESSAGE}" in out
    assert "(1 failed)" in out

    records = load_records(root)
    assert sorted(records) == sorted([ok_spec.key, bad_spec.key])
    assert records[ok_spec.key]["status"] == "ok"
    bad = records[bad_spec.key]
    assert bad["status"] == "failed"
    assert "result" not in bad
    assert bad["error"] == f"DeliberateError: {MESSAGE}"
    assert "failing_optimizer.py" in bad["traceback"] and "in ask" in bad["traceback"]
    assert bad["traceback"].rstrip().endswith(f"DeliberateError: {MESSAGE}")
    assert bad["spec"]["optimizer"] == FAILING

    summary = (root / "summary.md").read_text()
    assert "1 finished runs and 1 failed runs" in summary
    failed_section = summary.split("## Failed runs", 1)[1].split("\n## ", 1)[0]
    assert f"| {bad_spec.key} | DeliberateError: {MESSAGE} |" in failed_section
    assert ok_spec.key not in failed_section
    # the tables only hold the finished run
    assert [(r["optimizer"], r["plan"]) for r in read_csv(root / "cost.csv")] == [("random", "paper-staged")]

    ok_path, bad_path = root / "records" / f"{ok_spec.key}.json", root / "records" / f"{bad_spec.key}.json"
    ok_before, bad_before = stat_of(ok_path), stat_of(bad_path)

    # --no-retry-failed: nothing to run, nothing rewritten; the grid still holds a failed run
    assert main([*args, "--no-retry-failed"]) == 1
    out = capsys.readouterr().out
    assert "2 runs in the grid, 2 already finished, 0 to run" in out
    assert stat_of(ok_path) == ok_before and stat_of(bad_path) == bad_before

    # default: the failed run is retried (and fails again), the finished one is kept
    assert main(args) == 1
    out = capsys.readouterr().out
    assert "2 runs in the grid, 1 already finished, 1 to run" in out
    assert stat_of(ok_path) == ok_before
    retried = json.loads(bad_path.read_text())
    assert retried["status"] == "failed"
    assert retried["started"] >= bad["finished"]
    assert stray_files(root) == []


@pytest.mark.slow
def test_failed_run_succeeds_on_retry(tmp_path, monkeypatch, capsys):
    flag = tmp_path / "fail-now"
    flag.touch()
    monkeypatch.setenv(FLAG_VAR, str(flag))
    root = tmp_path / "out"
    args = quick_args(root, "--seeds", "1", "--workers", "1", optimizers=[FLAKY], plans=["paper-staged"])
    (spec,) = quick_grid(1, [FLAKY], ["paper-staged"])
    assert main(args) == 1
    assert load_records(root)[spec.key]["status"] == "failed"
    assert "## Failed runs" in (root / "summary.md").read_text()
    capsys.readouterr()

    flag.unlink()
    assert main(args) == 0
    assert "1 runs in the grid, 0 already finished, 1 to run" in capsys.readouterr().out
    rec = load_records(root)[spec.key]
    assert rec["status"] == "ok" and "error" not in rec
    assert rec["result"]["n_evaluations"] == 45
    summary = (root / "summary.md").read_text()
    assert "1 finished runs and 0 failed runs" in summary and "## Failed runs" not in summary
    assert [(r["optimizer"], r["plan"]) for r in read_csv(root / "cost.csv")] == [(FLAKY, "paper-staged")]


def test_every_run_failing_exits_1_and_says_where_the_tracebacks_are(tmp_path, capsys):
    """A grid whose every run fails must not exit 0."""
    root = tmp_path / "out"
    args = quick_args(root, "--workers", "1", optimizers=[FAILING], plans=["paper-simultaneous"])
    assert main(args) == 1
    out = capsys.readouterr().out
    specs = quick_grid(2, [FAILING], ["paper-simultaneous"])
    assert "2 runs in" in out and "(2 failed)" in out
    assert "2 of 2 runs failed; each traceback is in the 'traceback' field of its record" in out
    for s in specs:
        path = root / "records" / f"{s.key}.json"
        assert f"{path}: DeliberateError: {MESSAGE}" in out
        assert "Traceback (most recent call last)" in json.loads(path.read_text())["traceback"]


# ------------------------------------------------------------------------- TOML plans
TINY_PLAN = """
name = "tiny"

[[stages]]
name = "roll"
env = "UUVStep-roll"
max_evaluations = 5
"""


def test_toml_plan_runs_appear_in_cost_and_performance_tables(tmp_path):
    plan = tmp_path / "tiny.toml"
    plan.write_text(TINY_PLAN)
    root = tmp_path / "out"
    assert main(["--optimizers", "random", "--plans", str(plan), "--seeds", "1", "--workers", "1", "--out", str(root),
                 "--no-progress"]) == 0
    (rec,) = load_records(root).values()
    assert rec["status"] == "ok" and rec["result"]["n_evaluations"] == 5
    assert [r["plan"] for r in read_csv(root / "scores.csv")] == ["tiny"]  # the report does read the run
    cost = read_csv(root / "cost.csv")
    perf = [r for r in read_csv(root / "performance.csv") if r["gains"] not in ("manual", "designed")]
    assert [(r["optimizer"], r["plan"]) for r in cost] == [("random", "tiny")]
    assert [r["optimizer"] for r in perf] == ["random"]
