"""Coarse global route for point-to-point missions among circular obstacles.

A short-horizon NMPC pulled straight at a far goal stops in front of an obstacle that
blocks the line (a local minimum: the gradient of the distance cost points into the
obstacle). The route gives the tracker a way around it:

1. Lead-in point ``lead`` metres from the start along the direction of travel, and an
   approach point ``lead`` metres before the goal, so that the vehicle leaves and
   arrives with the right heading.
2. Shortest path through a visibility graph whose nodes are the vertices of each
   obstacle's circle inflated by ``clearance`` (a regular polygon that circumscribes
   the inflated circle, so its edges never cut into it).
3. Chaikin corner cutting to round the polyline's corners (the endpoints stay).

The NMPC still carries every obstacle as a constraint: the route is a reference, not
a promise.
"""

from __future__ import annotations

import heapq
import math

import numpy as np


def _segment_clear(a: np.ndarray, b: np.ndarray, obstacles: np.ndarray, inflate: np.ndarray) -> bool:
    ab = b - a
    denom = float(ab @ ab)
    for (cx, cy, _), r in zip(obstacles, inflate):
        c = np.array([cx, cy])
        t = 0.0 if denom == 0 else float(np.clip((c - a) @ ab / denom, 0.0, 1.0))
        if np.hypot(*(a + t * ab - c)) < r - 1e-9:
            return False
    return True


class NoRouteError(RuntimeError):
    """No way from the start to the goal around the obstacles inside the position box."""


def visibility_route(start: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, clearance: float,
                     sides: int = 16, bounds: tuple[tuple[float, float], tuple[float, float]] | None = None,
                     min_clearance: float | None = None) -> np.ndarray:
    """Shortest polyline (K, 2) from ``start`` to ``goal`` that keeps ``clearance`` [m] from
    every obstacle edge. When there is none, a route with ``min_clearance`` (the narrowest passage
    the vehicle fits through) is tried; when there is none either, :class:`NoRouteError` is raised
    (``min_clearance`` None: the straight line is returned instead)."""
    route = _visibility_route(start, goal, obstacles, clearance, sides, bounds)
    if route is not None:
        return route
    if min_clearance is None:
        return np.array([start, goal], dtype=float)
    route = _visibility_route(start, goal, obstacles, min(min_clearance, clearance), sides, bounds)
    if route is None:
        raise NoRouteError(f"no route from ({start[0]:.2f}, {start[1]:.2f}) to ({goal[0]:.2f}, {goal[1]:.2f}) "
                           f"around {len(obstacles)} obstacles inside the position box (needs a passage "
                           f"{2 * min_clearance:.2f} m wider than the gap between obstacles)")
    return route


def _visibility_route(start, goal, obstacles, clearance, sides, bounds) -> np.ndarray | None:
    obstacles = np.asarray(obstacles, float).reshape(-1, 3)
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    inflate = obstacles[:, 2] + clearance
    # a start or goal inside an inflated obstacle (e.g. a start inside the safety margin) would
    # leave no visible edge: shrink that obstacle's inflation to just short of the point
    for p in (start, goal):
        d = np.hypot(obstacles[:, 0] - p[0], obstacles[:, 1] - p[1])
        inflate = np.where(d < inflate, np.maximum(0.999 * d, 0.0), inflate)
    nodes = [start, goal]
    poly_r = inflate / math.cos(math.pi / sides) * 1.001  # circumscribed polygon radius
    for (cx, cy, _), r in zip(obstacles, poly_r):
        for k in range(sides):
            a = 2 * math.pi * k / sides
            p = np.array([cx + r * math.cos(a), cy + r * math.sin(a)])
            if bounds is not None and not (bounds[0][0] <= p[0] <= bounds[0][1] and bounds[1][0] <= p[1] <= bounds[1][1]):
                continue
            if all(np.hypot(p[0] - o[0], p[1] - o[1]) >= ri - 1e-6 for o, ri in zip(obstacles, inflate)):
                nodes.append(p)
    pts = np.array(nodes)
    n = len(pts)
    dist = np.full(n, math.inf)
    prev = np.full(n, -1)
    dist[0] = 0.0
    heap = [(0.0, 0)]
    done = np.zeros(n, bool)
    while heap:
        d, i = heapq.heappop(heap)
        if done[i]:
            continue
        done[i] = True
        if i == 1:
            break
        for j in range(n):
            if done[j] or j == i:
                continue
            nd = d + float(np.hypot(*(pts[j] - pts[i])))
            if nd < dist[j] and _segment_clear(pts[i], pts[j], obstacles, inflate):
                dist[j], prev[j] = nd, i
                heapq.heappush(heap, (nd, j))
    if not math.isfinite(dist[1]):
        return None
    route = [1]
    while route[-1] != 0:
        route.append(int(prev[route[-1]]))
    return pts[route[::-1]]


