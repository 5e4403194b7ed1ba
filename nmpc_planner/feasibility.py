"""Checks that refuse a mission that cannot succeed, before the vehicle moves.

:func:`check_mission` is shared by the headless loop (a scenario that fails it is refused with
exit status 2) and the planner node (a goal or path that fails it is rejected with the reason
on ``nmpc/mission``, and the vehicle stays stopped). Each check is cheap and decides on true
geometry: the vehicle's rectangles, the obstacles' circles, the position box.

Pure Python: no rclpy.
"""

from __future__ import annotations

import math

import numpy as np

from nmpc_planner.mission import Mission
from nmpc_planner.model import steady_hitch, steady_steer
from nmpc_planner.path import ReferencePath
from nmpc_planner.ocp import NmpcSettings
from tt_common.errors import ConfigError
from tt_common.vehicle import VehicleParams


class InfeasibleMission(ConfigError):
    """The mission cannot succeed as given (its message names the obstacle or the point)."""


def rectangle_circle_clearance(corners: np.ndarray, center: np.ndarray, radius: float) -> float:
    """Signed clearance [m] between a convex polygon (4, 2) and a circle; < 0 means overlap."""
    inside = True
    best = math.inf
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        ab = b - a
        t = float(np.clip(np.dot(center - a, ab) / np.dot(ab, ab), 0.0, 1.0))
        best = min(best, float(np.hypot(*(center - (a + t * ab)))))
        cross = ab[0] * (center[1] - a[1]) - ab[1] * (center[0] - a[0])
        if cross < 0:
            inside = False
    return (-best if inside else best) - radius


def vehicle_clearance(vehicle: VehicleParams, state: np.ndarray, obstacles: np.ndarray) -> float:
    """Smallest clearance [m] between the true tractor/trailer rectangles and the obstacles."""
    if len(obstacles) == 0:
        return math.inf
    rects = vehicle.rectangles(state)
    return min(rectangle_circle_clearance(r, ob[:2], ob[2]) for r in rects for ob in obstacles)


def _overlapping(vehicle: VehicleParams, state: np.ndarray, obstacles: np.ndarray) -> int | None:
    """Index of the first obstacle the vehicle at ``state`` overlaps, or None."""
    rects = vehicle.rectangles(state)
    for k, ob in enumerate(obstacles):
        if min(rectangle_circle_clearance(r, ob[:2], ob[2]) for r in rects) < 0.0:
            return k
    return None


def _obstacle(k: int, ob: np.ndarray) -> str:
    return f"obstacle {k} at ({ob[0]:.2f}, {ob[1]:.2f}), radius {ob[2]:.2f} m"


def _outside_box(x: float, y: float, settings: NmpcSettings) -> str | None:
    for value, name, (lo, hi) in ((x, "x_range", settings.x_range), (y, "y_range", settings.y_range)):
        if not lo <= value <= hi:
            return f"{value:.2f} is outside limits.{name} [{lo:g}, {hi:g}]"
    return None


def path_limits(vehicle: VehicleParams, settings: NmpcSettings, path: ReferencePath, direction: int) -> list[str]:
    """What a path asks of the vehicle beyond its limits: for the point whose steady turn (the hitch
    that holds the trailer on its curvature, in ``direction``, and the steering that holds that hitch)
    needs the most, compared with ``hitch_max - hitch_margin`` and ``steering_max``. Raises
    :class:`InfeasibleMission` naming the arc length, the needed and the allowed value when the need
    exceeds the limit by more than ``path_limit_margin``; returns the warnings of those within it.
    A path that carries its own hitch and steering (a planned, feasible trajectory) is not checked."""
    if path.hitch is not None and path.steer is not None:
        return []
    hitch = np.array([steady_hitch(direction * k, vehicle) for k in path.curvature])
    steer = np.array([steady_steer(h, vehicle) for h in hitch])
    warnings = []
    for name, values, allowed, limit in (
            ("hitch", hitch, settings.hitch_max - settings.hitch_margin, "planner.hitch_max - planner.hitch_margin"),
            ("steering", steer, settings.steering_max, "planner.steering_max")):
        i = int(np.argmax(np.abs(values)))
        need = float(abs(values[i]))
        if need <= allowed:
            continue
        text = (f"path: at {path.s[i]:.2f} m of {path.length:.2f} m (curvature {path.curvature[i]:+.3f} 1/m, "
                f"radius {1.0 / max(abs(path.curvature[i]), 1e-9):.2f} m) the steady turn needs a {name} of "
                f"{need:.3f} rad, {limit} allows {allowed:.3f} rad")
        if need > allowed * (1.0 + settings.path_limit_margin):
            raise InfeasibleMission(text)
        warnings.append(f"{text}: within planner.path_limit_margin ({settings.path_limit_margin:g}), tracked "
                        "at the limit")
    return warnings


