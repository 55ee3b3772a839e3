"""A vehicle: its physics and what the benchmark's tasks need to make sense on it (docs/vehicles.md).

A :class:`Vehicle` holds the rigid body, hydrostatics and hydrodynamics
(:class:`~uuv_envs.params.VehicleParams`), the thruster layout, limits and lag
(:class:`~uuv_envs.params.ThrusterParams`), and the task side: the step sizes of the six
step-tracking tasks, the square path and its radii, the default search box of the 18 gains, the
"manual" gains (the context of the position steps and the reference of the closing flight) and
the stop thresholds of its staged and simultaneous plans. Everything else of the simulation (the
water current, the original model's quirks, measurement noise) belongs to
:class:`~uuv_envs.params.PlantConfig`, which :meth:`Vehicle.plant` fills in.

Vehicles are data: :mod:`uuv_envs.vehicles.vehicle_file` reads and writes them as TOML.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from uuv_envs.gains import DOFS, GAIN_LABELS, loop_slice, loop_slots
from uuv_envs.params import PlantConfig, ThrusterParams, VehicleParams
from uuv_envs.tasks import SquareTask
from uuv_envs.validation import check_real, check_vector, did_you_mean

__all__ = ["Vehicle", "THRESHOLD_KEYS", "check_vehicle_name"]

#: Keys of :attr:`Vehicle.thresholds`: one per step task, and the square.
THRESHOLD_KEYS: tuple[str, ...] = DOFS + ("square",)
_NAME = re.compile(r"[a-z0-9][a-z0-9._-]{0,63}")


def check_vehicle_name(value: object, owner: str) -> str:
    """``value`` if it is a vehicle name: 1 to 64 lower-case letters, digits, '.', '_' or '-', not first '.', '_' or '-'."""
    if not isinstance(value, str):
        raise TypeError(f"The 'name' parameter of {owner} must be a str. Got {value!r} instead.")
    if not _NAME.fullmatch(value):
        raise ValueError(
            f"The 'name' parameter of {owner} must be 1 to 64 lower-case letters, digits, '.', '_' or '-', "
            f"starting with a letter or digit (it names plans and run folders). Got {value!r} instead."
        )
    return value


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """A vehicle the environments can fly, and the defaults of its tasks (module docstring).

    Parameters
    ----------
    name : str
        Short name (``'vita1'``, ``'bluerov2-heavy'``): it prefixes the vehicle's plans.
    description : str
        One line for people.
    body : VehicleParams
        Rigid body, hydrostatics and hydrodynamics.
    thrusters : ThrusterParams
        Thruster layout (rank 6), limits and lag.
    step_sizes : tuple of 6 floats
        Step of each step-tracking task, order x, y, z (m), roll, pitch, yaw (deg); non-zero.
    waypoints : tuple of rows [x, y, z, roll, pitch, yaw]
        The square path, m and deg.
    switch_radius, final_radius : float
        Waypoint switching and completion radii (the 6-D distance in m and deg), >= 0.
    search_box : tuple of 18 (low, high)
        Default search box of the gains, order of :data:`uuv_envs.gains.GAIN_LABELS`; low < high.
    manual_gains : tuple of 18 floats
        The vehicle's hand-set (or model-derived) gains: the attitude context of a position step
        that inherits nothing, and the "manual" reference of the closing flight.
    thresholds : mapping
        Stop thresholds of the vehicle's staged (keys ``'x'`` .. ``'yaw'``, IAE in m s or deg s)
        and simultaneous (``'square'``, eTxIAE) plans, each > 0; a missing key means "run to the
        budget".
    sources : mapping of str to str
        Where each number comes from: keys are table names (``'rigid_body'``) or fields
        (``'rigid_body.mass_kg'``) of the vehicle file.
    """

    name: str
    description: str = ""
    body: VehicleParams
    thrusters: ThrusterParams
    step_sizes: tuple[float, ...]
    waypoints: tuple[tuple[float, ...], ...]
    switch_radius: float
    final_radius: float
    search_box: tuple[tuple[float, float], ...]
    manual_gains: tuple[float, ...]
    thresholds: Mapping[str, float] = field(default_factory=dict)
    sources: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        owner = f"Vehicle {self.name!r}" if isinstance(self.name, str) else "Vehicle"
        check_vehicle_name(self.name, "Vehicle")
        if not isinstance(self.description, str):
            raise TypeError(f"The 'description' parameter of {owner} must be a str. Got {self.description!r} instead.")
        if not isinstance(self.body, VehicleParams):
            raise TypeError(f"The 'body' parameter of {owner} must be a VehicleParams. Got {self.body!r} instead.")
        if not isinstance(self.thrusters, ThrusterParams):
            raise TypeError(f"The 'thrusters' parameter of {owner} must be a ThrusterParams. Got {self.thrusters!r} instead.")
        steps = check_vector(self.step_sizes, "step_sizes", owner, 6)
        if any(s == 0.0 for s in steps):
            raise ValueError(
                f"The 'step_sizes' parameter of {owner} must hold non-zero steps (a zero step scores every gain set "
                f"the same). Got {self.step_sizes!r} instead."
            )
        object.__setattr__(self, "step_sizes", steps)
        if len(self.waypoints) < 1:
            raise ValueError(f"The 'waypoints' parameter of {owner} must hold at least one waypoint. Got () instead.")
        object.__setattr__(
            self, "waypoints", tuple(check_vector(w, f"waypoints[{i}]", owner, 6) for i, w in enumerate(self.waypoints))
        )
        object.__setattr__(self, "switch_radius", check_real(self.switch_radius, "switch_radius", owner, low=0.0))
        object.__setattr__(self, "final_radius", check_real(self.final_radius, "final_radius", owner, low=0.0))
        if len(self.search_box) != 18:
            raise ValueError(
                f"The 'search_box' parameter of {owner} must hold 18 (low, high) rows, one per gain of "
                f"{GAIN_LABELS[0]} .. {GAIN_LABELS[-1]}. Got {len(self.search_box)} rows instead."
            )
        rows = []
        for label, row in zip(GAIN_LABELS, self.search_box):
            lo, hi = check_vector(row, f"search_box[{label}]", owner, 2)
            if not lo < hi:
                raise ValueError(
                    f"The 'search_box[{label}]' parameter of {owner} must be a (low, high) row with low < high. "
                    f"Got {tuple(row)!r} instead."
                )
            rows.append((lo, hi))
        object.__setattr__(self, "search_box", tuple(rows))
        object.__setattr__(self, "manual_gains", check_vector(self.manual_gains, "manual_gains", owner, 18))
        if not isinstance(self.thresholds, Mapping):
            raise TypeError(f"The 'thresholds' parameter of {owner} must be a mapping. Got {self.thresholds!r} instead.")
        th = {}
        for key, value in self.thresholds.items():
            if key not in THRESHOLD_KEYS:
                raise ValueError(
                    f"The 'thresholds' parameter of {owner} has an unknown key {key!r}; the keys are "
                    f"{', '.join(map(repr, THRESHOLD_KEYS))}." + did_you_mean(str(key), THRESHOLD_KEYS)
                )
            th[key] = check_real(value, f"thresholds[{key}]", owner, low=0.0, low_open=True)
        object.__setattr__(self, "thresholds", {k: th[k] for k in THRESHOLD_KEYS if k in th})
        if not isinstance(self.sources, Mapping) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in self.sources.items()
        ):
            raise TypeError(f"The 'sources' parameter of {owner} must map str to str. Got {self.sources!r} instead.")
        object.__setattr__(self, "sources", dict(self.sources))

    # ------------------------------------------------------------------ physics
    def plant(self, base: PlantConfig | None = None, **changes: object) -> PlantConfig:
        """A :class:`~uuv_envs.params.PlantConfig` of this vehicle: ``base`` (default ``PlantConfig()``,
        the original simulation) with this vehicle's body and thrusters, and any field changed by keyword."""
        base = PlantConfig() if base is None else base
        if not isinstance(base, PlantConfig):
            raise TypeError(f"The 'base' parameter of Vehicle.plant must be a PlantConfig. Got {base!r} instead.")
        return replace(base, vehicle=self.body, thrusters=self.thrusters, **changes)  # type: ignore[arg-type]

    def plant_with(self, plant: PlantConfig | None, owner: str) -> PlantConfig:
        """The plant an environment flies when it is given this vehicle and ``plant``.

        ``plant`` sets the simulation (current, quirks, noise) and this vehicle the body and
        thrusters: a plant that carries VITA-1's (the defaults of ``PlantConfig``) or this
        vehicle's own gets this vehicle's; a plant that carries a third vehicle's is refused, since
        two vehicles were given.
        """
        if plant is None:
            return self.plant()
        if not isinstance(plant, PlantConfig):
            raise TypeError(f"The 'plant' parameter of {owner} must be a PlantConfig or None. Got {plant!r} instead.")
        own = (plant.vehicle, plant.thrusters)
        if own == (self.body, self.thrusters):
            return plant
        if own == (VehicleParams(), ThrusterParams()):
            return self.plant(plant)
        raise ValueError(
            f"The 'plant' parameter of {owner} carries its own vehicle parameters, and 'vehicle' is {self.name!r}: give "
            f"the body and thrusters once, either as a vehicle (a name or a .toml file) or in the plant "
            f"(with vehicle=None). Got a plant of mass {plant.vehicle.mass_kg:g} kg with vehicle {self.name!r} "
            f"({self.body.mass_kg:g} kg)."
        )

    # ------------------------------------------------------------------ tasks and tuning
    def step_size(self, dof: str) -> float:
        """The step of the ``dof`` step task, m or deg."""
        return self.step_sizes[DOFS.index(dof)]

    def square_task(
        self,
        *,
        max_duration_s: float = 100.0,
        waypoints: object = None,
        switch_radius: float | None = None,
        final_radius: float | None = None,
        **fields: object,
    ) -> SquareTask:
        """The square task on this vehicle's path and radii (each can be overridden), capped at ``max_duration_s``."""
        return SquareTask(
            waypoints=self.waypoints if waypoints is None else tuple(tuple(w) for w in waypoints),  # type: ignore[attr-defined]
            switch_radius=self.switch_radius if switch_radius is None else switch_radius,
            final_radius=self.final_radius if final_radius is None else final_radius,
            max_duration_s=max_duration_s,
            **fields,  # type: ignore[arg-type]
        )

    def box(self, loops: tuple[str, ...] = DOFS) -> np.ndarray:
        """The default search box of ``loops``' gains, shape (3 len(loops), 2)."""
        return np.asarray(self.search_box, dtype=float)[loop_slots(tuple(loops))]

    def manual(self) -> np.ndarray:
        """The manual gains, shape (18,) (a fresh array)."""
        return np.array(self.manual_gains, dtype=float)

    def base_gains(self, dof: str | None) -> np.ndarray:
        """The context of the loops a task does not tune, as the paper's stages ran them (docs/model.md section 5.5).

        All zeros for the attitude steps and the square; for the position steps the manual
        attitude gains with the other position loops at zero.
        """
        base = np.zeros(18)
        if dof in ("x", "y", "z"):
            for a in ("roll", "pitch", "yaw"):
                base[loop_slice(a)] = self.manual_gains[loop_slice(a)]
        return base

    def threshold(self, key: str) -> float | None:
        """The stop threshold of the ``key`` stage (:data:`THRESHOLD_KEYS`), or None: run to the budget."""
        return self.thresholds.get(key)

    @property
    def path_length_m(self) -> float:
        """Length of the square path from the origin through every waypoint (positions only), m."""
        pts = np.vstack([np.zeros(3), np.asarray(self.waypoints, dtype=float)[:, :3]])
        return float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))

    def __repr__(self) -> str:
        return f"Vehicle({self.name!r}, mass {self.body.mass_kg:g} kg, {self.thrusters.n_thrusters} thrusters)"
