"""The measured Lipschitz constants ``safe-bo`` assumes (``tuners/data/lipschitz.json``, :mod:`tuners.gp.lipschitz`).

The reference of the constants is the plant itself: slopes of the envelope metrics measured on a
*different* sample of the box (other Sobol seeds, another neighbour count) must stay below the
shipped constants, which are twice the largest slope of the table's own sample. A slope between
sample points is a lower bound of the true constant, so this can fail (a steeper place the
table's sample missed by more than the margin), and it does on one box: the BlueROV2's pitch
error growth (marked, strict).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import tuners
from benchmarks.studies import lipschitz_table
from tuners.gp.lipschitz import TABLE_PATH, load_table, stage_constants
from tuners.loop import StageContext
from tuners.plans.catalogue import builder
from tuners.problems.instances import stage_instance
from uuv_envs.gains import DOFS
from uuv_envs.vehicles import VEHICLE_NAMES, get_vehicle


def context(vehicle: str, loop: str, **changes) -> StageContext:
    st = stage_instance(builder("staged")(vehicle), loop)
    return StageContext.build(dataclasses.replace(st, **changes) if changes else st)


def test_the_table_covers_every_shipped_vehicle_and_step_loop_with_its_box():
    table = load_table()
    for v in VEHICLE_NAMES:
        for loop in DOFS:
            entry = table[v][loop]
            np.testing.assert_array_equal(entry["box"], get_vehicle(v).box((loop,)))
            assert set(entry["metrics"]) == {"overshoot", "error_growth"}
            for rec in entry["metrics"].values():
                assert rec["constant"] == pytest.approx(2.0 * rec["max_slope"])
                assert 0.0 < rec["p99_slope"] <= rec["max_slope"]
    data = json.loads(TABLE_PATH.read_text(encoding="utf-8"))
    assert data["command"].startswith("python -m benchmarks.studies.lipschitz_table")
    assert "--out" not in data["command"]
    assert {"version", "libraries", "machine"} <= set(data["provenance"])


def test_attitude_boxes_are_steeper_than_position_boxes():
    """The reason for a constant per box: on the VITA-1 the overshoot's slope is tens of times larger on attitude."""
    m = {loop: load_table()["vita1"][loop]["metrics"]["overshoot"]["max_slope"] for loop in DOFS}
    assert min(m["roll"], m["pitch"], m["yaw"]) > 10 * max(m["x"], m["y"], m["z"])


