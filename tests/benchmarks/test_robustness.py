"""The robustness benchmark: a tiny grid end to end, its CSV, JSON and markdown, resume, and uuv-bench robustness."""

from __future__ import annotations

import csv
import json

import pytest

from benchmarks.cli import main as bench_main
from benchmarks.studies.robustness import COLUMNS, main

TINY = ["--seeds", "1", "--optimizers", "random", "--budget-scale", "0.001", "--train-n", "2", "--heldout-n", "3",
        "--scenarios", "uncertain-10", "--no-progress"]


@pytest.mark.slow
def test_tiny_robustness_grid_writes_the_table_and_resumes(tmp_path, capsys):
    out = tmp_path / "rb"
    args = [*TINY, "--out", str(out)]
    assert main(args) == 0
    with open(out / "robustness.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["plan"] for r in rows] == ["manual", "paper-staged", "paper-staged-robust"]
    assert set(rows[0]) == set(COLUMNS)
    for r in rows:
        assert int(r["n_scenarios"]) == 3 and float(r["completion_rate"]) == int(r["n_completed"]) / 3
        assert float(r["worst_completion_s"]) >= float(r["median_completion_s"])
        assert len(r["gains"].split()) == 18 and len(r["source_hash"]) == 64
    assert int(rows[1]["evaluations"]) == 6 * 5  # every stage at the minimum budget of 5
    md = (out / "robustness.md").read_text()
    assert "| paper-staged-robust | random | 1 |" in md and "3 scenarios of 'uncertain-10'" in md
    data = json.loads((out / "robustness.json").read_text())
    assert data["heldout"] == {"name": "uncertain-10", "n": 3, "seed": 1000}
    assert data["train"] == {"name": "uncertain-10", "n": 2, "seed": 0, "aggregate": "cvar:0.9"}
    assert data["provenance"]["libraries"]["numpy"] and len(data["rows"]) == 3
    assert all(r["provenance"]["source_hash"] == r["source_hash"] for r in data["rows"])  # each run's own record
    stored = sorted((out / "runs").iterdir())
    mtimes = [p.stat().st_mtime_ns for p in stored]
    capsys.readouterr()
    assert main([a for a in args if a != "--no-progress"]) == 0  # a rerun reuses every stored run
    assert "seed 0:" not in capsys.readouterr().out
    assert [p.stat().st_mtime_ns for p in sorted((out / "runs").iterdir())] == mtimes
    # a damaged run file (here the manual gains' flights) is moved aside and only its run is made again
    manual = next(p for p in stored if p.name.startswith("manual_"))
    truncated = manual.read_text()[:40]
    manual.write_text(truncated)
    assert main(args) == 0
    assert f"damaged run file {manual.name} (not valid JSON" in capsys.readouterr().out
    assert (out / "runs" / "damaged" / manual.name).read_text() == truncated
    assert json.loads(manual.read_text())["plan"] == "manual"
    assert [p.stat().st_mtime_ns for p in stored if p != manual] == [m for p, m in zip(stored, mtimes) if p != manual]
    assert len(json.loads((out / "robustness.json").read_text())["rows"]) == 3


@pytest.mark.slow
def test_uuv_bench_robustness_writes_into_the_results_folder_and_the_report_shows_it(tmp_path, capsys, no_design):
    from benchmarks.report import build_report
    from benchmarks.store import RecordStore
    from tests.benchmarks.handmade import records

    RecordStore(tmp_path).ensure_writable()
    for rec in records():
        RecordStore(tmp_path).write(rec)
    assert bench_main(["robustness", *TINY, "--optimizers", "random,", "--out", str(tmp_path)]) == 0
    folder = tmp_path / "robustness"
    assert {p.name for p in folder.iterdir()} >= {"robustness.csv", "robustness.json", "robustness.md", "runs"}
    out = capsys.readouterr().out
    assert f"report: {tmp_path / 'summary.md'}" in out  # records present: the report is rewritten
    summary = (tmp_path / "summary.md").read_text()
    section = summary.split("## Robustness", 1)[1].split("\n## ", 1)[0]
    assert "| paper-staged-robust | random | 1 |" in section
    assert ("uuv-bench robustness --seeds 1 --optimizers random --budget-scale 0.001 --scenarios uncertain-10 "
            f"--train-n 2 --heldout-n 3 --out {tmp_path}") in section
    assert build_report(tmp_path).read_text() == summary  # the report alone gives the same section


@pytest.mark.parametrize(
    "args, must_name",
    [
        (["--seeds", "0"], "--seeds: The 'seeds' parameter"),
        (["--optimizers", "tpe,cmaez"], "Did you mean 'cmaes'?"),
        (["--scenarios", "curents"], "--scenarios: "),
        (["--aggregate", "cvar:1.5"], "--aggregate: "),
        (["--heldout-n", "0"], "--heldout-n: "),
        (["--workers", "0"], "--workers: "),
    ],
)
def test_uuv_bench_robustness_bad_input_exits_with_code_2_and_writes_nothing(tmp_path, capsys, args, must_name):
    with pytest.raises(SystemExit) as exc:
        bench_main(["robustness", *args, "--out", str(tmp_path / "o")])
    assert exc.value.code == 2
    assert must_name in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
