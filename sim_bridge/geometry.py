"""Static world geometry shared by the PyBullet world and the analytic lidar.

A world is a list of primitives on a flat ground plane (z = 0): vertical cylinders
(obstacles, poles, tanks) and yawed boxes (walls, buildings, containers). The same list
builds the PyBullet collision bodies and feeds the NumPy ray caster, so the two can be
checked against each other. Pure Python + NumPy: no rclpy, no pybullet.

A world file (``config/worlds/*.yaml``)::

    name: yard
    cylinders: [{x: 0, y: 0, radius: 0.2, height: 4.0}, ...]
    boxes: [{x: 0, y: 0, yaw: 0, size: [sx, sy, sz]}, ...]

A scenario's ``obstacles`` are added as cylinders of ``obstacle_height``.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from tt_common.errors import ConfigError, check_keys, read_yaml_mapping
from tt_common.resources import package_share

OBSTACLE_HEIGHT = 2.0
"""Height of a scenario obstacle cylinder [m]."""


@dataclasses.dataclass(frozen=True)
class Cylinder:
    x: float
    y: float
    radius: float
    height: float
    kind: str = "structure"
    """``obstacle`` for the scenario's obstacles (what perception must find), else ``structure``."""

    @property
    def bound_radius(self) -> float:
        return self.radius


@dataclasses.dataclass(frozen=True)
class Box:
    x: float
    y: float
    yaw: float
    size: tuple[float, float, float]
    kind: str = "structure"

    @property
    def bound_radius(self) -> float:
        return 0.5 * math.hypot(self.size[0], self.size[1])


@dataclasses.dataclass(frozen=True)
class World:
    name: str
    cylinders: tuple[Cylinder, ...] = ()
    boxes: tuple[Box, ...] = ()

    def with_obstacles(self, obstacles: np.ndarray, height: float = OBSTACLE_HEIGHT) -> "World":
        extra = tuple(Cylinder(float(o[0]), float(o[1]), float(o[2]), height, "obstacle")
                      for o in np.asarray(obstacles, dtype=float).reshape(-1, 3))
        return dataclasses.replace(self, cylinders=self.cylinders + extra)

    @property
    def obstacles(self) -> np.ndarray:
        """(K, 3) x, y, radius of the scenario's obstacles."""
        rows = [[c.x, c.y, c.radius] for c in self.cylinders if c.kind == "obstacle"]
        return np.array(rows, dtype=float).reshape(-1, 3)