def _independent_check(vehicle: str, loop: str, n: int) -> None:
    fresh = lipschitz_table.measure_stage(vehicle, loop, n_box=n // 3, n_corner=2 * n // 3, neighbours=4, seed=7)
    shipped = load_table()[vehicle][loop]["metrics"]
    for metric, rec in fresh["metrics"].items():
        assert rec["max_slope"] <= shipped[metric]["constant"], (vehicle, loop, metric, rec["max_slope"])


# one loop in the quick subset (x, the cheaper one); roll, 5-12 s, in the full suite, which also checks
# every loop on a sample twice this size (below)
@pytest.mark.parametrize("vehicle, loop", [pytest.param("vita1", "roll", marks=pytest.mark.slow), ("vita1", "x")])
def test_the_constants_bound_the_slopes_of_an_independent_sample(vehicle, loop):
    _independent_check(vehicle, loop, 768)


#: Where the check fails: on the BlueROV2's pitch box the independent sample finds an error-growth
#: slope of 119.5 against the constant 111.0 (twice the table sample's 55.5), so there the margin
#: of 2 is not a bound (docs/results/safe-bo-0.7.md section 1). Strict: a table that fixes it
#: must drop this mark.
_KNOWN_FAILURE = pytest.mark.xfail(strict=True, reason="BlueROV2 pitch error growth: 119.5 > 111.0")


@pytest.mark.slow
@pytest.mark.parametrize("vehicle, loop", [
    pytest.param(v, loop, marks=_KNOWN_FAILURE) if (v, loop) == ("bluerov2-heavy", "pitch") else (v, loop)
    for v in VEHICLE_NAMES for loop in DOFS
])
def test_the_constants_bound_the_slopes_of_an_independent_sample_everywhere(vehicle, loop):
    _independent_check(vehicle, loop, 1536)


def test_stage_constants_of_a_shipped_step_stage_are_the_tables():
    ctx = context("vita1", "x")
    table = load_table()["vita1"]["x"]["metrics"]
    assert stage_constants(ctx) == {k: r["constant"] for k, r in table.items()}


def test_a_narrower_box_scales_the_constant_by_the_largest_width_ratio():
    box = get_vehicle("vita1").box(("x",))
    half = tuple((float(lo), float(lo + (hi - lo) * f)) for (lo, hi), f in zip(box, (0.5, 0.25, 0.5)))
    ctx = context("vita1", "x", box=half)
    table = load_table()["vita1"]["x"]["metrics"]
    assert stage_constants(ctx) == pytest.approx({k: 0.5 * r["constant"] for k, r in table.items()})


def test_stages_the_table_does_not_describe_get_nothing():
    # the square, a scenario set, a log box, and a vehicle that reuses a shipped name with other numbers
    square = StageContext.build(builder("simultaneous")("vita1").stages[0])
    assert stage_constants(square) == {}
    st = stage_instance(builder("staged")("vita1"), "x")
    robust = dataclasses.replace(st, env_kwargs={**st.env_kwargs, "scenarios": {"name": "all", "n": 2, "seed": 0}})
    assert stage_constants(StageContext.build(robust)) == {}
    ctx = context("vita1", "x")
    logbox = dataclasses.replace(ctx, space=dataclasses.replace(ctx.space, scale=("log", "linear", "linear")))
    assert stage_constants(logbox) == {}
    other = dataclasses.replace(get_vehicle("vita1"), manual_gains=tuple(np.asarray(get_vehicle("vita1").manual_gains) * 1.5))
    assert other.name == "vita1" and other != get_vehicle("vita1")
    env = ctx.env
    fake = dataclasses.replace(ctx, env=type("E", (), {"vehicle": other, "dof": env.dof, "plant": env.plant,
                                                      "cost_function": env.cost_function})())
    assert stage_constants(fake) == {}


def test_safe_bo_uses_the_measured_constants_by_default_and_250_elsewhere():
    ctx = context("vita1", "x")
    opt = tuners.make_optimizer("safe-bo", context=ctx, seed=0)
    table = load_table()["vita1"]["x"]["metrics"]
    assert opt._lipschitz_of("overshoot") == table["overshoot"]["constant"]
    assert opt._lipschitz_of("error_growth") == table["error_growth"]["constant"]
    assert opt._lipschitz_of("cross_track") == tuners.backends.safe_bo.DEFAULT_LIPSCHITZ
    fixed = tuners.make_optimizer("safe-bo", context=ctx, seed=0, lipschitz=250.0)
    assert fixed.measured_lipschitz == {} and fixed._lipschitz_of("overshoot") == 250.0


def test_a_lipschitz_string_other_than_measured_is_refused():
    with pytest.raises(ValueError, match=r"The 'lipschitz' parameter of SafeBO must be 'measured'.*Got 'measure'"):
        tuners.check_options("safe-bo", {"lipschitz": "measure"})


def test_the_study_writes_its_command_without_out_and_its_provenance(tmp_path, capsys):
    out = tmp_path / "lip.json"
    assert lipschitz_table.main(["--vehicles", "vita1", "--loops", "z", "--n-box", "16", "--n-corner", "16",
                                 "--out", str(out)]) == 0
    data = json.loads(out.read_text(encoding="utf-8"))
    assert data["command"] == "python -m benchmarks.studies.lipschitz_table --vehicles vita1 --loops z --n-box 16 --n-corner 16"
    rec = data["vehicles"]["vita1"]["z"]["metrics"]["overshoot"]
    assert rec["constant"] == pytest.approx(2.0 * rec["max_slope"]) and rec["max_slope"] > 0
    for bad, match in ((["--vehicles", "nemo"], "not a shipped vehicle"), (["--loops", "surge"], "not a loop"),
                       (["--margin", "0.5"], "at least 1")):
        with pytest.raises(SystemExit):
            lipschitz_table.main([*bad, "--out", str(out)])
        assert match in capsys.readouterr().err
