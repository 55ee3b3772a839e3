"""ArduSub's parameters as the emulation reads them: names, defaults, documented ranges, units (docs/ardusub.md section 3).

The defaults are those of ArduSub 4.7.0-dev at ArduPilot commit 90700977c5 (the firmware the
project's SITL checks are built from), read from the defaults and ``@Range`` documentation of
``AC_AttitudeControl_Sub``, ``AC_AttitudeControl``, ``AC_PosControl``, ``AP_Motors*``,
``AP_InertialSensor`` and ``ArduSub/Parameters.cpp`` of that commit, with ArduSub's own defaults
where it overrides the libraries' (its ``defaults_table`` in ``ArduSub/Parameters.h``: ``PILOT_SPEED_UP``
100, ``PSC_VELXY_P`` 6, ``WPNAV_SPEED`` 100, ``ATC_RATE_Y_MAX`` 180; and ``MOT_THST_HOVER`` 0.5, which
``Parameters.cpp`` sets at boot): the values a SITL build of that commit reports. ArduSub's SITL loads
``Tools/autotest/default_params/sub.parm`` on top (:data:`uuv_envs.ardusub.space.SITL_DEFAULTS`).

Names follow the firmware: :data:`FIRMWARE` uses ``PSC_POSZ_P``, ``PSC_VELXY_P`` ...; later
ArduPilot master renamed the position controller's groups (``PSC_D_POS_P``, ``PSC_NE_VEL_P`` ...),
which :func:`firmware_name` gives for ``naming="2025"``.
"""

from __future__ import annotations

from dataclasses import dataclass

from uuv_envs.kernel import ardusub_layout as L

__all__ = ["FIRMWARE", "FIRMWARE_COMMIT", "NAMINGS", "Parameter", "PARAMETERS", "parameter", "firmware_name", "names"]

#: The firmware the defaults and the emulation follow.
FIRMWARE = "ArduSub V4.7.0-dev"
FIRMWARE_COMMIT = "90700977c5"
#: Parameter namings: ``"4.7"`` (PSC_POSZ_P ..., that firmware's) and ``"2025"`` (PSC_D_POS_P ..., later master).
NAMINGS = ("4.7", "2025")


@dataclass(frozen=True)
class Parameter:
    """One ArduSub parameter the emulation reads.

    Attributes
    ----------
    name : str
        The firmware's name (:data:`FIRMWARE`'s naming).
    index : int
        Its slot in the packed controller vector (:mod:`uuv_envs.kernel.ardusub_layout`).
    default : float
        The firmware default.
    low, high : float
        The documented range (``@Range``); ``None`` where the firmware documents none.
    units : str
        Units as ArduPilot documents them.
    """

    name: str
    index: int
    default: float
    low: float | None
    high: float | None
    units: str = ""


def _rate_block(axis: str, base: int, p: float, i: float, d: float, imax: float, filt: float, p_high: float, i_high: float):
    units = "output per rad/s"
    return [
        Parameter(f"ATC_RAT_{axis}_P", base + L.R_P, p, 0.0, p_high, units),
        Parameter(f"ATC_RAT_{axis}_I", base + L.R_I, i, 0.0, i_high, units),
        Parameter(f"ATC_RAT_{axis}_D", base + L.R_D, d, 0.0, 0.02, units),
        Parameter(f"ATC_RAT_{axis}_IMAX", base + L.R_IMAX, imax, 0.0, 1.0),
        Parameter(f"ATC_RAT_{axis}_FLTT", base + L.R_FLTT, filt, 1.0, 100.0, "Hz"),
        Parameter(f"ATC_RAT_{axis}_FLTE", base + L.R_FLTE, 0.0, 1.0, 100.0, "Hz"),
        Parameter(f"ATC_RAT_{axis}_FLTD", base + L.R_FLTD, filt, 1.0, 100.0, "Hz"),
        Parameter(f"ATC_RAT_{axis}_SMAX", base + L.R_SMAX, 0.0, 0.0, 200.0),
        Parameter(f"ATC_RAT_{axis}_PDMX", base + L.R_PDMX, 0.0, 0.0, 1.0),
        Parameter(f"ATC_RAT_{axis}_D_FF", base + L.R_DFF, 0.0, 0.0, 0.02),
    ]


