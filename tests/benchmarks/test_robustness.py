"""The robustness benchmark: a tiny grid end to end, its CSV and markdown, and resume (issue 9)."""

from __future__ import annotations

import csv

from benchmarks.robustness import COLUMNS, main


def test_tiny_robustness_grid_writes_the_table_and_resumes(tmp_path, capsys):
    out = tmp_path / "rb"
    args = ["--seeds", "1", "--optimizers", "random", "--budget-scale", "0.001", "--train-n", "2",
            "--heldout-n", "3", "--scenarios", "uncertain-10", "--out", str(out)]
    assert main(args) == 0
    with open(out / "robustness.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["plan"] for r in rows] == ["manual", "paper-staged", "paper-staged-robust"]
    assert set(rows[0]) == set(COLUMNS)
    for r in rows:
        assert 0.0 <= float(r["completion_rate"]) <= 1.0
        assert float(r["worst_completion_s"]) >= float(r["median_completion_s"])
        assert len(r["gains"].split()) == 18
    assert int(rows[1]["evaluations"]) == 6 * 5  # every stage at the minimum budget of 5
    md = (out / "robustness.md").read_text()
    assert "| paper-staged-robust | random | 1 |" in md and "3 scenarios of 'uncertain-10'" in md
    stored = sorted((out / "runs").iterdir())
    mtimes = [p.stat().st_mtime_ns for p in stored]
    capsys.readouterr()
    assert main(args) == 0  # a rerun reuses every stored run
    assert "seed 0:" not in capsys.readouterr().out
    assert [p.stat().st_mtime_ns for p in sorted((out / "runs").iterdir())] == mtimes
