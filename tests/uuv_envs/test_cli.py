"""The ``uuv-envs`` command."""

from __future__ import annotations

import json
import math

import pytest

from uuv_envs import ENV_IDS, MANUAL_GAINS
from uuv_envs.cli import main

REFERENCE_MANUAL_STEP_IAE = {"x": 5.2481, "y": 5.3761, "z": 3.3246, "roll": 4.4207, "pitch": 4.4659, "yaw": 4.6279}


@pytest.fixture
def no_figures(monkeypatch):
    """Skip the (slow) PNG rendering where a test only looks at the numbers."""
    import uuv_envs.plotting

    saved = []
    monkeypatch.setattr(uuv_envs.plotting, "save_trail", lambda path, trail, task, **kw: saved.append((path, trail)))
    return saved


def _strict_json(text: str):
    def reject(token):
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=reject)


@pytest.mark.slow
def test_default_run_writes_table_json_and_figures(tmp_path, capsys):
    assert main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for env_id in ENV_IDS:
        assert env_id in out
    data = json.loads((tmp_path / "evaluation.json").read_text())
    assert data["gains"] == MANUAL_GAINS.tolist()
    rows = data["rows"]
    assert [r["env"] for r in rows] == list(ENV_IDS)
    assert len(rows) == 7
    for r in rows:
        assert set(r) == {"env", "cost", "log_cost", "completed", "completion_time_s", "crashed", "wall_ms"}
        assert not r["crashed"]
        if r["env"] == "UUVSquare":
            assert r["completed"] and abs(r["completion_time_s"] - 158.9) <= 0.3  # the 300 s closing cap
        else:
            expected = REFERENCE_MANUAL_STEP_IAE[r["env"].split("-")[1]]
            assert abs(r["cost"] - expected) / expected <= 5e-4
            assert r["log_cost"] == pytest.approx(math.log(r["cost"]))
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs == sorted(f"{e}.png" for e in ENV_IDS)
    for p in tmp_path.glob("*.png"):
        assert p.read_bytes()[:4] == b"\x89PNG"


def test_evaluation_json_is_standard_json_when_the_square_is_not_completed(tmp_path, no_figures):
    assert main(["--out", str(tmp_path), "--square-cap", "10"]) == 0
    text = (tmp_path / "evaluation.json").read_text()
    rows = json.loads(text)["rows"]  # Python's lenient parser reads it ...
    assert rows[-1]["env"] == "UUVSquare" and not rows[-1]["completed"]
    _strict_json(text)  # ... a standard one does not


def test_custom_gains(tmp_path, capsys, no_figures):
    gains = ",".join(["0"] * 18)
    assert main(["--out", str(tmp_path), "--gains", gains, "--square-cap", "5"]) == 0
    rows = json.loads((tmp_path / "evaluation.json").read_text())["rows"]
    assert json.loads((tmp_path / "evaluation.json").read_text())["gains"] == [0.0] * 18
    yaw = next(r for r in rows if r["env"] == "UUVStep-yaw")
    assert yaw["cost"] == pytest.approx(19.0 * 5.0, rel=1e-3)  # nobody answers the 5 deg step
    assert "-" in capsys.readouterr().out  # the uncompleted square shows no completion time
    assert len(no_figures) == 7 and all(trail is not None for _, trail in no_figures)


@pytest.mark.parametrize(
    "argv",
    [
        ["--gains", "1,2,3"],
        ["--gains", "a,b,c"],
        ["--gains", ",".join(["1"] * 17 + ["nan"])],
        ["--gains", ",".join(["1"] * 17 + ["inf"])],
        ["--gains", ",".join(["1"] * 19)],
        ["--square-cap", "0"],
        ["--square-cap", "-5"],
        ["--square-cap", "nan"],
        ["--bogus"],
    ],
)
def test_bad_arguments_exit_with_code_2(tmp_path, argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--out", str(tmp_path), *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "usage: uuv-envs" in err
    if argv[0] == "--gains":
        assert "--gains must be 18" in err
    assert not (tmp_path / "evaluation.json").exists()


def test_unwritable_out_folder_exits_with_code_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(SystemExit) as exc:
        main(["--out", str(blocker / "sub")])
    assert exc.value.code == 2 and "--out" in capsys.readouterr().err
