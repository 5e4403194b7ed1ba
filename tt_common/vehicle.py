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

With more trailers (``extra_trailer_length`` not empty) the chain is tractor, trailer 1 (the keys
above), trailer 2, ... trailer N, front to back. Trailer i has its hitch ``extra_hitch_offset``
behind the axle of the unit ahead of it and its axle ``extra_trailer_length`` behind the hitch;
the state's position is then the axle of the *last* trailer (see :meth:`VehicleParams.axle_poses`).
"""

from __future__ import annotations

import dataclasses
import functools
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
EXTRA_TRAILER_KEYS = {"extra_trailer_length": "trailer_length", "extra_hitch_offset": "hitch_offset",
                      "extra_trailer_front_overhang": "trailer_front_overhang",
                      "extra_trailer_rear_overhang": "trailer_rear_overhang"}
"""The lists that describe the trailers behind the first, front to back, each with the one-trailer
key whose range its entries keep (and whose value an empty overhang list repeats)."""


@dataclasses.dataclass(frozen=True)
class Trailer:
    """One trailer of the chain [m]."""

    length: float
    """Hitch (kingpin) to the trailer's axle midpoint."""
    hitch_offset: float
    """The hitch behind the axle of the unit ahead (the tractor's rear axle for the first trailer)."""
    front_overhang: float
    """Kingpin to the trailer's front face."""
    rear_overhang: float
    """Axle to the trailer's rear face."""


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
    extra_trailer_length: tuple[float, ...] = ()
    """Trailers behind the first, front to back: hitch to axle of each [m], one entry per trailer
    (empty: one trailer)."""
    extra_hitch_offset: tuple[float, ...] = ()
    """Hitch of each extra trailer behind the axle of the trailer ahead of it [m] (empty: 0, on-axle)."""
    extra_trailer_front_overhang: tuple[float, ...] = ()
    """Kingpin to the front face of each extra trailer [m] (empty: trailer_front_overhang)."""
    extra_trailer_rear_overhang: tuple[float, ...] = ()
    """Axle to the rear face of each extra trailer [m] (empty: trailer_rear_overhang)."""

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name in EXTRA_TRAILER_KEYS:
                self._check_extra(field.name, value)
                continue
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
        n = len(self.extra_trailer_length)
        for name in EXTRA_TRAILER_KEYS:
            given = len(getattr(self, name))
            if name != "extra_trailer_length" and given not in (0, n):
                raise ConfigError(f"vehicle.{name}: {given} entries for {n} extra trailer(s) "
                                  f"(extra_trailer_length); give {n} or none")

    def _check_extra(self, name: str, value: Any) -> None:
        if not isinstance(value, tuple):
            raise ConfigError(f"vehicle.{name}: expected a list of numbers, got {value!r}")
        lo, hi = VEHICLE_RANGES[EXTRA_TRAILER_KEYS[name]]
        for i, entry in enumerate(value):
            if (not isinstance(entry, (int, float)) or isinstance(entry, bool) or not math.isfinite(entry)
                    or not lo <= entry <= hi):
                raise ConfigError(f"vehicle.{name}[{i}]: expected a number within [{lo:g}, {hi:g}] m, got {entry!r}")
            if name == "extra_trailer_length" and entry <= 0.0:
                raise ConfigError(f"vehicle.{name}[{i}]: must be > 0, got {entry!r}")

    # -- construction ---------------------------------------------------------------
    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = "vehicle") -> "VehicleParams":
        names = [f.name for f in dataclasses.fields(cls)]
        check_keys(data, names, where)
        values = {}
        for key, value in data.items():
            if key in EXTRA_TRAILER_KEYS:
                if not isinstance(value, (list, tuple)) or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                                               for v in value):
                    raise ConfigError(f"{where}.{key}: expected a list of numbers, got {value!r}")
                values[key] = tuple(float(v) for v in value)
                continue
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

    # -- the chain -------------------------------------------------------------------
    @property
    def n_trailers(self) -> int:
        """Number of trailers N (1 + the extra ones)."""
        return 1 + len(self.extra_trailer_length)

    @property
    def state_size(self) -> int:
        """Length of the state ``(x, y, yaw, hitch_1, ..., hitch_N)``: 3 + N."""
        return 3 + self.n_trailers

    @functools.cached_property
    def trailers(self) -> tuple[Trailer, ...]:
        """The trailers, front to back: the first from the one-trailer keys, then the extra ones."""
        n = len(self.extra_trailer_length)
        offsets = self.extra_hitch_offset or (0.0,) * n
        fronts = self.extra_trailer_front_overhang or (self.trailer_front_overhang,) * n
        rears = self.extra_trailer_rear_overhang or (self.trailer_rear_overhang,) * n
        first = Trailer(self.trailer_length, self.hitch_offset, self.trailer_front_overhang, self.trailer_rear_overhang)
        return (first,) + tuple(Trailer(*t) for t in zip(self.extra_trailer_length, offsets, fronts, rears))

    @property
    def hitch_joints(self) -> tuple[str, ...]:
        """The URDF's and joint_states' names of the hitches, front to back: ``hitch_joint``, then
        ``hitch_joint_2`` .. ``hitch_joint_N``."""
        return ("hitch_joint",) + tuple(f"hitch_joint_{i}" for i in range(2, self.n_trailers + 1))

    @property
    def trailer_links(self) -> tuple[str, ...]:
        """The URDF's (and TF's) trailer links, front to back: ``trailer_link``, then ``trailer_link_2`` ..
        ``trailer_link_N``; each link's origin is its kingpin."""
        return ("trailer_link",) + tuple(f"trailer_link_{i}" for i in range(2, self.n_trailers + 1))

    @property
    def chain_length(self) -> float:
        """The last trailer's axle to the tractor's rear axle, the chain straight [m]: every trailer's
        length and hitch offset."""
        return sum(t.length + t.hitch_offset for t in self.trailers)

    def axle_poses(self, state, lib: Any = math) -> list[tuple[Any, Any, Any]]:
        """Axle midpoint and yaw ``(x, y, yaw)`` of every unit, the tractor first (S1) and the last
        trailer last (the state's own pose). ``state = (x, y, yaw, hitch_1, ..., hitch_N)`` with hitch_i
        the yaw of the unit ahead less that of trailer i; ``lib`` gives ``sin`` and ``cos`` (math,
        numpy for states as columns, or casadi for symbols)."""
        trailers = self.trailers
        x, y, yaw = state[0], state[1], state[2]
        poses = [(x, y, yaw)]
        for i in range(len(trailers) - 1, -1, -1):        # back to front
            hx = x + trailers[i].length * lib.cos(yaw)
            hy = y + trailers[i].length * lib.sin(yaw)
            yaw = yaw + state[3 + i]
            x = hx + trailers[i].hitch_offset * lib.cos(yaw)
            y = hy + trailers[i].hitch_offset * lib.sin(yaw)
            poses.append((x, y, yaw))
        return poses[::-1]

    def state_from_first_trailer(self, x: float, y: float, yaw: float, hitches) -> np.ndarray:
        """The state ``(x, y, yaw, hitch_1, ..., hitch_N)`` (the last trailer's axle) of a vehicle whose
        first trailer's axle is at ``(x, y, yaw)`` with ``hitches`` (N,) front to back: the inverse of
        ``axle_poses(state)[1]``. With one trailer, that pose and hitch as they are."""
        hitches = [float(h) for h in hitches]
        if len(hitches) != self.n_trailers:
            raise ValueError(f"{len(hitches)} hitch angle(s) for {self.n_trailers} trailer(s)")
        for trailer, hitch in zip(self.trailers[1:], hitches[1:]):     # front to back
            x -= trailer.hitch_offset * math.cos(yaw)
            y -= trailer.hitch_offset * math.sin(yaw)
            yaw -= hitch
            x -= trailer.length * math.cos(yaw)
            y -= trailer.length * math.sin(yaw)
        return np.array([x, y, yaw, *hitches])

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
        """Covering circles of the tractor and the first trailer.

        Returns ``(tractor_offsets, trailer_offsets, tractor_radius, trailer_radius)``; see
        :meth:`unit_circles`, whose first two entries these are."""
        (t_off, t_r), (r_off, r_r) = self.unit_circles(n_tractor, n_trailer)[:2]
        return t_off, r_off, t_r, r_r

    def unit_circles(self, n_tractor: int, n_trailer: int) -> list[tuple[np.ndarray, float]]:
        """Covering circles ``(offsets, radius)`` of every unit, the tractor first.

        Offsets are distances along the unit's heading from its axle midpoint (the tractor's rear
        axle S1, a trailer's axle). The ``n`` circles of a body split its rectangle into ``n`` equal
        cells and each circle circumscribes one cell, so the union covers the rectangle."""
        def cover(length: float, rear: float, n: int) -> tuple[np.ndarray, float]:
            cell = length / n
            offsets = -rear + cell * (np.arange(n) + 0.5)
            return offsets, math.hypot(cell / 2.0, self.width / 2.0)

        out = [cover(self.tractor_length, self.tractor_rear_overhang, n_tractor)]
        for t in self.trailers:
            out.append(cover(t.front_overhang + t.length + t.rear_overhang, t.rear_overhang, n_trailer))
        return out

    def rectangles(self, state: np.ndarray) -> tuple[np.ndarray, ...]:
        """Corners of the tractor and trailer rectangles for ``state = (x, y, yaw, hitch_1, ...)``: the
        tractor's, then each trailer's, front to back. Each a ``(4, 2)`` array [m], counter-clockwise."""
        poses = self.axle_poses([float(v) for v in state[:self.state_size]])

        def rect(pose, back: float, front: float) -> np.ndarray:
            origin, axis = np.array(pose[:2]), np.array([math.cos(pose[2]), math.sin(pose[2])])
            normal = np.array([-axis[1], axis[0]]) * self.width / 2.0
            rear_c = origin - back * axis
            front_c = origin + front * axis
            return np.array([rear_c - normal, front_c - normal, front_c + normal, rear_c + normal])

        tractor = rect(poses[0], self.tractor_rear_overhang, self.tractor_wheelbase + self.tractor_front_overhang)
        return (tractor,) + tuple(rect(pose, t.rear_overhang, t.length + t.front_overhang)
                                  for pose, t in zip(poses[1:], self.trailers))