def check_mission(vehicle: VehicleParams, settings: NmpcSettings, start: np.ndarray, mission: Mission) -> list[str]:
    """Raise :class:`InfeasibleMission` when the mission cannot succeed from ``start``:

    - the vehicle at the start overlaps an obstacle;
    - the goal (trailer axle) lies inside an obstacle plus the safety margin, or the vehicle at the
      goal pose overlaps one;
    - the start, the goal or a path point lies outside the position box;
    - a path point lies inside an obstacle plus the safety margin;
    - the path turns tighter than the hitch and steering limits allow (:func:`path_limits`).

    Returns the warnings of a mission accepted near its limits.
    """
    start = np.asarray(start, dtype=float)
    obstacles = np.asarray(mission.obstacles, dtype=float).reshape(-1, 3)
    margin = settings.safety_margin
    k = _overlapping(vehicle, start, obstacles)
    if k is not None:
        raise InfeasibleMission(f"start: the vehicle at ({start[0]:.2f}, {start[1]:.2f}) overlaps "
                                f"{_obstacle(k, obstacles[k])}")
    why = _outside_box(start[0], start[1], settings)
    if why:
        raise InfeasibleMission(f"start: {why}")
    goal = mission.goal
    why = _outside_box(goal.x, goal.y, settings)
    if why:
        raise InfeasibleMission(f"goal: {why}")
    if len(obstacles):
        d = np.hypot(obstacles[:, 0] - goal.x, obstacles[:, 1] - goal.y) - obstacles[:, 2] - margin
        k = int(np.argmin(d))
        if d[k] < 0.0:
            raise InfeasibleMission(f"goal: ({goal.x:.2f}, {goal.y:.2f}) lies inside {_obstacle(k, obstacles[k])} "
                                    f"plus the {margin:g} m safety margin")
        k = _overlapping(vehicle, goal.state, obstacles)
        if k is not None:
            raise InfeasibleMission(f"goal: the vehicle at the goal pose overlaps {_obstacle(k, obstacles[k])}")
    path = mission.path
    if path is not None:
        pts = path.points
        (x0, x1), (y0, y1) = settings.x_range, settings.y_range
        out = np.nonzero((pts[:, 0] < x0) | (pts[:, 0] > x1) | (pts[:, 1] < y0) | (pts[:, 1] > y1))[0]
        if len(out):
            i = int(out[0])
            raise InfeasibleMission(f"path: point {i} ({pts[i, 0]:.2f}, {pts[i, 1]:.2f}): "
                                    f"{_outside_box(pts[i, 0], pts[i, 1], settings)}")
        if len(obstacles):
            d = (np.hypot(pts[:, None, 0] - obstacles[None, :, 0], pts[:, None, 1] - obstacles[None, :, 1])
                 - obstacles[None, :, 2] - margin)
            i, k = np.unravel_index(int(np.argmin(d)), d.shape)
            if d[i, k] < 0.0:
                raise InfeasibleMission(f"path: point {i} ({pts[i, 0]:.2f}, {pts[i, 1]:.2f}) lies inside "
                                        f"{_obstacle(k, obstacles[k])} plus the {margin:g} m safety margin")
        return path_limits(vehicle, settings, path, mission.direction_sign())
    return []


def check_movers(vehicle: VehicleParams, settings: NmpcSettings, start: np.ndarray, mission: Mission,
                 movers) -> None:
    """Raise :class:`InfeasibleMission` when a moving obstacle (:class:`tt_common.movers.MovingObstacle`)
    makes the mission impossible: it overlaps the vehicle at the start (t = 0), or it comes to rest
    on the goal (inside the safety margin of the goal point, or overlapping the vehicle at the goal pose)."""
    margin = settings.safety_margin
    goal = mission.goal
    for k, mover in enumerate(movers):
        ob = np.array([*mover.position(0.0), mover.radius])
        if _overlapping(vehicle, np.asarray(start, float), ob[None, :]) is not None:
            raise InfeasibleMission(f"start: the vehicle at ({start[0]:.2f}, {start[1]:.2f}) overlaps moving "
                                    f"{_obstacle(k, ob)} at t = 0")
        rest = mover.final_position()
        if rest is None:
            continue
        ob = np.array([*rest, mover.radius])
        if (math.hypot(rest[0] - goal.x, rest[1] - goal.y) - mover.radius - margin < 0.0
                or _overlapping(vehicle, goal.state, ob[None, :]) is not None):
            raise InfeasibleMission(f"goal: moving {_obstacle(k, ob)} comes to rest on the goal "
                                    f"({goal.x:.2f}, {goal.y:.2f}) at t = {mover.times[-1]:g} s")
