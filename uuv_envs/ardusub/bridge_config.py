"""The JSON bridge's configuration and records: where it serves which plant, what it has done, what it recorded.

Split from :mod:`uuv_envs.ardusub.json_bridge` (which re-exports every name here) so that the protocol module holds
the protocol alone (docs/ardusub.md section 5).
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from uuv_envs.params import PlantConfig
from uuv_envs.simulation import DEFAULT_DT
from uuv_envs.validation import check_bool, check_int, check_real
from uuv_envs.vehicles import Vehicle, get_vehicle

__all__ = ["DEFAULT_PORT", "BridgeConfig", "BridgeStats", "Trail"]

DEFAULT_PORT = 9002  #: the UDP port SITL sends its servo packets to


def _check_host(host: object, allow_remote: bool, owner: str) -> None:
    if not isinstance(host, str):
        raise TypeError(f"The 'host' parameter of {owner} must be a str (an IP address or 'localhost'). Got {host!r} instead.")
    try:
        loopback = host == "localhost" or ipaddress.ip_address(host).is_loopback
    except ValueError:
        raise ValueError(f"The 'host' parameter of {owner} must be an IP address or 'localhost'. Got {host!r} instead.") from None
    if not (loopback or allow_remote):
        raise ValueError(
            f"The 'host' parameter of {owner} must be a loopback address (127.0.0.1, ::1, 'localhost') unless "
            f"allow_remote=True: the bridge answers whoever sends to it. Got {host!r} instead."
        )


@dataclass(frozen=True)
class BridgeConfig:
    """What a :class:`JsonBridge` serves, and where.

    Parameters
    ----------
    vehicle : str, path or Vehicle
        The vehicle (:func:`~uuv_envs.vehicles.get_vehicle`), with an ``[ardusub]`` table; after construction the Vehicle.
    plant : PlantConfig or None
        The simulation (current, quirks) it flies in (:meth:`Vehicle.plant_with`; None: the vehicle's own); after
        construction the plant flown.
    host : str
        The address to bind, an IP address or ``'localhost'``; a non-loopback one needs ``allow_remote``.
    port : int
        The UDP port, 0 to 65535 (0: one the system picks, :attr:`JsonBridge.port` after ``open``).
    dt : float
        Largest integration step, s (> 0, <= 0.1); a frame is cut into equal steps of at most ``dt``.
    depth_offset_m : float
        Added to the plant's down position in every reply, m (>= 0): ArduSub sees the vehicle this deep.
    timeout_s : float
        How long :meth:`JsonBridge.serve` waits for a packet before it looks at its stop signals, s (> 0, <= 60).
    allow_remote : bool
        Whether ``host`` may be an address other hosts reach.
    """

    vehicle: str | Vehicle = "bluerov2-heavy"
    plant: PlantConfig | None = None
    host: str = "127.0.0.1"
    port: int = DEFAULT_PORT
    dt: float = DEFAULT_DT
    depth_offset_m: float = 10.0
    timeout_s: float = 0.5
    allow_remote: bool = False

    def __post_init__(self) -> None:
        owner = "BridgeConfig"
        vehicle = get_vehicle(self.vehicle, owner)
        if vehicle.ardusub is None:
            raise ValueError(
                f"The 'vehicle' parameter of {owner} must be a vehicle with an [ardusub] table (how ArduSub's motor "
                f"outputs drive its thrusters, docs/ardusub.md section 4). Got {vehicle.name!r} instead, which has no "
                f"[ardusub] table."
            )
        object.__setattr__(self, "vehicle", vehicle)
        object.__setattr__(self, "plant", vehicle.plant_with(self.plant, owner))
        object.__setattr__(self, "allow_remote", check_bool(self.allow_remote, "allow_remote", owner))
        _check_host(self.host, self.allow_remote, owner)
        object.__setattr__(self, "port", check_int(self.port, "port", owner, low=0, high=65535))
        object.__setattr__(self, "dt", check_real(self.dt, "dt", owner, low=0.0, low_open=True, high=0.1))
        object.__setattr__(self, "depth_offset_m", check_real(self.depth_offset_m, "depth_offset_m", owner, low=0.0))
        object.__setattr__(self, "timeout_s", check_real(self.timeout_s, "timeout_s", owner, low=0.0, low_open=True, high=60.0))


@dataclass
class BridgeStats:
    """What a :class:`JsonBridge` has done.

    ``frames``: new frames answered (``integrated`` of them moved the plant, ``held_frames`` were answered in hold);
    ``duplicates``: repeated frames answered again; ``resets``: restarts of ArduPilot seen (a ``frame_count`` that
    went back); ``missed``: frame numbers skipped; ``ignored``: packets not answered, by reason in ``reasons``;
    ``diverged``: frames whose integration left the state non-finite (undone, then held); ``wall_s``: wall time from
    the first packet handled to the end of the last, s; ``busy_s``: of it, the time spent handling, s.
    """

    frames: int = 0
    integrated: int = 0
    held_frames: int = 0
    duplicates: int = 0
    resets: int = 0
    missed: int = 0
    ignored: int = 0
    diverged: int = 0
    reasons: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0
    busy_s: float = 0.0


class Trail(NamedTuple):
    """A :class:`JsonBridge`'s recorded frames: ``time_s`` (k,) s, ``state`` (k, 13 + n) at their ends, ``pwm`` (k, 16) us."""

    time_s: np.ndarray
    state: np.ndarray
    pwm: np.ndarray
