"""Checks that refuse a mission that cannot succeed, before the vehicle moves.

:func:`check_mission` is shared by the headless loop (a scenario that fails it is refused with
exit status 2) and the planner node (a goal or path that fails it is rejected with the reason
on ``nmpc/mission``, and the vehicle stays stopped). Each check is cheap and decides on true
geometry: the vehicle's rectangles, the obstacles' circles, the position box.

:func:`path_change_limits` is not cheap (an IPOPT solve of the transients bound per curvature change
faster than the hitch can follow, 0.3-3 s each): tt-headless runs it before the mission, the node on
its route thread while the vehicle waits for its first plan.

Pure Python: no rclpy.
"""

from __future__ import annotations

import math

import numpy as np

from nmpc_planner import transient
from nmpc_planner.mission import Mission
from nmpc_planner.model import hitch_rate_per_metre
from nmpc_planner.path import ReferencePath, hitch_and_steer
from nmpc_planner.ocp import NmpcSettings, hitch_bounds, hitch_limits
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


def straight(pose: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """A goal's ``(x, y, yaw, hitch)`` as a state of ``vehicle``: the trailers behind the first straight."""
    return np.concatenate([pose, np.zeros(vehicle.state_size - len(pose))])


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
    hitch, steer = hitch_and_steer(path, vehicle, direction)
    warnings = []
    checks = [("hitch", hitch, settings.hitch_max - settings.hitch_margin, "planner.hitch_max - planner.hitch_margin")]
    if vehicle.n_trailers > 1:      # each hitch against its own limit
        checks = [(f"hitch {i + 1}", hitch[:, i], limit - settings.hitch_margin,
                   ("planner.hitch_max" if i == 0 else f"planner.extra_hitch_max[{i - 1}]") + " - planner.hitch_margin")
                  for i, limit in enumerate(hitch_limits(settings, vehicle))]
    for name, values, allowed, limit in (
            *checks, ("steering", steer, settings.steering_max, "planner.steering_max")):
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


def horizon_warning(vehicle: VehicleParams, settings: NmpcSettings) -> str | None:
    """A warning when the horizon's travel at ``speed_max`` is shorter than the vehicle (front axle to
    trailer axle): a reversing trailer that swings off its course then turns back beyond what the
    horizon sees. None when it is long enough."""
    travel = settings.steps * settings.dt * settings.speed_max
    length = vehicle.tractor_wheelbase + vehicle.chain_length
    if travel >= length - 1e-9:
        return None
    return (f"planner: the horizon ({settings.steps} steps of {settings.dt:g} s) covers {travel:.2f} m of travel "
            f"at planner.speed_max {settings.speed_max:g} m/s, less than the vehicle's length {length:.2f} m "
            f"(vehicle.tractor_wheelbase + hitch_offset + trailer_length"
            f"{' + the extra trailers' if vehicle.n_trailers > 1 else ''}); set planner.horizon_distance "
            f"to a few vehicle lengths")


BOUND_COARSEN = 4
"""The curvature changes' bounds are solved on a grid this many times ``dt``: on the shipped S-curve
the same bound as on ``dt`` to the millimetre, in 2 s instead of 24-35 s."""


def curvature_changes(vehicle: VehicleParams, settings: NmpcSettings, path: ReferencePath,
                      direction: int, hitch: np.ndarray | None = None) -> list[tuple[float, float, float]]:
    """The stretches ``(s_from, s_to, ratio)`` [m] of ``path`` where its steady hitch, over a trailer
    length, changes faster per metre than the hitch turns with the wheels at ``steering_max``
    (``ratio`` the most it asks, as a multiple of that), overlapping stretches merged. The last
    trailer length is left out: the mission ends there, and a path's end bends its curvature.
    ``hitch``: the path's steady hitch per point, when the caller has it ((K, N) with N trailers).

    With N trailers (``hitch`` (K, N)) each hitch is asked the same: the first against the wheels at
    ``steering_max``, each one behind against the hitch ahead of it at its limit, the wheels straight
    (what turns it), the ``ratio`` the largest over the chain; :func:`change_bounds` solves each stretch's bound for
    the whole chain."""
    if hitch is None:
        hitch = transient.steady_hitches(path, vehicle, direction)
    window = vehicle.trailer_length
    last = path.index_at(max(0.0, path.length - window))
    ahead = np.array([path.index_at(min(s + window, path.length)) for s in path.s[:last]], dtype=int)
    i = np.arange(last)
    keep = ahead > i
    i, ahead = i[keep], ahead[keep]
    if not len(i):
        return []
    ds = path.s[ahead] - path.s[i]
    demand = (hitch[ahead] - hitch[i]) / (ds[:, None] if hitch.ndim == 2 else ds)
    middle = 0.5 * (hitch[i] + hitch[ahead])
    up = hitch_rate_per_metre(middle, settings.steering_max, vehicle, direction)
    down = hitch_rate_per_metre(middle, -settings.steering_max, vehicle, direction)
    if hitch.ndim == 2:         # hitch j >= 1: turned by hitch j - 1 at its limit, either way
        limits = hitch_limits(settings, vehicle)
        up, down = up.copy(), down.copy()
        for j in range(1, vehicle.n_trailers):
            for sign, out in ((1.0, up), (-1.0, down)):
                state = middle.copy()
                state[:, j - 1] = sign * limits[j - 1]
                out[:, j] = hitch_rate_per_metre(state, 0.0, vehicle, direction)[:, j]
    can = np.where(demand > 0, np.maximum(up, down), -np.minimum(up, down))
    ratio = np.abs(demand) / np.maximum(can, 1e-9)
    if ratio.ndim == 2:
        ratio = ratio.max(axis=1)
    stretches: list[tuple[float, float, float]] = []
    for k in np.flatnonzero(ratio > 1.0):
        a, b, r = float(path.s[i[k]]), float(path.s[ahead[k]]), float(ratio[k])
        if stretches and a <= stretches[-1][1]:
            stretches[-1] = (stretches[-1][0], max(b, stretches[-1][1]), max(r, stretches[-1][2]))
        else:
            stretches.append((a, b, r))
    return stretches


def change_bounds(vehicle: VehicleParams, settings: NmpcSettings, path: ReferencePath,
                  direction: int) -> list[tuple[float, float, float, float | transient.TransientError]]:
    """``(s_from, s_to, ratio, bound)`` for each stretch of :func:`curvature_changes`: the transients
    bound there [m] (:func:`nmpc_planner.transient.plan`, the least max path error within the
    steering, steering-rate and hitch limits, on a grid :data:`BOUND_COARSEN` times ``dt``) from the
    path's steady state two vehicle lengths before the stretch, over it and as far again after it;
    the :class:`~nmpc_planner.transient.TransientError` where it could not be solved."""
    s = settings
    limits = transient.Limits(BOUND_COARSEN * s.dt, s.speed_max, s.steering_max, s.steer_rate_max,
                              hitch_bounds(s, vehicle))
    lead = 2.0 * (vehicle.tractor_wheelbase + vehicle.trailer_length + abs(vehicle.hitch_offset)
                  + sum(t.length + abs(t.hitch_offset) for t in vehicle.trailers[1:]))
    hitch = transient.steady_hitches(path, vehicle, direction)
    out = []
    for a, b, ratio in curvature_changes(vehicle, settings, path, direction, hitch):
        i0 = path.index_at(max(0.0, a - lead))
        start = np.array([*path.points[i0], path.heading[i0] + (0.0 if direction > 0 else math.pi),
                          *np.atleast_1d(hitch[i0])])
        steps = int((min(path.length, b + lead) - path.s[i0]) / (s.speed_max * limits.dt))
        if steps < 5:
            continue
        try:
            bound = transient.plan(path, vehicle, limits, start, direction, steps, settle=False, start_index=i0).error
        except transient.TransientError as exc:
            bound = exc
        out.append((a, b, ratio, bound))
    return out


def path_change_limits(vehicle: VehicleParams, settings: NmpcSettings, path: ReferencePath,
                       direction: int) -> list[str]:
    """What a path's curvature changes ask beyond ``path_error_max`` (:func:`change_bounds`). Raises
    :class:`InfeasibleMission` naming the arc length, the bound and the allowed error when a bound
    exceeds ``path_error_max`` by more than ``path_limit_margin``; returns the warnings of those within
    it and of a bound that could not be solved. A path that carries its own hitch and steering (a
    planned, feasible trajectory) and ``path_error_max`` 0 are not checked."""
    s = settings
    if s.path_error_max <= 0 or (path.hitch is not None and path.steer is not None):
        return []
    warnings = []
    for a, b, ratio, bound in change_bounds(vehicle, settings, path, direction):
        where = (f"path: the curvature change at {a:.2f}-{b:.2f} m of {path.length:.2f} m asks the hitch to turn "
                 f"{ratio:.2f} times as fast as planner.steering_max turns it")
        if isinstance(bound, transient.TransientError):
            warnings.append(f"{where}; its transients bound could not be solved ({bound}): not checked")
            continue
        if bound <= s.path_error_max:
            continue
        text = (f"{where}: the transients bound there is {bound:.3f} m of path error, planner.path_error_max "
                f"allows {s.path_error_max:.3f} m")
        if bound > s.path_error_max * (1.0 + s.path_limit_margin):
            raise InfeasibleMission(text)
        warnings.append(f"{text}: within planner.path_limit_margin ({s.path_limit_margin:g})")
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
        k = _overlapping(vehicle, straight(goal.state, vehicle), obstacles)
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
                or _overlapping(vehicle, straight(goal.state, vehicle), ob[None, :]) is not None):
            raise InfeasibleMission(f"goal: moving {_obstacle(k, ob)} comes to rest on the goal "
                                    f"({goal.x:.2f}, {goal.y:.2f}) at t = {mover.times[-1]:g} s")