def _table() -> tuple[Parameter, ...]:
    rows = [
        # ArduSub's own @Range{Sub} (AC_AttitudeControl.cpp), not the generic 3-12
        Parameter("ATC_ANG_RLL_P", L.A_ANG_P, 6.0, 0.0, 12.0, "1/s"),
        Parameter("ATC_ANG_PIT_P", L.A_ANG_P + 1, 6.0, 0.0, 12.0, "1/s"),
        Parameter("ATC_ANG_YAW_P", L.A_ANG_P + 2, 6.0, 0.0, 6.0, "1/s"),
    ]
    rows += _rate_block("RLL", L.A_RAT, 0.135, 0.090, 0.0036, 0.444, 30.0, 0.30, 0.5)
    rows += _rate_block("PIT", L.A_RAT + L.R_N, 0.135, 0.090, 0.0036, 0.444, 30.0, 0.30, 0.5)
    rows += _rate_block("YAW", L.A_RAT + 2 * L.R_N, 0.180, 0.018, 0.0, 0.222, 5.0, 0.50, 0.05)
    rows += [
        Parameter("ATC_INPUT_TC", L.A_INPUT_TC, 0.15, 0.0, 1.0, "s"),
        Parameter("ATC_ACCEL_R_MAX", L.A_ACCEL_MAX, 110000.0, 0.0, 180000.0, "cdeg/s/s"),
        Parameter("ATC_ACCEL_P_MAX", L.A_ACCEL_MAX + 1, 110000.0, 0.0, 180000.0, "cdeg/s/s"),
        Parameter("ATC_ACCEL_Y_MAX", L.A_ACCEL_MAX + 2, 110000.0, 0.0, 72000.0, "cdeg/s/s"),
        Parameter("ATC_RATE_R_MAX", L.A_RATE_MAX, 0.0, 0.0, 1080.0, "deg/s"),
        Parameter("ATC_RATE_P_MAX", L.A_RATE_MAX + 1, 0.0, 0.0, 1080.0, "deg/s"),
        Parameter("ATC_RATE_Y_MAX", L.A_RATE_MAX + 2, 180.0, 0.0, 1080.0, "deg/s"),
        Parameter("ATC_SLEW_YAW", L.A_SLEW_YAW, 6000.0, 500.0, 18000.0, "cdeg/s"),
        Parameter("ATC_RATE_FF_ENAB", L.A_RATE_FF_ENAB, 1.0, 0.0, 1.0),
        Parameter("PSC_POSZ_P", L.A_POSZ_P, 3.0, 1.0, 3.0, "1/s"),
        Parameter("PSC_VELZ_P", L.A_VELZ, 8.0, 1.0, 8.0, "1/s"),
        Parameter("PSC_VELZ_I", L.A_VELZ + 1, 0.0, 0.02, 1.0),
        Parameter("PSC_VELZ_D", L.A_VELZ + 2, 0.0, 0.0, 1.0),
        Parameter("PSC_VELZ_IMAX", L.A_VELZ + 3, 1000.0, 1.0, 8.0, "cm/s/s"),
        Parameter("PSC_VELZ_FLTE", L.A_VELZ + 4, 5.0, 0.0, 100.0, "Hz"),
        Parameter("PSC_VELZ_FLTD", L.A_VELZ + 5, 5.0, 0.0, 100.0, "Hz"),
        Parameter("PSC_VELZ_FF", L.A_VELZ + 6, 0.0, 0.0, 1.0),
        Parameter("PSC_ACCZ_P", L.A_ACCZ + L.R_P, 0.5, 0.2, 1.5),
        Parameter("PSC_ACCZ_I", L.A_ACCZ + L.R_I, 0.1, 0.0, 3.0),
        Parameter("PSC_ACCZ_D", L.A_ACCZ + L.R_D, 0.0, 0.0, 0.4),
        Parameter("PSC_ACCZ_IMAX", L.A_ACCZ + L.R_IMAX, 100.0, 0.0, 1000.0, "d%"),
        Parameter("PSC_ACCZ_FLTT", L.A_ACCZ + L.R_FLTT, 0.0, 1.0, 50.0, "Hz"),
        Parameter("PSC_ACCZ_FLTE", L.A_ACCZ + L.R_FLTE, 20.0, 1.0, 100.0, "Hz"),
        Parameter("PSC_ACCZ_FLTD", L.A_ACCZ + L.R_FLTD, 0.0, 1.0, 100.0, "Hz"),
        Parameter("PSC_ACCZ_SMAX", L.A_ACCZ + L.R_SMAX, 0.0, 0.0, 200.0),
        Parameter("PSC_ACCZ_PDMX", L.A_ACCZ + L.R_PDMX, 0.0, 0.0, 1000.0),
        Parameter("PSC_ACCZ_D_FF", L.A_ACCZ + L.R_DFF, 0.0, 0.0, 0.02),
        Parameter("PSC_ACCZ_FF", L.A_ACCZ_FF, 0.0, 0.0, 0.5),
        Parameter("PSC_POSXY_P", L.A_POSXY_P, 1.0, 0.5, 2.0, "1/s"),
        Parameter("PSC_VELXY_P", L.A_VELXY, 6.0, 0.1, 6.0),
        Parameter("PSC_VELXY_I", L.A_VELXY + 1, 0.5, 0.02, 1.0),
        Parameter("PSC_VELXY_D", L.A_VELXY + 2, 0.0, 0.0, 1.0),
        Parameter("PSC_VELXY_IMAX", L.A_VELXY + 3, 1000.0, 0.0, 4500.0, "cm/s/s"),
        Parameter("PSC_VELXY_FLTE", L.A_VELXY + 4, 5.0, 0.0, 100.0, "Hz"),
        Parameter("PSC_VELXY_FLTD", L.A_VELXY + 5, 5.0, 0.0, 100.0, "Hz"),
        Parameter("PSC_VELXY_FF", L.A_VELXY + 6, 0.0, 0.0, 6.0),
        Parameter("PILOT_SPEED_UP", L.A_PILOT_SPEED_UP, 100.0, 20.0, 500.0, "cm/s"),
        Parameter("PILOT_SPEED_DN", L.A_PILOT_SPEED_DN, 0.0, 0.0, 500.0, "cm/s"),
        Parameter("PILOT_ACCEL_Z", L.A_PILOT_ACCEL_Z, 100.0, 50.0, 500.0, "cm/s/s"),
        Parameter("MOT_THST_HOVER", L.A_THST_HOVER, 0.5, 0.2, 0.8),
        Parameter("ANGLE_MAX", L.A_ANGLE_MAX, 4500.0, 1000.0, 8000.0, "cdeg"),
        Parameter("PSC_ANGLE_MAX", L.A_PSC_ANGLE_MAX, 0.0, 0.0, 45.0, "deg"),
        Parameter("WPNAV_SPEED", L.A_WPNAV_SPEED, 100.0, 10.0, 2000.0, "cm/s"),
        Parameter("WPNAV_ACCEL", L.A_WPNAV_ACCEL, 250.0, 50.0, 500.0, "cm/s/s"),
        Parameter("WPNAV_SPEED_UP", L.A_WPNAV_SPEED_UP, 250.0, 10.0, 1000.0, "cm/s"),
        Parameter("WPNAV_SPEED_DN", L.A_WPNAV_SPEED_DN, 150.0, 10.0, 500.0, "cm/s"),
        Parameter("WPNAV_ACCEL_Z", L.A_WPNAV_ACCEL_Z, 100.0, 50.0, 500.0, "cm/s/s"),
        Parameter("WPNAV_JERK", L.A_WPNAV_JERK, 1.0, 1.0, 20.0, "m/s/s/s"),
        Parameter("WPNAV_RADIUS", L.A_WPNAV_RADIUS, 200.0, 5.0, 1000.0, "cm"),
        Parameter("INS_GYRO_FILTER", L.A_GYRO_FILTER, 20.0, 0.0, 256.0, "Hz"),
        Parameter("INS_ACCEL_FILTER", L.A_ACCEL_FILTER, 20.0, 0.0, 256.0, "Hz"),
        Parameter("MOT_PWM_MIN", L.A_PWM_MIN, 1100.0, 0.0, 2000.0, "PWM"),
        Parameter("MOT_PWM_MAX", L.A_PWM_MAX, 1900.0, 0.0, 2000.0, "PWM"),
    ]
    rows += [Parameter(f"MOT_{i + 1}_DIRECTION", L.A_MOT_DIR + i, 1.0, -1.0, 1.0) for i in range(8)]
    return tuple(rows)


