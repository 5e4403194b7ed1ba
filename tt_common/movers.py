"""Moving obstacles: a scripted motion for the simulators, and the rows the planner constrains against.

A :class:`MovingObstacle` is a circle of fixed radius whose centre moves either at a constant
velocity or through timed waypoints (piecewise linear, at rest before the first and after the
last). It is the ground truth of the simulators (the PyBullet world moves a kinematic body along
it, the headless plant measures clearance against it) and is read from the ``obstacles:`` entries
of a scenario that carry ``velocity`` or ``waypoints``::

    obstacles:
      - {x: 12.0, y: -6.0, radius: 0.4, velocity: [0.0, 0.5]}            # from (12, -6) at 0.5 m/s north
      - {x: 30.0, y: 0.0, radius: 0.5, waypoints: [[10.0, 20.0, 0.0],     # [t, x, y]: at (20, 0) at t = 10 s,
                                                  [40.0, 20.0, 0.0],     # waits there until t = 40 s,
                                                  [50.0, 20.0, 8.0]]}    # then leaves to (20, 8)

The planner sees obstacles as rows ``x, y, radius, vx, vy`` (:data:`COLUMNS`): where an obstacle
is now and how fast it moves. A static obstacle is a row with zero velocity, and the older
three-column form ``x, y, radius`` is read as static (:func:`as_rows`). Pure NumPy.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

import numpy as np

from tt_common.errors import ConfigError, check_keys

COLUMNS = 5
"""Obstacle rows: x, y, radius [m], vx, vy [m/s]."""
SPEED_MAX = 20.0
"""Fastest obstacle a scenario may script [m/s]."""
WAYPOINTS_MAX = 1000
"""Most timed waypoints of one obstacle."""


def as_rows(obstacles) -> np.ndarray:
    """Obstacles as ``(K, 5)`` rows ``x, y, radius, vx, vy``; ``(K, 3)`` rows are static (zero velocity)."""
    a = np.asarray(obstacles, dtype=float)
    if a.size == 0:
        return np.zeros((0, COLUMNS))
    if a.ndim == 1:
        a = a.reshape(1, -1)
    if a.shape[1] == COLUMNS:
        return a
    if a.shape[1] == 3:
        return np.column_stack([a, np.zeros((len(a), 2))])
    raise ValueError(f"obstacles: rows of 3 (x, y, radius) or 5 (x, y, radius, vx, vy) values, got {a.shape[1]}")


def advance(rows: np.ndarray, t: float) -> np.ndarray:
    """``rows`` (see :func:`as_rows`) moved ``t`` seconds on at their velocities (still ``(K, 5)``)."""
    out = as_rows(rows).copy()
    out[:, 0] += t * out[:, 3]
    out[:, 1] += t * out[:, 4]
    return out


def predict(rows: np.ndarray, t: float) -> np.ndarray:
    """Centres and radii ``(K, 3)`` of ``rows`` (see :func:`as_rows`) ``t`` seconds ahead at constant velocity."""
    return advance(rows, t)[:, :3]


def is_moving(rows: np.ndarray, speed: float = 1e-6) -> np.ndarray:
    """Boolean mask of the rows moving faster than ``speed`` [m/s]."""
    rows = as_rows(rows)
    return np.hypot(rows[:, 3], rows[:, 4]) > speed


@dataclasses.dataclass(frozen=True)
class MovingObstacle:
    """A circle moving along ``times`` / ``points`` (piecewise linear), or at ``velocity`` forever."""

    radius: float
    times: tuple[float, ...]
    """Increasing times [s] of the timed points; the first is 0."""
    points: tuple[tuple[float, float], ...]
    """Centres [m] at ``times``."""
    velocity: tuple[float, float] | None = None
    """Constant velocity [m/s] from ``points[0]`` at t = 0 (then ``times`` is ``(0,)``)."""

    @classmethod
    def constant(cls, x: float, y: float, radius: float, vx: float, vy: float) -> "MovingObstacle":
        return cls(float(radius), (0.0,), ((float(x), float(y)),), (float(vx), float(vy)))

    @classmethod
    def timed(cls, x: float, y: float, radius: float, waypoints) -> "MovingObstacle":
        """From ``(x, y)`` at t = 0 through ``waypoints`` rows ``[t, x, y]`` (t increasing, > 0)."""
        times = (0.0, *(float(w[0]) for w in waypoints))
        points = ((float(x), float(y)), *((float(w[1]), float(w[2])) for w in waypoints))
        return cls(float(radius), times, points)

    def position(self, t: float) -> np.ndarray:
        """Centre ``(x, y)`` at time ``t`` [s]."""
        if self.velocity is not None:
            return np.array(self.points[0]) + max(t, 0.0) * np.array(self.velocity)
        times = self.times
        if t <= times[0]:
            return np.array(self.points[0])
        if t >= times[-1]:
            return np.array(self.points[-1])
        i = int(np.searchsorted(times, t, side="right")) - 1
        f = (t - times[i]) / (times[i + 1] - times[i])
        a, b = np.array(self.points[i]), np.array(self.points[i + 1])
        return a + f * (b - a)

    def velocity_at(self, t: float) -> np.ndarray:
        """Velocity ``(vx, vy)`` at time ``t`` [s] (of the segment ``t`` lies on)."""
        if self.velocity is not None:
            return np.array(self.velocity)
        times = self.times
        if t < times[0] or t >= times[-1]:
            return np.zeros(2)
        i = int(np.searchsorted(times, t, side="right")) - 1
        return (np.array(self.points[i + 1]) - np.array(self.points[i])) / (times[i + 1] - times[i])

    def row(self, t: float) -> np.ndarray:
        """The planner's row ``x, y, radius, vx, vy`` at time ``t``."""
        p, v = self.position(t), self.velocity_at(t)
        return np.array([p[0], p[1], self.radius, v[0], v[1]])

    def final_position(self) -> np.ndarray | None:
        """Where a timed obstacle comes to rest; None for a constant velocity (it never does)."""
        return None if self.velocity is not None else np.array(self.points[-1])

    def to_dict(self) -> dict:
        """The scenario entry of this obstacle (:func:`parse_mover` reads it back)."""
        x, y = self.points[0]
        out: dict[str, Any] = {"x": x, "y": y, "radius": self.radius}
        if self.velocity is not None:
            out["velocity"] = list(self.velocity)
        else:
            out["waypoints"] = [[t, px, py] for t, (px, py) in zip(self.times[1:], self.points[1:])]
        return out


