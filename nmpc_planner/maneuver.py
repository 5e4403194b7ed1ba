"""Point-to-point manoeuvres: a kinematically feasible trajectory to the goal pose, in one or more
segments, planned before the vehicle moves.

A goal pose (trailer axle position and heading) is reached by tracking a whole-mission trajectory
(:class:`nmpc_planner.trajopt.RouteRefiner`) that ends on it with the hitch within its bound. What
makes that optimisation converge is its initial guess; a segment tries, in order:

1. the coarse visibility-graph route around the obstacles (:func:`coarse_route`, with departure and
   arrival arcs), when there are obstacles (when the obstacles leave no passage at all, whatever the
   position box, the mission is refused at once);
2. the Dubins paths (:mod:`nmpc_planner.dubins`) of the trailer axle in its direction of travel,
   with arcs of :data:`RADIUS_FACTORS` times the trailer's tightest steady turn, those inside the
   position box and clear of the obstacles first, shortest first; they exist for any heading change
   and any distance, which the route does not cover (a goal beside the start, a half turn);
3. without obstacles, the coarse route last.

The first trajectory that keeps its margin is taken. ``direction: auto`` (``Mission.cusps``) tries
the direction :func:`nmpc_planner.mission.resolve_direction` picks, then the other one, then two
segments with a change of direction (a cusp): the vehicle drives to a pose off the goal
(:data:`CUSP_DISTANCES`, :data:`CUSP_TURNS`), stops there, and drives in the other direction into the
goal (a bay beside the start is reached by pulling forward past it and reversing in). All of that is
done twice: first with the Dubins guesses that stay near the position box (:data:`NEAR_BOX`), then
with the others. When nothing converges (:data:`MAX_SOLVES`) the mission is refused with
:class:`nmpc_planner.route.NoRouteError` and the reason, before the vehicle moves.

Pure Python: no rclpy.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from nmpc_planner.dubins import dubins_paths
from nmpc_planner.feasibility import straight, vehicle_clearance
from nmpc_planner.model import chain_curvature
from nmpc_planner.ocp import circle_list, hitch_limits, obstacle_clearances
from nmpc_planner.path import polyline_lengths
from nmpc_planner.mission import direction_name
from nmpc_planner.route import NoRouteError, mission_route
from nmpc_planner.trajopt import ROUTE_MARGIN, MissionTrajectory, RouteRefiner, route_hitch_bounds
from tt_common.vehicle import VehicleParams

RADIUS_FACTORS = (1.3, 2.0)
"""Dubins guesses use arcs of these multiples of the trailer axle's tightest steady turn radius (at the
hitch bound the route optimisation keeps): the optimiser shortens a generous arc more readily than it
finds room for a tight one, whose curvature jumps the trailer cannot follow."""
NEAR_BOX = 2.0
"""The first pass of a manoeuvre's planning tries only the Dubins guesses that leave the position box by
at most this [m]; the second the others. In a tight yard most guesses leave the box and fail slowly:
the first pass finds most manoeuvres without them."""
GUESSES_PER_SEGMENT = 6
"""Most guesses tried for one segment."""
SLACK_CLEAN = 0.01
"""A trajectory that needs at most this much of its obstacle margin [m] is taken at once."""
SLACK_ACCEPTED = ROUTE_MARGIN
"""A trajectory is taken when it needs at most this much of its obstacle margin [m]: the route keeps
:data:`nmpc_planner.trajopt.ROUTE_MARGIN` beyond the safety margin, so the body still clears every
obstacle by the safety margin that the NMPC holds."""
CUSP_DISTANCES = (1.0, 1.5, 2.5)
"""A cusp lies this many vehicle lengths (trailer axle to the tractor's front) off the goal."""
CUSP_TURNS = (0.0, 0.5, -0.5)
"""... on the goal's heading line (0), or on a chord of an arc that turns this much [rad] into the goal."""
CUSP_ATTEMPTS = 6
"""Most cusp poses tried by one ``auto`` mission after both single directions failed."""
MAX_SOLVES = 40
"""Most trajectory optimisations of one manoeuvre (a bound on its planning time): a goal that none of
them reaches is refused."""


@dataclasses.dataclass
class Segment:
    """One part of a manoeuvre driven in one direction."""

    direction: int
    """+1 forward, -1 reversing."""
    goal: np.ndarray
    """Pose ``(x, y, yaw)`` of the trailer axle where the segment ends [m, m, rad]."""
    trajectory: MissionTrajectory
    guess: str
    """The initial guess the trajectory converged from (``route``, ``dubins LSL x1.3``, ``straight``)."""


@dataclasses.dataclass
class Maneuver:
    """The segments from the start to the goal, and what planning them took."""

    segments: list[Segment]
    solves: int
    """Trajectory optimisations run (converged or not)."""
    time_s: float
    """Wall time of the planning [s]."""

    @property
    def cusps(self) -> int:
        return len(self.segments) - 1

    @property
    def travel(self) -> float:
        """Tractor travel over all segments [m]."""
        return float(sum(seg.trajectory.travel for seg in self.segments))


def turn_radius(settings, vehicle: VehicleParams) -> float:
    """The last trailer axle's tightest steady turn [m] at the hitch bounds the route optimisation keeps
    (every hitch within its own, :func:`nmpc_planner.trajopt.route_hitch_bounds`)."""
    return 1.0 / chain_curvature(route_hitch_bounds(settings, vehicle), vehicle)


def coarse_route(settings, vehicle: VehicleParams, start: np.ndarray, goal: np.ndarray, direction: int,
                 obstacles: np.ndarray, bounded: bool = True) -> np.ndarray:
    """The coarse visibility-graph route (K, 2) of the trailer axle from ``start`` to ``goal`` around
    ``obstacles`` (:func:`nmpc_planner.route.mission_route`), its nodes inside the position box
    (``bounded``) or anywhere."""
    s = settings
    # tightest steady turn of the trailer at the hitch limit (every hitch at its own), with 3 % to spare
    kappa = chain_curvature(hitch_limits(s, vehicle), vehicle)
    # the narrowest passage the trailer axle may take: half the body width plus the safety margin
    return mission_route(start, goal, direction, obstacles, s.route_clearance, 1.03 / kappa,
                         bounds=(s.x_range, s.y_range) if bounded else None,
                         min_clearance=0.5 * vehicle.width + s.safety_margin, lead_in=s.route_lead_in)


def travel_heading(yaw: float, direction: int) -> float:
    """The heading in which the trailer axle moves: its yaw forward, the opposite reversing."""
    return yaw if direction > 0 else yaw + math.pi


def _inside(points: np.ndarray, settings, margin: float = 0.0) -> bool:
    (x0, x1), (y0, y1) = settings.x_range, settings.y_range
    return bool(np.all((points[:, 0] >= x0 + margin) & (points[:, 0] <= x1 - margin)
                       & (points[:, 1] >= y0 + margin) & (points[:, 1] <= y1 - margin)))


def _clear(points: np.ndarray, obstacles: np.ndarray, clearance: float) -> bool:
    if not len(obstacles):
        return True
    d = np.hypot(points[:, None, 0] - obstacles[None, :, 0], points[:, None, 1] - obstacles[None, :, 1])
    return bool(np.all(d >= obstacles[None, :, 2] + clearance))


def dubins_guesses(settings, vehicle: VehicleParams, start: np.ndarray, goal: np.ndarray, direction: int,
                   obstacles: np.ndarray, near_box: bool | None = None) -> list[tuple[str, np.ndarray]]:
    """``(name, polyline (K, 2))`` of the Dubins guesses, best first: inside the box and clear of the
    obstacles (by half the body width) before the others, then shortest. ``near_box`` True: only those
    within :data:`NEAR_BOX` of the box; False: only the others; None: all."""
    r_min = turn_radius(settings, vehicle)
    h0, h1 = travel_heading(float(start[2]), direction), travel_heading(float(goal[2]), direction)
    ranked = []
    for factor in RADIUS_FACTORS:
        for path in dubins_paths(np.array([start[0], start[1], h0]), np.array([goal[0], goal[1], h1]),
                                 factor * r_min):
            pts = path.sample(0.1)[:, :2]
            if near_box is not None and near_box != _inside(pts, settings, -NEAR_BOX):
                continue
            fits = _inside(pts, settings) and _clear(pts, obstacles, 0.5 * vehicle.width)
            ranked.append(((not fits, path.length), f"dubins {path.word} x{factor:g}", pts))
    ranked.sort(key=lambda item: item[0])
    return [(name, pts) for _, name, pts in ranked]


def segment_guesses(settings, vehicle: VehicleParams, start: np.ndarray, goal: np.ndarray, direction: int,
                    obstacles: np.ndarray, route_first: bool = False, near_box: bool | None = None
                    ) -> list[tuple[str, np.ndarray]]:
    """The initial guesses of one segment, in the order they are tried (see the module docstring):
    at most :data:`GUESSES_PER_SEGMENT`, the coarse route among them (unless ``near_box`` is False:
    the second pass). ``route_first``: the route first even without obstacles (the short last leg
    after a cusp). ``near_box``: see :func:`dubins_guesses`."""
    route = []
    if near_box is not False:
        try:
            route = [("route", coarse_route(settings, vehicle, start, goal, direction, obstacles))]
        except NoRouteError:
            # no passage between the obstacles whatever the box: fenced in, refused at once; else the
            # graph's nodes inside the box missed a way along its edge, which a Dubins guess may find
            coarse_route(settings, vehicle, start, goal, direction, obstacles, bounded=False)
    guesses = dubins_guesses(settings, vehicle, start, goal, direction, obstacles, near_box)
    guesses = guesses[:GUESSES_PER_SEGMENT - len(route)]
    return route + guesses if len(obstacles) or route_first else guesses + route


def start_deficit(settings, vehicle: VehicleParams, start: np.ndarray, obstacles: np.ndarray) -> float:
    """How far [m] the vehicle at ``start`` already sits inside the route's obstacle margin (0 when
    clear): a trajectory from there needs that much slack whatever it does."""
    if not len(obstacles):
        return 0.0
    circles = circle_list(vehicle, settings.tractor_circles, settings.trailer_circles)
    rows = obstacle_clearances(np.asarray(start, float), vehicle, circles, np.asarray(obstacles, float)[:, :3].T,
                               settings.safety_margin + ROUTE_MARGIN)
    return max(0.0, -float(np.min(np.array(rows, float))))


def plan_segment(refiner: RouteRefiner, start: np.ndarray, goal: np.ndarray, direction: int,
                 obstacles: np.ndarray, route_first: bool = False, near_box: bool | None = None
                 ) -> tuple[Segment | None, int]:
    """``(segment, solves)``: the first guess's trajectory from ``start`` (4,) to ``goal`` (x, y, yaw)
    that converges with its margin held (:data:`SLACK_CLEAN`); when none does, the one that needs the
    least of it, up to :data:`SLACK_ACCEPTED` (or what the start itself needs, :func:`start_deficit`);
    ``(None, solves)`` when none converges within that."""
    settings, vehicle = refiner.settings, refiner.vehicle
    goal = np.asarray(goal, float)[:3]
    solves = 0
    best: Segment | None = None
    # leaving a margin it starts inside, a trajectory needs a little more than the start's deficit
    accepted = max(SLACK_ACCEPTED, start_deficit(settings, vehicle, start, obstacles) + 0.05)
    for name, points in segment_guesses(settings, vehicle, start, goal, direction, obstacles, route_first,
                                        near_box):
        solves += 1
        trajectory = refiner.refine(start, goal, direction, points, obstacles, fallback=False)
        if trajectory is None or trajectory.max_slack > accepted:
            continue
        if trajectory.max_slack <= SLACK_CLEAN:
            return Segment(direction, goal, trajectory, name), solves
        if best is None or trajectory.max_slack < best.trajectory.max_slack:
            best = Segment(direction, goal, trajectory, name)
    return best, solves


def cusp_poses(settings, vehicle: VehicleParams, goal: np.ndarray, final_direction: int,
               obstacles: np.ndarray) -> list[np.ndarray]:
    """Poses ``(x, y, yaw)`` from which the last segment drives into the goal in ``final_direction``:
    on the goal's heading line, or turned by :data:`CUSP_TURNS` (on the chord of that arc), inside the
    box and the vehicle there clear of the obstacles by the safety margin; nearest first."""
    length = vehicle.chain_length + vehicle.tractor_wheelbase + vehicle.tractor_front_overhang
    out = []
    for k in CUSP_DISTANCES:
        for turn in CUSP_TURNS:
            chord = goal[2] + 0.5 * turn
            pose = np.array([goal[0] - final_direction * k * length * math.cos(chord),
                             goal[1] - final_direction * k * length * math.sin(chord), goal[2] + turn])
            if _inside(pose[None, :2], settings, 1.0) and vehicle_clearance(
                    vehicle, straight(pose, vehicle), obstacles) >= settings.safety_margin:
                out.append(pose)
    return out


def _ranked_cusps(refiner: RouteRefiner, start: np.ndarray, goal: np.ndarray,
                  obstacles: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """``(final direction, cusp pose)`` of every cusp (reversing into the goal and driving into it),
    cheapest first: by the shortest Dubins path to the cusp that stays inside the box plus the last
    leg's length (a cusp with no such path last)."""
    settings, vehicle = refiner.settings, refiner.vehicle
    ranked = []
    for final in (-1, 1):
        for pose in cusp_poses(settings, vehicle, goal, final, obstacles):
            guesses = dubins_guesses(settings, vehicle, start, pose, -final, obstacles)
            fits = [float(polyline_lengths(pts)[-1]) for _, pts in guesses
                    if _inside(pts, settings) and _clear(pts, obstacles, 0.5 * vehicle.width)]
            cost = min(fits, default=math.inf) + float(np.hypot(*(pose[:2] - goal[:2])))
            ranked.append((cost, final, pose))
    ranked.sort(key=lambda item: item[0])
    return [(final, pose) for _, final, pose in ranked]


def plan_maneuver(refiner: RouteRefiner, start: np.ndarray, goal: np.ndarray, direction: int, cusps: bool,
                  obstacles: np.ndarray) -> Maneuver:
    """The manoeuvre from ``start`` (x, y, yaw, hitch) to ``goal`` (x, y, yaw): one segment in
    ``direction`` (+1, -1); with ``cusps`` (``direction: auto``) the other direction next and then two
    segments with a cusp. Raises :class:`NoRouteError` naming what was tried when nothing converges."""
    t0 = time.perf_counter()
    start, goal = np.asarray(start, float), np.asarray(goal, float)[:3]
    obstacles = np.asarray(obstacles, float).reshape(-1, 3)
    solves = 0
    directions = (direction, -direction) if cusps else (direction,)
    ranked = _ranked_cusps(refiner, start, goal, obstacles)[:CUSP_ATTEMPTS] if cusps else []
    for near_box in (True, False):      # the guesses near the box first, then the others
        for d in directions:
            segment, n = plan_segment(refiner, start, goal, d, obstacles, near_box=near_box)
            solves += n
            if segment is not None:
                return Maneuver([segment], solves, time.perf_counter() - t0)
        for final, pose in ranked:
            if solves >= MAX_SOLVES:
                break
            first, n = plan_segment(refiner, start, pose, -final, obstacles, near_box=near_box)
            solves += n
            if first is None:
                continue
            last, n = plan_segment(refiner, first.trajectory.states[-1], goal, final, obstacles, route_first=True)
            solves += n
            if last is not None:
                return Maneuver([first, last], solves, time.perf_counter() - t0)
    names = " or ".join(direction_name(d) for d in directions)
    raise NoRouteError(
        f"no feasible trajectory to the goal ({goal[0]:.2f}, {goal[1]:.2f}, yaw {goal[2]:.2f}) {names}"
        + (f" or with a change of direction ({len(ranked)} cusp poses)" if cusps else "")
        + f" inside the position box x {tuple(refiner.settings.x_range)}, y {tuple(refiner.settings.y_range)}"
        f" with the hitch within {refiner.settings.hitch_max:.2f} rad: {solves} optimisations from "
        f"curvature-bounded guesses did not converge (too close for the heading asked, or no room to turn)")