#: Every parameter the emulation reads, in the firmware's names (:data:`FIRMWARE`).
PARAMETERS: tuple[Parameter, ...] = _table()
_BY_NAME = {p.name: p for p in PARAMETERS}

# later master's names for the position controller's groups (docs/ardusub.md section 3)
_RENAMES_2025 = {
    "PSC_POSZ_P": "PSC_D_POS_P",
    "PSC_VELZ_": "PSC_D_VEL_",
    "PSC_ACCZ_": "PSC_D_ACC_",
    "PSC_POSXY_P": "PSC_NE_POS_P",
    "PSC_VELXY_": "PSC_NE_VEL_",
}


def names() -> tuple[str, ...]:
    """The names of :data:`PARAMETERS`, in order."""
    return tuple(_BY_NAME)


def firmware_name(name: str, naming: str = "4.7") -> str:
    """``name`` (the 4.7 naming) as the firmware of ``naming`` spells it."""
    if naming not in NAMINGS:
        raise ValueError(f"The 'naming' parameter of firmware_name must be one of {NAMINGS}. Got {naming!r} instead.")
    if naming == "4.7":
        return name
    for old, new in _RENAMES_2025.items():
        if name.startswith(old):
            return new + name[len(old) :]
    return name


def parameter(name: object) -> Parameter:
    """The :class:`Parameter` of ``name``, in either naming; a ValueError names close matches."""
    if not isinstance(name, str):
        raise TypeError(f"An ArduSub parameter name must be a str. Got {name!r} instead.")
    key = name.strip().upper()
    if key in _BY_NAME:
        return _BY_NAME[key]
    for p in PARAMETERS:
        if firmware_name(p.name, "2025") == key:
            return p
    from uuv_envs.validation import did_you_mean

    raise ValueError(
        f"{name!r} is not an ArduSub parameter the emulation reads ({FIRMWARE})." + did_you_mean(key, list(_BY_NAME))
    )