def chaikin(points: np.ndarray, iterations: int = 4) -> np.ndarray:
    """Chaikin corner cutting; keeps the first and last point."""
    p = np.asarray(points, float)
    for _ in range(iterations):
        if len(p) < 3:
            return p
        q = 0.75 * p[:-1] + 0.25 * p[1:]
        r = 0.25 * p[:-1] + 0.75 * p[1:]
        mid = np.empty((2 * (len(p) - 1), 2))
        mid[0::2], mid[1::2] = q, r
        p = np.vstack([p[0], mid[1:-1], p[-1]])
    return p


def approach_arc(goal_xy: np.ndarray, goal_heading: float, incoming_heading: float, radius: float,
                 bounds=None, step: float = 0.1) -> np.ndarray:
    """Circular arc of ``radius`` [m] that ends at the goal on ``goal_heading`` (direction of
    travel) and starts on ``incoming_heading``. The turn side with the shorter arc that
    stays inside ``bounds`` is used. Returns (K, 2) points, the goal last."""
    best = None
    for side in (-1.0, 1.0):  # -1 clockwise (right turn), +1 counter-clockwise
        turn = (side * (goal_heading - incoming_heading)) % (2 * math.pi)
        if turn < 1e-3:
            return np.asarray(goal_xy, float).reshape(1, 2)
        normal = np.array([-math.sin(goal_heading), math.cos(goal_heading)])
        center = np.asarray(goal_xy, float) + side * radius * normal
        # angle of the goal seen from the centre, then walk back along the arc
        a_goal = math.atan2(goal_xy[1] - center[1], goal_xy[0] - center[0])
        n = max(2, int(turn * radius / step))
        angles = a_goal - side * turn * np.linspace(1.0, 0.0, n)
        pts = center + radius * np.column_stack([np.cos(angles), np.sin(angles)])
        inside = bounds is None or bool(np.all((pts[:, 0] >= bounds[0][0]) & (pts[:, 0] <= bounds[0][1])
                                               & (pts[:, 1] >= bounds[1][0]) & (pts[:, 1] <= bounds[1][1])))
        key = (not inside, turn)
        if best is None or key < best[0]:
            best = (key, pts)
    return best[1]


def mission_route(start_state: np.ndarray, goal_state: np.ndarray, direction: int, obstacles: np.ndarray,
                  clearance: float, turn_radius: float,
                  bounds: tuple[tuple[float, float], tuple[float, float]] | None = None,
                  min_clearance: float | None = None, lead_in: float = 0.0) -> np.ndarray:
    """Route (K, 2) of the trailer axle for a point-to-point mission.

    ``direction`` +1: the trailer travels along its heading; -1: against it (reversing).
    The route leaves the start on an arc of ``turn_radius`` that turns from the start
    heading towards the goal, runs through the visibility graph, and arrives on an arc
    that ends on the goal heading, so its curvature stays within what the trailer can do;
    ``lead_in`` > 0 [m]: that arc ends this far before the goal and a straight leads on to it (room for
    a long chain to straighten before it stops). Raises :class:`NoRouteError` when even ``min_clearance`` leaves no way (see
    :func:`visibility_route`).
    """
    def travel(yaw: float) -> float:
        return yaw if direction > 0 else yaw + math.pi

    s0, g0 = np.asarray(start_state[:2], float), np.asarray(goal_state[:2], float)
    towards_goal = math.atan2(g0[1] - s0[1], g0[0] - s0[0])
    # a departure arc is an approach arc driven backwards
    departure = approach_arc(s0, travel(start_state[2]) + math.pi, towards_goal + math.pi, turn_radius, bounds)[::-1]
    dep_end = departure[-1]
    incoming = math.atan2(g0[1] - dep_end[1], g0[0] - dep_end[0])
    heading = travel(goal_state[2])
    if lead_in > 0.0:
        axis = np.array([math.cos(heading), math.sin(heading)])
        before = g0 - lead_in * axis
        arc = approach_arc(before, heading, math.atan2(before[1] - dep_end[1], before[0] - dep_end[0]), turn_radius,
                           bounds)
        straight = before + np.linspace(0.0, lead_in, max(2, int(lead_in / 0.1) + 1))[1:, None] * axis
        arrival = np.vstack([arc, straight])
    else:
        arrival = approach_arc(g0, heading, incoming, turn_radius, bounds)
    middle = visibility_route(dep_end, arrival[0], obstacles, clearance, bounds=bounds, min_clearance=min_clearance)
    middle = chaikin(middle, 4)
    return np.vstack([departure[:-1], middle[:-1], arrival])
