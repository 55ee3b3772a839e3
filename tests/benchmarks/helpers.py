"""Helpers of the ``benchmarks`` (uuv-bench) tests."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from benchmarks.grid import QUICK_SCALE, make_grid
from benchmarks.report import CSV_FILES as _CSV

REPO = Path(__file__).resolve().parents[2]

OPTIMIZERS = ["random", "cmaes"]
PLANS = ["paper-staged", "paper-simultaneous"]
#: The tables build_report writes (summary.md aside).
CSV_FILES = list(_CSV)
PNG_FILES = [
    *(f"curves_{p}_{x}.png" for p in PLANS for x in ("evals", "time")),
    *(f"ecdf_{p}.png" for p in PLANS),
    "profiles.png",
    "winrate.png",
]
#: Timing and provenance fields of a record: legitimately differ between two executions (the
#: source hash too: other work edits the tree between the executions a test compares).
TIMING_KEYS = {"sim_time_s", "opt_time_s", "wall_time_s", "host", "started", "finished", "provenance"}


def quick_args(out: Path, *extra: str, optimizers=OPTIMIZERS, plans=PLANS) -> list[str]:
    return ["--quick", "--optimizers", ",".join(optimizers), "--plans", ",".join(plans), "--out", str(out),
            "--no-progress", *extra]


def quick_grid(seeds: int = 2, optimizers=OPTIMIZERS, plans=PLANS):
    return make_grid(list(optimizers), list(plans), seeds, budget_scale=QUICK_SCALE)


def record_files(root: Path) -> list[Path]:
    """Complete record files (``<key>.json``) under ``root/records``."""
    folder = Path(root) / "records"
    return sorted(p for p in folder.glob("*.json") if not p.name.startswith(".")) if folder.exists() else []


def stray_files(root: Path) -> list[Path]:
    """Anything in ``root/records`` that is not a complete ``<key>.json`` record (temp files, probes)."""
    folder = Path(root) / "records"
    if not folder.exists():
        return []
    return sorted(p for p in folder.iterdir() if p.name.startswith(".") or p.suffix != ".json")


def load_records(root: Path) -> dict[str, dict[str, Any]]:
    out = {}
    for p in record_files(root):
        rec = json.loads(p.read_text())
        assert rec["key"] == p.stem, f"{p.name} holds the record of {rec['key']}"
        out[p.stem] = rec
    return out


def strip_timing(obj: Any) -> Any:
    """``obj`` without the timing/provenance fields, recursively."""
    if isinstance(obj, dict):
        return {k: strip_timing(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, list):
        return [strip_timing(v) for v in obj]
    return obj


def outcome(rec: dict[str, Any]) -> dict[str, Any]:
    """What must be identical between two executions of the same spec (no timings)."""
    assert rec["status"] == "ok", rec.get("error")
    r = rec["result"]
    return {
        "key": rec["key"],
        "spec": rec["spec"],
        "stages": [
            {
                "stage": s["stage"],
                "evaluations": [(e["index"], e["gains"], e["cost"], e["log_cost"], e["crashed"], e["completed"])
                                for e in s["evaluations"]],
                "best": (s["best_index"], s["best_gains"], s["full_gains"], s["best_cost"], s["best_log_cost"]),
                "stop": (s["stop_reason"], s["threshold_reached"], s["max_evaluations"]),
            }
            for s in r["stages"]
        ],
        "final_gains": r["final_gains"],
        "closing": [strip_timing(c) for c in r["closing"]],
        # everything else of the record, timings removed (catches fields the list above forgets)
        "rest": strip_timing(rec),
    }


def snapshot(root: Path, names) -> dict[str, bytes]:
    return {n: (Path(root) / n).read_bytes() for n in names}