def _num(value: Any, where: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    if positive and value <= 0:
        raise ConfigError(f"{where}: must be > 0, got {value!r}")
    return float(value)


def parse_world(data: Mapping[str, Any], where: str) -> World:
    check_keys(data, ("name", "description", "cylinders", "boxes"), where, required=("name",))
    cylinders = []
    for i, c in enumerate(data.get("cylinders", []) or []):
        w = f"{where}: cylinders[{i}]"
        if not isinstance(c, Mapping):
            raise ConfigError(f"{w}: expected a mapping {{x, y, radius, height}}, got {c!r}")
        check_keys(c, ("x", "y", "radius", "height"), w, required=("x", "y", "radius", "height"))
        cylinders.append(Cylinder(_num(c["x"], f"{w}.x"), _num(c["y"], f"{w}.y"),
                                  _num(c["radius"], f"{w}.radius", True), _num(c["height"], f"{w}.height", True)))
    boxes = []
    for i, b in enumerate(data.get("boxes", []) or []):
        w = f"{where}: boxes[{i}]"
        if not isinstance(b, Mapping):
            raise ConfigError(f"{w}: expected a mapping {{x, y, yaw, size}}, got {b!r}")
        check_keys(b, ("x", "y", "yaw", "size"), w, required=("x", "y", "size"))
        size = b["size"]
        if not isinstance(size, (list, tuple)) or len(size) != 3:
            raise ConfigError(f"{w}.size: expected [sx, sy, sz], got {size!r}")
        boxes.append(Box(_num(b["x"], f"{w}.x"), _num(b["y"], f"{w}.y"), _num(b.get("yaw", 0.0), f"{w}.yaw"),
                         tuple(_num(s, f"{w}.size", True) for s in size)))
    return World(str(data["name"]), tuple(cylinders), tuple(boxes))


def load_world(name_or_path: str | Path) -> World:
    """A world by name (``config/worlds/<name>.yaml``) or by file path."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = package_share("config", "worlds", f"{name_or_path}.yaml")
    return parse_world(read_yaml_mapping(path), str(path))


# -- ray casting ----------------------------------------------------------------------------
def _ray_cylinder(origin: np.ndarray, dirs: np.ndarray, c: Cylinder) -> np.ndarray:
    """Distance along each unit ray to the cylinder (side or top cap); inf on a miss."""
    ox, oy = origin[0] - c.x, origin[1] - c.y
    dx, dy, dz = dirs[:, 0], dirs[:, 1], dirs[:, 2]
    a = dx * dx + dy * dy
    b = 2.0 * (ox * dx + oy * dy)
    cc = ox * ox + oy * oy - c.radius * c.radius
    disc = b * b - 4.0 * a * cc
    t = np.full(len(dirs), np.inf)
    ok = (disc >= 0.0) & (a > 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        t_side = (-b - np.sqrt(np.where(ok, disc, 0.0))) / (2.0 * np.where(ok, a, 1.0))
    z = origin[2] + t_side * dz
    side = ok & (t_side > 0.0) & (z >= 0.0) & (z <= c.height)
    t[side] = t_side[side]
    # top cap, seen from above
    if origin[2] > c.height:
        with np.errstate(invalid="ignore", divide="ignore"):
            t_cap = (c.height - origin[2]) / dz
        px = ox + t_cap * dx
        py = oy + t_cap * dy
        cap = (dz < 0.0) & (px * px + py * py <= c.radius * c.radius) & (t_cap > 0.0)
        t = np.where(cap & (t_cap < t), t_cap, t)
    return t


def _ray_box(origin: np.ndarray, dirs: np.ndarray, b: Box) -> np.ndarray:
    """Slab test in the box frame; inf on a miss."""
    cy, sy = math.cos(b.yaw), math.sin(b.yaw)
    rel = origin - np.array([b.x, b.y, b.size[2] / 2.0])
    o = np.array([cy * rel[0] + sy * rel[1], -sy * rel[0] + cy * rel[1], rel[2]])
    d = np.stack([cy * dirs[:, 0] + sy * dirs[:, 1], -sy * dirs[:, 0] + cy * dirs[:, 1], dirs[:, 2]], axis=1)
    half = np.array(b.size) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(d == 0.0, 1e-30, d)
    t1 = (-half - o) * inv
    t2 = (half - o) * inv
    lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
    tmin = np.maximum(np.maximum(lo[:, 0], lo[:, 1]), lo[:, 2])
    tmax = np.minimum(np.minimum(hi[:, 0], hi[:, 1]), hi[:, 2])
    hit = (tmax >= tmin) & (tmin > 0.0)
    return np.where(hit, tmin, np.inf)


def _azimuth_span(obj: Cylinder | Box, origin: np.ndarray) -> tuple[float, float, float] | None:
    """Azimuth interval ``(lo, hi)`` [rad, lo in [-pi - 2 pi, pi]] covering ``obj`` seen from ``origin``,
    and a lower bound of its horizontal distance; None when the sensor is over or touching it."""
    cx, cy = obj.x - origin[0], obj.y - origin[1]
    rng = math.hypot(cx, cy)
    centre = math.atan2(cy, cx)
    if isinstance(obj, Cylinder):
        if rng <= obj.radius * 1.05:
            return None
        half = math.asin(min(1.0, obj.radius / rng)) + 1e-3
        return centre - half, centre + half, rng - obj.radius
    # a box: the corners of its footprint, in its own frame and around the sensor
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    hx, hy = obj.size[0] / 2.0, obj.size[1] / 2.0
    lx, ly = c * -cx + s * -cy, -s * -cx + c * -cy            # the sensor in the box frame
    gap_x, gap_y = max(abs(lx) - hx, 0.0), max(abs(ly) - hy, 0.0)
    near = math.hypot(gap_x, gap_y)
    if near <= 0.05 * max(hx, hy, 1e-3):
        return None
    rel = []
    for sx, sy in ((hx, hy), (hx, -hy), (-hx, hy), (-hx, -hy)):
        px, py = cx + c * sx - s * sy, cy + s * sx + c * sy
        rel.append(math.remainder(math.atan2(py, px) - centre, 2.0 * math.pi))
    return centre + min(rel) - 1e-3, centre + max(rel) + 1e-3, near


def cast_rays(world: World, origin: np.ndarray, dirs: np.ndarray, max_range: float,
              with_ground: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Nearest hit of unit rays from ``origin`` (map frame).

    Returns ``(distance, kind)``: distance [m] (inf when nothing within ``max_range``) and an
    int code per ray (0 none, 1 ground, 2 structure, 3 obstacle). Only rays whose azimuth
    falls within an object's angular extent, and that do not climb above its top first, are
    tested against it, which keeps a 28,800-ray scan of a yard at a few milliseconds.
    """
    origin = np.asarray(origin, dtype=float)
    n = len(dirs)
    dist = np.full(n, np.inf)
    kind = np.zeros(n, dtype=np.uint8)
    if with_ground and origin[2] > 0.0:
        with np.errstate(divide="ignore", invalid="ignore"):
            tg = -origin[2] / dirs[:, 2]
        down = (dirs[:, 2] < 0.0) & (tg <= max_range)
        dist[down] = tg[down]
        kind[down] = 1
    az = np.arctan2(dirs[:, 1], dirs[:, 0])
    order = np.argsort(az)
    az_sorted = az[order]
    for obj in (*world.cylinders, *world.boxes):
        span = _azimuth_span(obj, origin)
        if span is None:
            idx = np.arange(n)          # sensor over the footprint or touching its bound: test all
            near = 0.0
        else:
            lo, hi, near = span
            if near > max_range:
                continue
            spans = [(lo, hi)]
            if lo < -math.pi:
                spans = [(lo + 2 * math.pi, math.pi), (-math.pi, hi)]
            elif hi > math.pi:
                spans = [(lo, math.pi), (-math.pi, hi - 2 * math.pi)]
            parts = [order[np.searchsorted(az_sorted, a):np.searchsorted(az_sorted, b_, side="right")]
                     for a, b_ in spans]
            idx = np.concatenate(parts)
        idx = idx[dist[idx] > near]   # rays already stopped (mostly by the ground) short of it
        # rays climbing above its top before they come near it cannot hit it
        top = obj.height if isinstance(obj, Cylinder) else obj.size[2]
        up = dirs[idx, 2]
        idx = idx[(up <= 0.0) | (origin[2] + near * up <= top)]
        if idx.size == 0:
            continue
        sub = dirs[idx]
        t = _ray_cylinder(origin, sub, obj) if isinstance(obj, Cylinder) else _ray_box(origin, sub, obj)
        better = (t < dist[idx]) & (t <= max_range)
        sel = idx[better]
        dist[sel] = t[better]
        kind[sel] = 3 if obj.kind == "obstacle" else 2
    dist[dist > max_range] = np.inf
    kind[~np.isfinite(dist)] = 0
    return dist, kind
