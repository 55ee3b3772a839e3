"""Records say what they were computed with: library versions, CPU model and BLAS kernels (tuners.provenance)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tuners import provenance as tp


def test_machine_names_the_cpu_and_the_blas_kernels_of_this_process():
    m = tp.machine()
    assert isinstance(m["cpu"], str) and m["cpu"].strip() and m["cpu"] != "unknown"
    assert m["python"].count(".") == 2 and m["cpu_count"] >= 1
    blas = [p for p in m["blas"] if p["user_api"] == "blas"]
    assert blas, m["blas"]  # numpy's BLAS at least
    for pool in blas:
        for key in ("architecture", "internal_api", "version"):
            assert isinstance(pool[key], str) and pool[key], (key, pool)
        assert isinstance(pool["num_threads"], int) and pool["num_threads"] >= 1
    # the features numpy's ufuncs and numba's code are built for (not in the CPU's brand string)
    import numpy as np
    from llvmlite import binding

    assert m["simd"]["llvm_cpu"] == binding.get_host_cpu_name() and m["simd"]["llvm_cpu"]
    assert m["simd"]["numpy"]["found"] == np.show_config(mode="dicts")["SIMD Extensions"]["found"]


def test_the_kernel_forced_by_openblas_coretype_is_the_one_recorded():
    code = "import json; from tuners.provenance import machine; print(json.dumps(machine()))"
    env = {**os.environ, "OPENBLAS_CORETYPE": "Sandybridge"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120, check=True)
    m = json.loads(out.stdout)
    openblas = [p for p in m["blas"] if p["internal_api"] == "openblas"]
    if not openblas:
        pytest.skip("numpy is not linked against OpenBLAS here")
    assert m["openblas_coretype"] == "Sandybridge"
    assert all(p["architecture"] == "Sandybridge" for p in openblas), openblas


def test_library_versions_are_strings_or_none():
    v = tp.library_versions(["numpy", "no-such-distribution-xyz"])
    assert v["numpy"] and v["numpy"][0].isdigit() and v["no-such-distribution-xyz"] is None
    with pytest.raises(TypeError, match="'names' parameter of library_versions"):
        tp.library_versions("numpy")


def test_benchmark_records_carry_the_machine_beside_the_libraries():
    from benchmarks.provenance import provenance

    prov = provenance()
    assert prov["libraries"]["numpy"] and prov["machine"]["cpu"]
    assert any(p["architecture"] for p in prov["machine"]["blas"])


def test_a_uuv_tune_result_records_what_made_it(tmp_path):
    from tuners.cli import main
    from tuners.results import PlanResult

    plan = tmp_path / "p.toml"
    plan.write_text('name = "p"\n[[stages]]\nname = "yaw"\nenv = "UUVStep-yaw"\nenv_kwargs = { duration_s = 5.0 }\n'
                    "max_evaluations = 3\n")
    assert main(["--plan", str(plan), "--optimizer", "random", "--out", str(tmp_path / "o"), "--no-progress",
                 "--closing-cap", "20"]) == 0
    (path,) = (tmp_path / "o").glob("*/result.json")
    data = json.loads(path.read_text())
    assert data["provenance"]["machine"]["cpu"] and data["provenance"]["libraries"]["numpy"]
    assert PlanResult.load(path).plan == "p"  # the reader does not need it
