"""benchmarks.studies.problem_table: the instance table's best known values are merged, never worsened,
and each names what found it and the command."""

from __future__ import annotations

import json

from benchmarks.studies import problem_table
from tuners.problems import get

ROLL = "vita1/paper-staged/roll"


def test_a_best_known_value_is_replaced_only_by_a_lower_one(tmp_path):
    out = tmp_path / "problems.json"
    problem_table.main(["--instances", ROLL, "--optimizers", "random", "--budget-scale", "0.02", "--timing", "1",
                        "--out", str(out)])
    first = json.loads(out.read_text())["instances"][ROLL]["best_known"]
    assert first["found_by"] in ("manual", "random seed 0") and first["budget"] in (1, 4)
    assert "--instances" in first["command"] and "--out" not in first["command"] and str(tmp_path) not in first["command"]
    f = get(ROLL).function()
    assert f(first["gains"]) == first["value"]  # the gains give the value
    # a worse run leaves it; a better one replaces it
    data = json.loads(out.read_text())
    data["instances"][ROLL]["best_known"]["value"] = first["value"] - 1.0
    out.write_text(json.dumps(data))
    problem_table.main(["--instances", ROLL, "--optimizers", "random", "--budget-scale", "0.02", "--timing", "1",
                        "--out", str(out)])
    assert json.loads(out.read_text())["instances"][ROLL]["best_known"]["value"] == first["value"] - 1.0
    data["instances"][ROLL]["best_known"]["value"] = first["value"] + 10.0
    out.write_text(json.dumps(data))
    problem_table.main(["--instances", ROLL, "--optimizers", "random", "--budget-scale", "0.02", "--timing", "1",
                        "--out", str(out)])
    assert json.loads(out.read_text())["instances"][ROLL]["best_known"]["value"] == first["value"]


def test_a_robust_square_without_runs_flies_its_twins_best_gains():
    twin = get("vita1/paper-simultaneous/square").best_known
    src = problem_table.Source(twin.gains, twin.found_by, "vita1/paper-simultaneous/square", twin.budget)
    cands = problem_table._candidates("vita1/paper-simultaneous-robust/square", [], 0, 0, [src])
    assert len(cands) == 2  # the manual gains and the twin's, each flown once (both complete the square)
    by_twin = [c for c in cands if c["found_on"] == "vita1/paper-simultaneous/square"]
    assert by_twin and by_twin[0]["gains"] == list(twin.gains) and by_twin[0]["budget"] == twin.budget


def test_the_markdown_table_lists_every_instance(capsys):
    problem_table.main(["--markdown"])
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 + 64 and lines[2].startswith("| `vita1/paper-staged/roll` | 3 | ln IAE |")
