"""Units of the benchmark grid, the record store and the executor."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import subprocess
import sys
import threading

import pytest

from benchmarks.execute import pending, run_grid
from benchmarks.grid import QUICK_SCALE, RunSpec, make_grid, run_one
from benchmarks.store import RecordStore
from tests.benchmarks.failing_optimizer import MESSAGE
from tests.benchmarks.handmade import record_for
from tests.benchmarks.helpers import REPO, outcome, record_files, stray_files

FAILING = "tests.benchmarks.failing_optimizer:Factory"


# ------------------------------------------------------------------------- RunSpec.key
def test_key_is_stable_across_instances_option_order_and_processes():
    a = RunSpec(optimizer="gp-bo", plan="paper-staged", seed=3, budget_scale=0.05, options={"a": 1, "b": [1, 2]})
    b = RunSpec(optimizer="gp-bo", plan="paper-staged", seed=3, budget_scale=0.05, options={"b": [1, 2], "a": 1})
    assert a.key == b.key == a.key
    code = ("from benchmarks.grid import RunSpec;"
            "print(RunSpec(optimizer='gp-bo', plan='paper-staged', seed=3, budget_scale=0.05, "
            "options={'b': [1, 2], 'a': 1}).key)")
    for hashseed in ("1", "12345"):
        res = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=600,
                             env={**os.environ, "PYTHONHASHSEED": hashseed}, check=True)
        assert res.stdout.strip() == a.key


def test_key_of_existing_results_does_not_change():
    """Pinned: a results folder written earlier must still be recognised (resumability across versions)."""
    spec = RunSpec(optimizer="random", plan="paper-staged", seed=0, budget_scale=QUICK_SCALE)
    assert spec.key == "paper-staged__random__seed0__2f20f63dcd"


def test_key_differs_when_any_field_differs():
    base = RunSpec(optimizer="random", plan="paper-staged", seed=0, budget_scale=1.0, options={"x": 1}, closing_cap_s=300.0)
    variants = {
        "optimizer": "cmaes",
        "plan": "paper-simultaneous",
        "seed": 1,
        "budget_scale": 0.5,
        "options": {"x": 2},
        "closing_cap_s": 100.0,
        "plan_digest": "0123456789ab",
        "full_budget": True,
    }
    assert set(variants) == {f.name for f in dataclasses.fields(RunSpec)}, "a field of RunSpec is not covered"
    keys = {base.key}
    for name, value in variants.items():
        k = dataclasses.replace(base, **{name: value}).key
        assert k != base.key, name
        keys.add(k)
    assert len(keys) == len(variants) + 1
    # more subtle differences
    assert dataclasses.replace(base, options={}).key != base.key
    assert dataclasses.replace(base, options={"x": 1, "y": None}).key != base.key
    # same file-safe prefix, other config
    assert RunSpec(optimizer="a-b", plan="p", seed=0).key != RunSpec(optimizer="a/b", plan="p", seed=0).key
    assert RunSpec(optimizer="random", plan="p", seed=1).key != RunSpec(optimizer="random", plan="p", seed=11).key


NASTY = [
    RunSpec(optimizer="tests.benchmarks.failing_optimizer:Factory", plan="paper-staged", seed=0),
    RunSpec(optimizer="random", plan="/tmp/my plans/a b.toml", seed=2),
    RunSpec(optimizer="random", plan="../../etc/passwd.toml", seed=0),
    RunSpec(optimizer="random", plan="C:\\plans\\x.toml", seed=0),
    RunSpec(optimizer="mod:attr", plan="a\tb\nc|d*e?f<g>h\"i'j.toml", seed=7),
]


@pytest.mark.parametrize("spec", NASTY, ids=range(len(NASTY)))
def test_key_is_file_safe(spec, tmp_path):
    key = spec.key
    assert re.fullmatch(r"[A-Za-z0-9._-]+", key), key
    assert key not in (".", "..")
    store = RecordStore(tmp_path)
    path = store.write(record_for(spec))
    assert path.parent == store.folder and path.name == f"{key}.json"
    assert store.status(key) == "ok"
    assert [p.name for p in store.folder.iterdir()] == [f"{key}.json"]


def test_key_fits_a_file_name_for_long_plan_paths(tmp_path):
    spec = RunSpec(optimizer="random", plan="/data/" + "nested-folder/" * 20 + "my_plan.toml", seed=0)
    assert len(spec.key.encode()) <= 255 - len(".json")
    RecordStore(tmp_path).write(record_for(spec))
    assert RecordStore(tmp_path).status(spec.key) == "ok"


# ------------------------------------------------------------------------- make_grid / pending
def test_make_grid_order_and_options():
    opts = {"cmaes": {"sigma0": 0.2}, "unused": {"a": 1}}
    grid = make_grid(["random", "cmaes"], ["paper-staged", "paper-simultaneous"], 2, budget_scale=0.05, options=opts)
    assert [(s.plan, s.seed, s.optimizer) for s in grid] == [
        (p, s, o) for p in ("paper-staged", "paper-simultaneous") for s in range(2) for o in ("random", "cmaes")
    ]
    assert all(s.budget_scale == 0.05 for s in grid)
    assert all(s.options == ({"sigma0": 0.2} if s.optimizer == "cmaes" else {}) for s in grid)
    assert len({s.key for s in grid}) == len(grid)
    opts["cmaes"]["sigma0"] = 0.9  # the specs hold copies
    assert all(s.options.get("sigma0", 0.2) == 0.2 for s in grid)


def test_pending_skips_ok_and_optionally_failed(tmp_path):
    specs = make_grid(["random", "cmaes", "tpe"], ["paper-staged"], 1)
    store = RecordStore(tmp_path)
    store.write(record_for(specs[0]))
    store.write(record_for(specs[1], "failed"))
    assert pending(specs, store) == [specs[1], specs[2]]
    assert pending(specs, store, retry_failed=False) == [specs[2]]
    # a corrupt record counts as missing
    store.path(specs[0].key).write_text('{"key": "trunc')
    assert store.status(specs[0].key) is None
    assert pending(specs, store, retry_failed=False) == [specs[0], specs[2]]
    # so does valid JSON of the wrong shape
    store.path(specs[1].key).write_text(json.dumps({**record_for(specs[1]), "result": {"stages": 3}}))
    assert store.status(specs[1].key) is None
    assert pending(specs, store, retry_failed=False) == specs


# ------------------------------------------------------------------------- RecordStore
def test_write_then_read_back(tmp_path):
    store = RecordStore(tmp_path / "root")
    spec0, spec1 = (RunSpec(optimizer="random", plan="paper-staged", seed=s) for s in (0, 1))
    rec = record_for(spec1)
    path = store.write(rec)
    assert path == tmp_path / "root" / "records" / f"{spec1.key}.json"
    assert json.loads(path.read_text()) == json.loads(json.dumps(rec))
    assert store.status(spec1.key) == "ok" and store.status("nope") is None
    store.write(record_for(spec1, "failed"))
    assert store.status(spec1.key) == "failed"
    store.write(record_for(spec0))
    assert [r["key"] for r in store.records()] == sorted([spec0.key, spec1.key])
    assert stray_files(store.root) == []


def test_records_skips_temp_and_corrupt_files_without_moving_them(tmp_path):
    store = RecordStore(tmp_path)
    spec = RunSpec(optimizer="random", plan="paper-staged", seed=0)
    store.write(record_for(spec))
    (store.folder / ".b-123.tmp").write_text('{"key": "b", "st')  # a temp file left by a kill
    (store.folder / "c.json").write_text('{"key": "c", "st')  # a truncated file
    assert [r["key"] for r in store.records()] == [spec.key]
    assert (store.folder / "c.json").exists()
    assert list(RecordStore(tmp_path / "empty").records()) == []


def test_failed_json_dump_leaves_no_file(tmp_path):
    store = RecordStore(tmp_path)
    with pytest.raises(TypeError):
        store.write({"key": "k", "status": "ok", "bad": object()})
    assert not store.path("k").exists()
    assert not store.folder.exists() or list(store.folder.iterdir()) == []


def test_failed_rewrite_keeps_previous_record(tmp_path):
    store = RecordStore(tmp_path)
    store.write({"key": "k", "status": "failed", "error": "first"})
    before = store.path("k").read_bytes()
    with pytest.raises(TypeError):
        store.write({"key": "k", "status": "ok", "bad": {1, 2}})
    assert store.path("k").read_bytes() == before
    assert [p.name for p in store.folder.iterdir()] == ["k.json"]


def test_interrupt_mid_write_leaves_no_partial_file(tmp_path, monkeypatch):
    import uuv_envs.fileio

    store = RecordStore(tmp_path)

    def interrupt(fd):  # the bytes are written, not yet on disk nor renamed into place
        raise KeyboardInterrupt

    monkeypatch.setattr(uuv_envs.fileio.os, "fsync", interrupt)
    with pytest.raises(KeyboardInterrupt):
        store.write({"key": "k", "status": "ok", "data": list(range(100))})
    monkeypatch.undo()
    assert not store.path("k").exists()
    assert list(store.folder.iterdir()) == []


def test_a_record_is_compact_json_and_an_ordinary_file(tmp_path):
    record = {"key": "k", "status": "ok", "x": [1.5, float("inf")], "name": "é"}
    path = RecordStore(tmp_path).write(record)
    assert path.read_bytes() == b'{"key":"k","status":"ok","x":[1.5,Infinity],"name":"\\u00e9"}'
    (tmp_path / "plain").write_text("")  # an ordinary new file, under the process's umask
    assert path.stat().st_mode & 0o777 == (tmp_path / "plain").stat().st_mode & 0o777


def test_scan_skips_the_temporary_file_of_a_write_in_progress(tmp_path):
    store = RecordStore(tmp_path)
    store.write(record_for(RunSpec(optimizer="random", plan="paper-staged", seed=0)))
    (store.folder / ".k-abc123.tmp.json").write_text('{"key": "k", "st')  # another process is writing it
    scan = store.scan(quarantine=True)
    assert len(scan.records) == 1 and scan.damaged == []
    assert (store.folder / ".k-abc123.tmp.json").exists()


def test_concurrent_reader_only_sees_complete_records(tmp_path):
    store = RecordStore(tmp_path)
    versions = [{"key": "big", "status": "ok", "v": v, "payload": [float(i) for i in range(150_000)]} for v in range(2)]
    store.write(versions[0])
    stop = threading.Event()
    seen: list[int] = []
    errors: list[str] = []

    def reader():
        while not stop.is_set():
            try:
                text = store.path("big").read_text()
            except FileNotFoundError:
                errors.append("record vanished")
                continue
            try:
                rec = json.loads(text)
            except json.JSONDecodeError:
                errors.append(f"partial record of {len(text)} chars")
                continue
            seen.append(rec["v"])

    t = threading.Thread(target=reader)
    t.start()
    try:
        for i in range(20):
            store.write(versions[i % 2])
    finally:
        stop.set()
        t.join(30)
    assert errors == []
    assert seen and set(seen) <= {0, 1}
    assert [p.name for p in store.folder.iterdir()] == ["big.json"]


def test_ensure_writable(tmp_path):
    store = RecordStore(tmp_path / "new" / "root")
    store.ensure_writable()
    assert store.folder.is_dir() and list(store.folder.iterdir()) == []
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OSError):
        RecordStore(blocker / "root").ensure_writable()


# ------------------------------------------------------------------------- run_one
@pytest.mark.parametrize(
    ("spec", "error"),
    [
        (RunSpec(optimizer="random", plan="no-such-plan", seed=0), "ValueError: The 'plan' parameter"),
        (RunSpec(optimizer="no-such-optimizer", plan="paper-staged", seed=0), "ValueError: The 'optimizer' parameter"),
        (RunSpec(optimizer="random", plan="paper-simultaneous", seed=0, budget_scale=QUICK_SCALE, options={"bogus": 1}), ""),
        (RunSpec(optimizer=FAILING, plan="paper-staged", seed=0, budget_scale=QUICK_SCALE), f"DeliberateError: {MESSAGE}"),
    ],
    ids=["plan", "optimizer", "options", "user-factory"],
)
def test_run_one_returns_failed_record_instead_of_raising(spec, error):
    rec = run_one(spec)
    assert rec["status"] == "failed"
    assert rec["error"].startswith(error), rec["error"]
    if spec.options:  # TypeError or ValueError (declared options): it names the option
        assert re.match(r"(TypeError|ValueError): .*bogus", rec["error"]), rec["error"]
    assert rec["key"] == spec.key and rec["spec"] == spec.to_dict()
    assert "Traceback (most recent call last)" in rec["traceback"]
    assert rec["traceback"].rstrip().splitlines()[-1].endswith(rec["error"])
    assert "result" not in rec
    assert rec["started"] <= rec["finished"]
    json.dumps(rec)  # storable


@pytest.mark.slow  # the session's quick grid through the pool (about 25 s) is made for this test alone in a fast run
def test_run_one_in_process_matches_the_pool(quick_pool):
    spec = RunSpec(optimizer="random", plan="paper-staged", seed=1, budget_scale=QUICK_SCALE)
    rec = json.loads(json.dumps(run_one(spec)))  # as stored (tuples become lists)
    assert rec["status"] == "ok"
    assert outcome(rec) == outcome(quick_pool["records"][spec.key])


# ------------------------------------------------------------------------- run_grid
@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_run_grid_writes_every_record_and_reports_each(tmp_path, workers):
    specs = [RunSpec(optimizer=FAILING, plan="paper-staged", seed=s, budget_scale=QUICK_SCALE) for s in range(3)]
    store = RecordStore(tmp_path)
    seen = []
    new = run_grid(specs, store, workers=workers, on_record=lambda r: seen.append((r["key"], store.status(r["key"]))))
    assert sorted(r["key"] for r in new) == sorted(s.key for s in specs)
    # on_record is called once per run, after its record is on disk
    assert sorted(seen) == sorted((s.key, "failed") for s in specs)
    assert [p.stem for p in record_files(tmp_path)] == sorted(s.key for s in specs)
    assert stray_files(tmp_path) == []
    assert run_grid([], store, workers=workers) == []


@pytest.mark.slow
def test_a_worker_that_dies_is_recorded_and_the_grid_goes_on(tmp_path):
    dies = RunSpec(optimizer="tests.benchmarks.failing_optimizer:Dies", plan="paper-simultaneous", seed=0,
                   budget_scale=QUICK_SCALE)
    rest = [RunSpec(optimizer=FAILING, plan="paper-staged", seed=s, budget_scale=QUICK_SCALE) for s in range(2)]
    store = RecordStore(tmp_path)
    new = run_grid([dies, *rest], store, workers=2)
    assert sorted(r["key"] for r in new) == sorted(s.key for s in [dies, *rest])
    rec = {r["key"]: r for r in new}
    assert rec[dies.key]["status"] == "failed" and rec[dies.key]["error"].startswith("worker process died")
    assert all(store.status(s.key) == "failed" for s in [dies, *rest])
    assert stray_files(tmp_path) == []


@pytest.mark.parametrize(
    ("kwargs", "exc", "text"),
    [
        ({"budget_scale": -1.0}, ValueError, "'budget_scale' parameter of RunSpec"),
        ({"budget_scale": "1"}, TypeError, "'budget_scale'"),
        ({"seed": -1}, ValueError, "'seed'"),
        ({"seed": 1.0}, TypeError, "'seed'"),
        ({"closing_cap_s": 0.0}, ValueError, "'closing_cap_s'"),
        ({"options": [1]}, TypeError, "'options'"),
        ({"optimizer": ""}, ValueError, "'optimizer'"),
        ({"plan": None}, TypeError, "'plan'"),
    ],
)
def test_run_spec_checks_types_and_ranges(kwargs, exc, text):
    base = {"optimizer": "random", "plan": "paper-staged", "seed": 0}
    with pytest.raises(exc, match=text):
        RunSpec(**{**base, **kwargs})
    with pytest.raises(TypeError):
        RunSpec("random", "paper-staged", 0)  # keyword-only
