"""Records carry the code's provenance; records made by other code are reused with a warning or rerun."""

from __future__ import annotations

import json

import pytest

from benchmarks import provenance as P
from benchmarks.cli import main
from benchmarks.store import RecordStore
from tests.benchmarks.handmade import record_for
from tests.benchmarks.helpers import load_records, quick_args, quick_grid


def _tree(root):
    for pkg in P.PACKAGES:
        (root / pkg / "sub").mkdir(parents=True)
        (root / pkg / "__init__.py").write_text(f"# {pkg}\n")
        (root / pkg / "sub" / "m.py").write_text("x = 1\n")
    return root


def test_source_hash_changes_with_any_py_file_and_only_those(tmp_path):
    root = _tree(tmp_path)
    h0 = P.source_hash(root)
    assert len(h0) == 64 and h0 == P.source_hash(root)
    (root / "tuners" / "notes.txt").write_text("not source")
    (root / "tuners" / "__pycache__").mkdir()
    (root / "tuners" / "__pycache__" / "m.cpython-311.py").write_text("cache")
    (root / "tests").mkdir()
    (root / "tests" / "t.py").write_text("outside the packages")
    assert P.source_hash(root) == h0
    (root / "uuv_envs" / "sub" / "m.py").write_text("x = 2\n")
    h1 = P.source_hash(root)
    assert h1 != h0
    (root / "uuv_envs" / "sub" / "m.py").rename(root / "uuv_envs" / "sub" / "n.py")
    assert P.source_hash(root) not in (h0, h1)


def test_library_versions_none_when_not_installed(monkeypatch):
    monkeypatch.setattr(P, "LIBRARIES", ("numpy", "no-such-distribution-xyz"))
    v = P.library_versions()
    assert v["no-such-distribution-xyz"] is None
    import numpy

    assert v["numpy"] == numpy.__version__


def test_provenance_of_this_checkout_and_staleness():
    prov = P.provenance()
    assert len(prov["source_hash"]) == 64 and prov is P.provenance()  # computed once per process
    assert set(prov["libraries"]) == set(P.LIBRARIES)
    assert prov["version"] is not None
    assert not P.is_stale({"provenance": prov})
    assert P.is_stale({"provenance": {**prov, "source_hash": "0" * 64}})
    assert P.is_stale({}) and P.is_stale({"provenance": "x"})


@pytest.mark.slow
def test_stale_records_are_reused_with_a_warning_or_rerun_with_rerun_stale(tmp_path, capsys):
    root = tmp_path / "out"
    args = quick_args(root, "--workers", "1", "--seeds", "1", optimizers=["random"], plans=["paper-staged"])
    (spec,) = quick_grid(1, ["random"], ["paper-staged"])
    store = RecordStore(root)
    old = {**record_for(spec), "provenance": {**P.provenance(), "source_hash": "f" * 64}}
    path = store.write(old)
    assert main(args) == 0
    captured = capsys.readouterr()
    assert "warning: 1 finished record(s) were made by other code" in captured.err
    assert spec.key in captured.err and "--rerun-stale" in captured.err
    assert "1 runs in the grid, 1 already finished, 0 to run" in captured.out
    assert json.loads(path.read_text()) == json.loads(json.dumps(old))  # reused, untouched
    assert "made by 1 different" not in (root / "summary.md").read_text()

    assert main([*args, "--rerun-stale"]) == 0
    captured = capsys.readouterr()
    assert "1 record(s) made by other code moved into" in captured.err
    assert "1 runs in the grid, 0 already finished, 1 to run" in captured.out
    rec = load_records(root)[spec.key]
    assert rec["provenance"]["source_hash"] != "f" * 64 and rec["result"]["n_evaluations"] == 45
    assert json.loads((store.folder / "stale" / path.name).read_text()) == json.loads(json.dumps(old))  # kept aside