def rows_at(movers, t: float) -> np.ndarray:
    """The planner's rows ``(K, 5)`` of ``movers`` at time ``t``."""
    return np.array([m.row(t) for m in movers], dtype=float).reshape(-1, COLUMNS)


def circles_at(movers, t: float) -> np.ndarray:
    """True centres and radii ``(K, 3)`` of ``movers`` at time ``t``."""
    return rows_at(movers, t)[:, :3]


def _number(value: Any, where: str, limit: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    if abs(float(value)) > limit:
        raise ConfigError(f"{where}: must be within +-{limit:g}, got {value!r}")
    return float(value)


def parse_mover(entry: Mapping[str, Any], where: str, coordinate_max: float, radius_max: float
                ) -> MovingObstacle | None:
    """The :class:`MovingObstacle` of one ``obstacles:`` entry, or None for a static one
    (no ``velocity`` / ``waypoints``). Raises :class:`ConfigError` naming the bad key."""
    check_keys(entry, ("x", "y", "radius", "velocity", "waypoints"), where, required=("x", "y", "radius"))
    x, y = _number(entry["x"], f"{where}.x", coordinate_max), _number(entry["y"], f"{where}.y", coordinate_max)
    radius = _number(entry["radius"], f"{where}.radius", radius_max)
    if radius <= 0:
        raise ConfigError(f"{where}.radius: must be > 0, got {entry['radius']!r}")
    if "velocity" in entry and "waypoints" in entry:
        raise ConfigError(f"{where}: velocity and waypoints: give one of them, not both")
    if "velocity" in entry:
        v = entry["velocity"]
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise ConfigError(f"{where}.velocity: expected [vx, vy] in m/s, got {v!r}")
        vx, vy = (_number(c, f"{where}.velocity", SPEED_MAX) for c in v)
        if math.hypot(vx, vy) > SPEED_MAX:
            raise ConfigError(f"{where}.velocity: speed must be <= {SPEED_MAX:g} m/s, got {math.hypot(vx, vy):g}")
        return MovingObstacle.constant(x, y, radius, vx, vy)
    if "waypoints" in entry:
        wps = entry["waypoints"]
        if not isinstance(wps, (list, tuple)) or not 1 <= len(wps) <= WAYPOINTS_MAX:
            raise ConfigError(f"{where}.waypoints: expected a list of 1-{WAYPOINTS_MAX} [t, x, y], got {wps!r}")
        rows, last_t, last_p = [], 0.0, (x, y)
        for i, w in enumerate(wps):
            wi = f"{where}.waypoints[{i}]"
            if not isinstance(w, (list, tuple)) or len(w) != 3:
                raise ConfigError(f"{wi}: expected [t, x, y], got {w!r}")
            t = _number(w[0], f"{wi}.t", 1e5)
            px, py = _number(w[1], f"{wi}.x", coordinate_max), _number(w[2], f"{wi}.y", coordinate_max)
            if t <= last_t:
                raise ConfigError(f"{wi}.t: times must increase from 0, got {t:g} after {last_t:g}")
            speed = math.hypot(px - last_p[0], py - last_p[1]) / (t - last_t)
            if speed > SPEED_MAX:
                raise ConfigError(f"{wi}: reaching it needs {speed:g} m/s, more than {SPEED_MAX:g}")
            rows.append((t, px, py))
            last_t, last_p = t, (px, py)
        return MovingObstacle.timed(x, y, radius, rows)
    return None


def parse_movers_text(text: str, where: str = "moving_obstacles", coordinate_max: float = 1.0e5,
                      radius_max: float = 1.0e3) -> tuple[MovingObstacle, ...]:
    """Moving obstacles from YAML (or JSON) text: a list of scenario ``obstacles`` entries, each with
    ``velocity`` or ``waypoints`` (how the simulator node's ``moving_obstacles`` parameter is given)."""
    import yaml
    if not text.strip():
        return ()
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        raise ConfigError(f"{where}: malformed YAML") from None
    if not isinstance(data, list):
        raise ConfigError(f"{where}: expected a list of {{x, y, radius, velocity | waypoints}}, got {data!r}")
    out = []
    for i, entry in enumerate(data):
        w = f"{where}[{i}]"
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{w}: expected a mapping {{x, y, radius, velocity | waypoints}}, got {entry!r}")
        mover = parse_mover(entry, w, coordinate_max, radius_max)
        if mover is None:
            raise ConfigError(f"{w}: a moving obstacle needs velocity or waypoints")
        out.append(mover)
    return tuple(out)


def movers_text(movers) -> str:
    """The text :func:`parse_movers_text` reads back (JSON, one line)."""
    import json
    return json.dumps([m.to_dict() for m in movers])
