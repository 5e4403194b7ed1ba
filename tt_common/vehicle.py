"""Vehicle geometry: the one physical truth about the tractor-trailer.

Every consumer (OCP, headless plant, PyBullet world, URDF generator, and every node through its
``vehicle.*`` parameters) builds a :class:`VehicleParams` from ``config/vehicle.yaml``, a ROS
params file, optionally overridden by the ``vehicle:`` block of a scenario.

Frames and points (all in the ``map`` frame, ENU, yaw counter-clockwise from +x):

* ``S2``   trailer axle midpoint, the planner's state position ``(x, y)``.
* ``H``    hitch point (kingpin) = S2 + L2 * e2, with e2 = (cos yaw, sin yaw).
* ``S1``   tractor rear-axle midpoint = H + M * e1, with e1 the tractor heading and
           M = ``hitch_offset`` (hitch behind the rear axle, 0 = on-axle).
* front axle = S1 + L1 * e1.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from tt_common.errors import ConfigError, check_keys, read_yaml_mapping
from tt_common.resources import package_share


DEFAULT_VEHICLE_FILE = "vehicle.yaml"
VEHICLE_RANGES = {"tractor_wheelbase": (0.1, 50.0), "trailer_length": (0.1, 50.0), "hitch_offset": (0.0, 10.0),
                  "width": (0.1, 10.0), "tractor_front_overhang": (0.0, 10.0), "tractor_rear_overhang": (0.0, 10.0),
                  "trailer_front_overhang": (0.0, 10.0), "trailer_rear_overhang": (0.0, 10.0),
                  "track_width": (0.1, 10.0), "wheel_radius": (0.01, 5.0), "lidar_height": (0.01, 20.0)}
"""The allowed range [low, high] of every dimension [m]: checked on construction and by the nodes'
parameter descriptors."""


def vehicle_mapping(data: Mapping[str, Any], where: str) -> Mapping[str, Any]:
    """The vehicle keys of a vehicle file: a plain mapping, or a ROS params file
    (``<node or /**>: {ros__parameters: {vehicle: {...}}}``)."""
    if len(data) == 1:
        (key, value), = data.items()
        if isinstance(value, Mapping) and "ros__parameters" in value:
            params = value["ros__parameters"]
            if not isinstance(params, Mapping) or not isinstance(params.get("vehicle"), Mapping):
                raise ConfigError(f"{where}: {key}.ros__parameters.vehicle: missing (a mapping of dimensions)")
            return params["vehicle"]
    return data


@dataclasses.dataclass(frozen=True)
class VehicleParams:
    """Dimensions of the tractor-trailer. Lengths in metres."""

    tractor_wheelbase: float = 1.9
    """L1: tractor front axle to rear axle [m]."""
    trailer_length: float = 4.0
    """L2: hitch point (kingpin) to trailer axle midpoint [m]."""
    hitch_offset: float = 0.0
    """M: hitch point behind the tractor rear axle [m]; 0 is the on-axle hitch of the paper."""
    width: float = 1.0
    """Body width of tractor and trailer [m]."""
    tractor_front_overhang: float = 0.5
    """Front axle to the tractor's front face [m]."""
    tractor_rear_overhang: float = 0.3
    """Rear axle to the tractor's rear face [m]."""
    trailer_front_overhang: float = 0.5
    """Kingpin to the trailer's front face [m]."""
    trailer_rear_overhang: float = 0.5
    """Trailer axle to the trailer's rear face [m]."""
    track_width: float = 0.9
    """Left-right distance between wheel centres [m]; used by the Ackermann split."""
    wheel_radius: float = 0.25
    """Wheel radius [m]."""
    lidar_height: float = 1.8
    """Height of the lidar, mounted over the kingpin [m]."""

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                raise ConfigError(f"vehicle.{field.name}: expected a finite number, got {value!r}")
        positive = ("tractor_wheelbase", "trailer_length", "width", "track_width", "wheel_radius", "lidar_height")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ConfigError(f"vehicle.{name}: must be > 0, got {getattr(self, name)!r}")
        for name in ("hitch_offset", "tractor_front_overhang", "tractor_rear_overhang",
                     "trailer_front_overhang", "trailer_rear_overhang"):
            if getattr(self, name) < 0.0:
                raise ConfigError(f"vehicle.{name}: must be >= 0, got {getattr(self, name)!r}")
        for name, (lo, hi) in VEHICLE_RANGES.items():
            if not lo <= getattr(self, name) <= hi:
                raise ConfigError(f"vehicle.{name}: must be within [{lo:g}, {hi:g}] m, got {getattr(self, name)!r}")

    # -- construction ---------------------------------------------------------------
    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = "vehicle") -> "VehicleParams":
        names = [f.name for f in dataclasses.fields(cls)]
        check_keys(data, names, where)
        values = {}
        for key, value in data.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{where}.{key}: expected a number, got {value!r}")
            values[key] = float(value)
        try:
            return cls(**values)
        except ConfigError as exc:
            raise ConfigError(str(exc).replace("vehicle.", f"{where}.", 1)) from None

    @classmethod
    def load(cls, path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> "VehicleParams":
        """Read the vehicle file (default: the package's ``config/vehicle.yaml``)."""
        path = Path(path) if path is not None else package_share("config", DEFAULT_VEHICLE_FILE)
        data = dict(vehicle_mapping(read_yaml_mapping(path), str(path)))
        base = cls.from_mapping(data, where=str(path))
        if overrides:
            return base.replace_checked(overrides)
        return base

    def replace_checked(self, overrides: Mapping[str, Any], where: str = "vehicle") -> "VehicleParams":
        merged = dataclasses.asdict(self)
        check_keys(overrides, list(merged), where)
        merged.update(overrides)
        return VehicleParams.from_mapping(merged, where=where)

    # -- geometry --------------------------------------------------------------------
    @property
    def tractor_length(self) -> float:
        """Bumper-to-bumper length of the tractor [m]."""
        return self.tractor_front_overhang + self.tractor_wheelbase + self.tractor_rear_overhang

    @property
    def trailer_body_length(self) -> float:
        """Front-to-rear length of the trailer body [m]."""
        return self.trailer_front_overhang + self.trailer_length + self.trailer_rear_overhang

    def body_circles(self, n_tractor: int, n_trailer: int) -> tuple[np.ndarray, np.ndarray, float, float]:
        """Covering circles of the two bodies.

        Returns ``(tractor_offsets, trailer_offsets, tractor_radius, trailer_radius)``.
        Tractor offsets are distances along the tractor heading from the rear axle S1;
        trailer offsets are along the trailer heading from the axle S2. The ``n`` circles
        of a body split its rectangle into ``n`` equal squares-ish cells and each circle
        circumscribes one cell, so the union covers the rectangle.
        """
        def cover(length: float, rear: float, n: int) -> tuple[np.ndarray, float]:
            cell = length / n
            offsets = -rear + cell * (np.arange(n) + 0.5)
            return offsets, math.hypot(cell / 2.0, self.width / 2.0)

        t_off, t_r = cover(self.tractor_length, self.tractor_rear_overhang, n_tractor)
        r_off, r_r = cover(self.trailer_body_length, self.trailer_rear_overhang, n_trailer)
        return t_off, r_off, t_r, r_r

    def rectangles(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Corners of the tractor and trailer rectangles for ``state = (x, y, yaw, hitch)``.

        Returns two ``(4, 2)`` arrays [m], counter-clockwise.
        """
        x, y, yaw, hitch = (float(v) for v in state[:4])
        e2 = np.array([math.cos(yaw), math.sin(yaw)])
        yaw1 = yaw + hitch
        e1 = np.array([math.cos(yaw1), math.sin(yaw1)])
        s2 = np.array([x, y])
        s1 = s2 + self.trailer_length * e2 + self.hitch_offset * e1

        def rect(origin: np.ndarray, axis: np.ndarray, back: float, front: float) -> np.ndarray:
            normal = np.array([-axis[1], axis[0]]) * self.width / 2.0
            rear_c = origin - back * axis
            front_c = origin + front * axis
            return np.array([rear_c - normal, front_c - normal, front_c + normal, rear_c + normal])

        tractor = rect(s1, e1, self.tractor_rear_overhang, self.tractor_wheelbase + self.tractor_front_overhang)
        trailer = rect(s2, e2, self.trailer_rear_overhang, self.trailer_length + self.trailer_front_overhang)
        return tractor, trailer
