"""What the report says about its records: the commands that regenerate them, and their provenance."""

from __future__ import annotations

import json
import shlex
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.grid import DEFAULT_OPTIMIZERS
from benchmarks.report.document import Block, Bullets, Code, Item, Paragraph, Strong
from tuners.paper import SIMULTANEOUS, STAGED

__all__ = ["grid_command", "robustness_command", "provenance_blocks", "machine_label", "ROBUSTNESS_FOLDER"]

#: Where ``uuv-bench robustness --out ROOT`` writes its table, inside ROOT.
ROBUSTNESS_FOLDER = "robustness"


def grid_command(records: Sequence[dict[str, Any]], root: Path) -> str:
    """The ``uuv-bench`` command that regenerates the grid these records came from.

    Runs with and without ``--full-budget`` need a command each; they are joined by ``&&``.
    """
    specs = [r["spec"] for r in records]
    if not specs:
        return f"uuv-bench report {shlex.quote(str(root))}"
    full = [r for r in records if r["spec"].get("full_budget")]
    if full and len(full) < len(records):
        rest = [r for r in records if not r["spec"].get("full_budget")]
        return grid_command(rest, root) + " && " + grid_command(full, root)
    opts = sorted({s["optimizer"] for s in specs},
                  key=lambda o: (DEFAULT_OPTIMIZERS.index(o) if o in DEFAULT_OPTIMIZERS else len(DEFAULT_OPTIMIZERS), o))
    names = {s["plan"] for s in specs}
    plans = [p for p in (STAGED, SIMULTANEOUS) if p in names] + sorted(names - {STAGED, SIMULTANEOUS})
    seeds = max(int(s["seed"]) for s in specs) + 1
    argv = ["--optimizers", ",".join(opts), "--plans", ",".join(plans), "--seeds", str(seeds)]
    scales = sorted({float(s.get("budget_scale", 1.0)) for s in specs})
    if len(scales) == 1 and scales != [1.0]:
        argv += ["--budget-scale", f"{scales[0]!r}"]
    opt_sets = {s["optimizer"]: s.get("options") for s in specs if s.get("options")}
    if opt_sets:
        argv += ["--options", json.dumps(opt_sets, sort_keys=True, separators=(",", ":"))]
    if full:
        argv.append("--full-budget")
    return "uuv-bench " + shlex.join([*argv, "--out", str(root)])


def robustness_command(data: dict[str, Any] | None, root: Path) -> str:
    """The ``uuv-bench robustness`` command that makes (or remakes) the table in ``root``."""
    if data is None:
        return f"uuv-bench robustness --seeds 10 --optimizers tpe,cmaes --out {shlex.quote(str(root))}"
    tuned = [r for r in data["rows"] if r.get("plan") != "manual"]
    opts = list(dict.fromkeys(str(r["optimizer"]) for r in tuned)) or ["tpe", "cmaes"]
    seeds = max((int(r["seed"]) for r in tuned), default=9) + 1
    argv = ["--seeds", str(seeds), "--optimizers", ",".join(opts)]
    h, t = data.get("heldout", {}), data.get("train", {})
    defaults = (("--budget-scale", data.get("budget_scale"), 1.0), ("--scenarios", h.get("name"), "all"),
                ("--aggregate", t.get("aggregate"), "cvar:0.9"), ("--train-n", t.get("n"), 16),
                ("--heldout-n", h.get("n"), 200), ("--heldout-seed", h.get("seed"), 1000))
    for flag, value, default in defaults:
        if value is not None and value != default:
            argv += [flag, f"{value:g}" if isinstance(value, float) else str(value)]
    return "uuv-bench robustness " + shlex.join([*argv, "--out", str(root)])


def machine_label(machine: dict[str, Any]) -> str:
    """'CPU, cores, LLVM target, BLAS kernels' of a record's machine (GP trajectories depend on the BLAS kernel)."""
    blas = sorted({f"{b.get('internal_api')} {b.get('version')} ({b.get('architecture')})"
                   for b in machine.get("blas") or () if b.get("user_api") == "blas"})
    simd = machine.get("simd") if isinstance(machine.get("simd"), dict) else {}
    target = f", LLVM target {simd['llvm_cpu']}" if simd.get("llvm_cpu") else ""
    return (f"{machine.get('cpu')} ({machine.get('machine')}, {machine.get('cpu_count')} cores{target}), BLAS "
            + (", ".join(blas) or "unknown"))


def provenance_blocks(records: Sequence[dict[str, Any]]) -> list[Block]:
    """Which source (sha256 prefix) and library versions made the records; a warning when they differ."""
    def prov(r: dict[str, Any]) -> dict[str, Any]:
        return r.get("provenance") if isinstance(r.get("provenance"), dict) else {}

    hashes = Counter(prov(r).get("source_hash") for r in records)
    out: list[Block] = []
    if len(hashes) > 1:
        out.append(Paragraph((Strong((f"Warning: these records were made by {len(hashes)} different versions of the "
                                      "code",)), "; ", *_code("uuv-bench --rerun-stale"),
                              " reruns those not made by the current checkout.")))
    items = []
    for h, n in hashes.most_common():
        items.append(Item((f"{n} record(s) made by ", *(("no recorded source (made before records carried "
                                                         "provenance)",) if h is None else
                                                        ("source ", *_code(str(h)[:16]))))))
    libs = Counter(tuple(sorted((prov(r).get("libraries") or {}).items())) for r in records if prov(r))
    for libset, n in libs.most_common():
        items.append(Item((f"{n} record(s) with " + ", ".join(f"{k} {v}" for k, v in libset),)))
    machines = Counter(machine_label(prov(r)["machine"]) for r in records if isinstance(prov(r).get("machine"), dict))
    for label, n in machines.most_common():
        items.append(Item((f"{n} record(s) on {label}",)))
    if items:
        out.append(Bullets(tuple(items)))
    return out


def _code(text: str) -> tuple[Code]:
    return (Code(text),)
