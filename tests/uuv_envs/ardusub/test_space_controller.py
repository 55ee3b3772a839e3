"""ArduSub's tuned parameters as a search space (uuv_envs.ardusub.space) and the controller that packs them (controller.py).

The ranges and defaults below are written by hand from ArduSub 4.7.0-dev's own files: the ``@Range``
lines of ``libraries/AC_AttitudeControl/AC_AttitudeControl_Sub.cpp``, ``AC_AttitudeControl.cpp`` and
``AC_PosControl.cpp``, the defaults of ``AC_AttitudeControl_Sub.h`` and ``AC_PosControl.cpp``, and the
controller lines of ``Tools/autotest/default_params/sub.parm``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uuv_envs.ardusub.controller import ArduSubController, TunedPacking, default_vector
from uuv_envs.ardusub.parameters import PARAMETERS, firmware_name, parameter
from uuv_envs.ardusub.space import (
    ENV_GROUPS,
    GROUPS,
    SITL_DEFAULTS,
    TUNED,
    check_groups,
    group_slots,
    tuned_box,
)
from uuv_envs.kernel import ardusub_layout as L
from uuv_envs.vehicles import get_vehicle

#: ArduSub's SITL defaults of the 21 tuned parameters, in TUNED order: the rate and angle gains are the firmware's
#: (AC_ATC_SUB_RATE_RP_P 0.135, _I 0.090, _D 0.0036; AC_ATC_SUB_RATE_YAW_P 0.180, _I 0.018, _D 0; AC_ATC_SUB_ANGLE_P 6),
#: the depth and position gains sub.parm's (PSC_POSZ_P 3, PSC_VELZ_P 8, PSC_ACCZ_P 2, PSC_ACCZ_I 4, PSC_POSXY_P 2.5,
#: PSC_VELXY_P 5.0, PSC_VELXY_I 0.5, PSC_VELXY_D 0.8) and PSC_ACCZ_D the firmware's 0
SITL_TUNED = (
    0.135, 0.090, 0.0036,
    0.135, 0.090, 0.0036,
    0.180, 0.018, 0.0,
    6.0, 6.0, 6.0,
    3.0, 8.0, 2.0, 4.0, 0.0,
    2.5, 5.0, 0.5, 0.8,
)  # fmt: skip


# ---------------------------------------------------------------------------- the tuned parameters
def test_tuned_has_21_distinct_known_names():
    assert len(TUNED) == 21 and len(set(TUNED)) == 21
    known = {p.name for p in PARAMETERS}
    assert set(TUNED) <= known


def test_groups_partition_tuned_in_order():
    flat = [n for names in GROUPS.values() for n in names]
    assert tuple(flat) == TUNED  # every name once, in the groups' order
    assert sum(len(v) for v in GROUPS.values()) == 21
    assert set(GROUPS) == {"rate_roll", "rate_pitch", "rate_yaw", "angle_roll", "angle_pitch", "angle_yaw", "depth",
                           "horizontal"}
    assert GROUPS["depth"] == ("PSC_POSZ_P", "PSC_VELZ_P", "PSC_ACCZ_P", "PSC_ACCZ_I", "PSC_ACCZ_D")
    assert GROUPS["horizontal"] == ("PSC_POSXY_P", "PSC_VELXY_P", "PSC_VELXY_I", "PSC_VELXY_D")


def test_group_slots_index_tuned():
    for g, names in GROUPS.items():
        assert [TUNED[i] for i in group_slots((g,))] == list(names)
    assert sorted(group_slots(tuple(GROUPS))) == list(range(21))


def test_env_groups_are_the_stepped_axis_loops():
    assert ENV_GROUPS == {
        "roll": ("rate_roll", "angle_roll"),
        "pitch": ("rate_pitch", "angle_pitch"),
        "yaw": ("rate_yaw", "angle_yaw"),
        "z": ("depth",),
        "x": ("horizontal",),
        "y": ("horizontal",),
        "square": tuple(GROUPS),
    }


def test_check_groups_orders_and_refuses():
    assert check_groups(["angle_roll", "rate_roll"], "T") == ("rate_roll", "angle_roll")
    with pytest.raises(ValueError, match="Did you mean 'horizontal'"):
        check_groups(("horizontl",), "T")
    with pytest.raises(ValueError, match="distinct"):
        check_groups(("depth", "depth"), "T")
    with pytest.raises(ValueError, match="distinct"):
        check_groups((), "T")
    with pytest.raises(TypeError):
        check_groups("depth", "T")


# ---------------------------------------------------------------------------- ranges
def test_tuned_box_rows_are_the_parameters_ranges():
    box = tuned_box()
    assert box.shape == (21, 2)
    assert [tuple(r) for r in box] == [(parameter(n).low, parameter(n).high) for n in TUNED]
    assert np.all(box[:, 0] < box[:, 1])
    sub = tuned_box(("depth", "rate_yaw"))
    assert [tuple(r) for r in sub] == [(parameter(n).low, parameter(n).high) for n in GROUPS["depth"] + GROUPS["rate_yaw"]]


@pytest.mark.parametrize(
    "name, low, high",
    [
        ("ATC_RAT_RLL_P", 0.0, 0.30),  # AC_AttitudeControl_Sub.cpp: RAT_RLL_P @Range: 0.0 0.30
        ("ATC_RAT_RLL_I", 0.0, 0.5),  # RAT_RLL_I @Range: 0.0 0.5
        ("ATC_RAT_RLL_D", 0.0, 0.02),  # RAT_RLL_D @Range: 0.0 0.02
        ("ATC_RAT_YAW_P", 0.0, 0.50),  # RAT_YAW_P @Range: 0.0 0.50
        ("ATC_RAT_YAW_I", 0.0, 0.05),  # RAT_YAW_I @Range: 0.0 0.05
        ("PSC_POSZ_P", 1.0, 3.0),  # AC_PosControl.cpp: _POSZ_P @Range: 1.000 3.000
        ("PSC_VELZ_P", 1.0, 8.0),  # _VELZ_P @Range: 1.000 8.000
        ("PSC_ACCZ_P", 0.2, 1.5),  # _ACCZ_P @Range: 0.200 1.500
        ("PSC_ACCZ_I", 0.0, 3.0),  # _ACCZ_I @Range: 0.000 3.000
        ("PSC_ACCZ_D", 0.0, 0.4),  # _ACCZ_D @Range: 0.000 0.400
        ("PSC_POSXY_P", 0.5, 2.0),  # _POSXY_P @Range: 0.500 2.000
        ("PSC_VELXY_P", 0.1, 6.0),  # _VELXY_P @Range: 0.1 6.0
        ("PSC_VELXY_I", 0.02, 1.0),  # _VELXY_I @Range: 0.02 1.00
        ("PSC_VELXY_D", 0.0, 1.0),  # _VELXY_D @Range: 0.00 1.00
    ],
)
def test_documented_ranges_by_hand(name, low, high):
    i = TUNED.index(name)
    assert tuple(tuned_box()[i]) == (low, high)


@pytest.mark.parametrize("name, low, high", [("ATC_ANG_RLL_P", 0.0, 12.0), ("ATC_ANG_PIT_P", 0.0, 12.0),
                                             ("ATC_ANG_YAW_P", 0.0, 6.0)])
def test_angle_p_ranges_are_ardusubs(name, low, high):
    # AC_AttitudeControl.cpp: ANG_*_P @Range 3.000 12.000, but for Sub @Range{Sub}: 0.0 12.000 (roll, pitch), 0.0 6.000 (yaw)
    i = TUNED.index(name)
    assert tuple(tuned_box()[i]) == (low, high)


# ---------------------------------------------------------------------------- SITL defaults
def test_sitl_defaults_are_sub_parms_controller_lines():
    # Tools/autotest/default_params/sub.parm, the lines of parameters the emulation reads (PSC_JERK_Z 8 it does not)
    assert SITL_DEFAULTS == {
        "PSC_ACCZ_P": 2.0,
        "PSC_ACCZ_I": 4.0,
        "PSC_ACCZ_FF": 0.75,
        "PSC_VELZ_P": 8.0,
        "PSC_POSZ_P": 3.0,
        "PSC_POSXY_P": 2.5,
        "PSC_VELXY_D": 0.8,
        "PSC_VELXY_I": 0.5,
        "PSC_VELXY_P": 5.0,
        "PILOT_ACCEL_Z": 200.0,
        "PILOT_SPEED_UP": 200.0,
    }


def test_tuned_defaults_are_the_sitl_values():
    assert ArduSubController.sitl_defaults().tuned_values() == SITL_TUNED


def test_three_sitl_defaults_lie_outside_their_documented_ranges():
    """docs/ardusub.md section 6: PSC_ACCZ_P 2 > 1.5, PSC_ACCZ_I 4 > 3, PSC_POSXY_P 2.5 > 2 (and only those)."""
    box = tuned_box()
    d = ArduSubController.sitl_defaults().tuned_values()
    outside = [n for n, v, (lo, hi) in zip(TUNED, d, box) if not lo <= v <= hi]
    assert outside == ["PSC_ACCZ_P", "PSC_ACCZ_I", "PSC_POSXY_P"]


@pytest.mark.parametrize(
    "name, default",
    [
        ("ATC_RAT_RLL_P", 0.135),  # AC_ATC_SUB_RATE_RP_P
        ("ATC_RAT_RLL_IMAX", 0.444),  # AC_ATC_SUB_RATE_RP_IMAX
        ("ATC_RAT_RLL_FLTT", 30.0),  # AC_ATC_SUB_RATE_RP_FILT_HZ, also FLTD; FLTE 0
        ("ATC_RAT_RLL_FLTE", 0.0),
        ("ATC_RAT_YAW_FLTD", 5.0),  # AC_ATC_SUB_RATE_YAW_FILT_HZ
        ("ATC_ANG_YAW_P", 6.0),  # AC_ATC_SUB_ANGLE_P
        ("ATC_ACCEL_Y_MAX", 110000.0),  # AC_ATC_SUB_ACCEL_Y_MAX
        ("PSC_ACCZ_IMAX", 100.0),  # POSCONTROL_ACC_Z_IMAX (the Sub branch)
        ("PSC_ACCZ_FLTE", 20.0),  # POSCONTROL_ACC_Z_FILT_HZ
        ("PSC_VELXY_I", 0.5),  # POSCONTROL_VEL_XY_I
    ],
)
def test_firmware_defaults_by_hand(name, default):
    assert parameter(name).default == default
    assert ArduSubController().value(name) == default


# ArduSub's own defaults: Sub::load_parameters applies defaults_table (ArduSub/Parameters.h) over the libraries' and
# then forces MOT_THST_HOVER to 0.5 (ArduSub/Parameters.cpp: "ROVs are neutral buoyancy")
@pytest.mark.parametrize("name, default", [("ATC_RATE_Y_MAX", 180.0), ("WPNAV_SPEED", 100.0), ("MOT_THST_HOVER", 0.5),
                                           ("ATC_ACCEL_Y_MAX", 110000.0), ("MOT_PWM_MIN", 1100.0), ("MOT_PWM_MAX", 1900.0)])
def test_firmware_defaults_include_ardusubs_defaults_table(name, default):
    assert parameter(name).default == default
    assert ArduSubController.sitl_defaults().value(name) == default  # sub.parm sets none of these


@pytest.mark.parametrize("name, default", [("PILOT_SPEED_UP", 100.0), ("PSC_VELXY_P", 6.0)])
def test_firmware_defaults_include_the_rest_of_ardusubs_defaults_table(name, default):
    assert parameter(name).default == default


def test_sitl_overrides_the_defaults_table_where_sub_parm_sets_a_value():
    # PILOT_SPEED_UP (table 100) and PSC_VELXY_P (table 6) are given by sub.parm (200, 5.0), SITL's defaults file
    c = ArduSubController.sitl_defaults()
    assert c.value("PILOT_SPEED_UP") == 200.0 and c.value("PSC_VELXY_P") == 5.0


# ---------------------------------------------------------------------------- parameter names
def test_parameter_reads_both_namings():
    assert parameter("PSC_D_POS_P") is parameter("PSC_POSZ_P")
    assert parameter("psc_ne_vel_i") is parameter("PSC_VELXY_I")
    assert firmware_name("PSC_ACCZ_IMAX", "2025") == "PSC_D_ACC_IMAX"
    assert firmware_name("ATC_RAT_RLL_P", "2025") == "ATC_RAT_RLL_P"
    with pytest.raises(ValueError, match="Did you mean 'PSC_POSZ_P'"):
        parameter("PSC_POZ_P")
    with pytest.raises(TypeError):
        parameter(3)


def test_slots_are_distinct_and_inside_the_parameter_block():
    idx = [p.index for p in PARAMETERS]
    assert len(idx) == len(set(idx)) == L.A_N_PARAMS == 94
    assert set(idx) == set(range(L.A_N_PARAMS))


# ---------------------------------------------------------------------------- ArduSubController
@pytest.mark.parametrize("values", [[("PSC_POSZ_P", 1.0)], "PSC_POSZ_P=1", 3, None])
def test_controller_needs_a_mapping(values):
    with pytest.raises(TypeError, match="mapping"):
        ArduSubController(values)


@pytest.mark.parametrize("value", ["1.0", None, True, [1.0], 1 + 0j])
def test_controller_refuses_a_value_that_is_not_a_real_number(value):
    with pytest.raises(TypeError, match="PSC_POSZ_P.*real number"):
        ArduSubController({"PSC_POSZ_P": value})


def test_controller_refuses_a_non_string_name():
    with pytest.raises(TypeError, match="str"):
        ArduSubController({3: 1.0})


def test_controller_refuses_an_unknown_name():
    with pytest.raises(ValueError, match="'ATC_RAT_RLL_Q'.*Did you mean"):
        ArduSubController({"ATC_RAT_RLL_Q": 0.1})


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float64("nan")])
def test_controller_refuses_a_non_finite_value(value):
    with pytest.raises(ValueError, match="ATC_RAT_RLL_P.*finite"):
        ArduSubController({"ATC_RAT_RLL_P": value})


def test_controller_refuses_one_parameter_twice_under_two_namings():
    with pytest.raises(ValueError, match="PSC_POSZ_P twice"):
        ArduSubController({"PSC_POSZ_P": 1.0, "PSC_D_POS_P": 2.0})
    # the same value under both namings is one setting
    assert ArduSubController({"PSC_POSZ_P": 2.0, "PSC_D_POS_P": 2.0}).values == {"PSC_POSZ_P": 2.0}


@pytest.mark.parametrize("value", [0.0, 0.5, 2.0, -2])
def test_controller_refuses_a_motor_direction_other_than_plus_or_minus_one(value):
    with pytest.raises(ValueError, match="MOT_1_DIRECTION must be 1 or -1"):
        ArduSubController({"MOT_1_DIRECTION": value})
    assert ArduSubController({"MOT_1_DIRECTION": -1}).value("MOT_1_DIRECTION") == -1.0


@pytest.mark.parametrize("values", [{"MOT_PWM_MIN": 1500.0}, {"MOT_PWM_MAX": 1500.0}, {"MOT_PWM_MIN": 1600.0}])
def test_controller_refuses_pwm_limits_that_do_not_bracket_neutral(values):
    with pytest.raises(ValueError, match="MOT_PWM_MIN"):
        ArduSubController(values)


def test_controller_keeps_values_in_firmware_names_and_numpy_numbers():
    c = ArduSubController({"PSC_NE_VEL_P": np.float32(2.5), "ATC_RAT_RLL_P": np.int64(0)})
    assert c.values == {"ATC_RAT_RLL_P": 0.0, "PSC_VELXY_P": 2.5}
    assert all(type(v) is float for v in c.values.values())
    assert c.with_values({"PSC_D_POS_P": 1.5}).value("PSC_POSZ_P") == 1.5


def test_pack_writes_the_values_into_their_slots():
    iface = get_vehicle("bluerov2-heavy").ardusub
    a = ArduSubController({"ATC_RAT_PIT_D": 0.01, "PSC_D_ACC_I": 0.7}).pack(iface, horizontal=True, loop_hz=400.0)
    assert a.shape == (L.A_SIZE,)
    assert a[L.A_RAT + L.R_N + L.R_D] == 0.01 and a[L.A_ACCZ + L.R_I] == 0.7
    assert a[L.A_HORIZONTAL] == 1.0 and a[L.A_LOOP_HZ] == 400.0 and a[L.A_N_MOTORS] == 8
    rest = [p.index for p in PARAMETERS if p.name not in ("ATC_RAT_PIT_D", "PSC_ACCZ_I")]
    assert np.array_equal(a[rest], default_vector()[rest])


# ---------------------------------------------------------------------------- TunedPacking
@pytest.fixture(scope="module")
def packing() -> TunedPacking:
    return ArduSubController.sitl_defaults().packing(get_vehicle("bluerov2-heavy").ardusub, horizontal=False, loop_hz=400.0)


def test_packing_index_is_each_tuned_parameters_slot(packing):
    assert packing.width == 21
    assert list(packing.index) == [parameter(n).index for n in TUNED]
    assert len(set(packing.index.tolist())) == 21
    assert not packing.base.flags.writeable
    assert np.array_equal(packing.base[packing.index], np.array(SITL_TUNED))


def test_packing_rows_set_exactly_the_21_slots(packing):
    rng = np.random.default_rng(7)
    values = rng.uniform(1.0, 2.0, size=(3, 21))  # no tuned slot of the base lies in [1, 2): every slot changes
    out = packing.rows(values)
    assert out.shape == (3, L.A_SIZE)
    assert np.array_equal(out[:, packing.index], values)
    changed = np.flatnonzero(np.any(out != packing.base, axis=0))
    assert set(changed.tolist()) == set(packing.index.tolist())
    assert np.array_equal(packing.row(values[1]), out[1])
