"""Point-to-point manoeuvres: a kinematically feasible trajectory to the goal pose, in one or more
segments, planned before the vehicle moves.

A ``direction: auto`` mission starts with the manoeuvre search (:func:`nmpc_planner.lattice.search`);
a ``forward`` or ``backward`` one first tries the local guesses of one segment (:func:`plan_segment`:
the coarse route and Dubins paths, refined) and searches when none converges. The search is a hybrid
A* over the vehicle's whole state, forward and in reverse (``direction: auto``: with any number of
changes of direction), that finds a route when one exists at its resolution, or refuses the goal with :class:`nmpc_planner.route.NoRouteError` and the reason. Its route is cut at its cusps into
segments, and each segment is refined by the whole-mission trajectory optimisation
(:class:`nmpc_planner.trajopt.RouteRefiner`), warm-started on the search's own states: from the
previous segment's end (the start for the first) to the segment's end pose, the goal pose for the
last. A segment whose optimisation does not converge within its margin is driven as the search found
it, with the search's clearances. The tracker drives the segments one after the other and stops at
each cusp; there the next segment is refined anew from where the vehicle stopped, on the segment it
had (:func:`plan_maneuver` with ``guess``).

:func:`coarse_route` (a visibility graph around the obstacles) remains the fallback of a re-plan on
the way when no trajectory is found (the vehicle keeps going).

Pure Python: no rclpy.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from nmpc_planner import lattice
from nmpc_planner.dubins import dubins_paths
from nmpc_planner.lattice import SearchResult, SearchSegment
from nmpc_planner.model import chain_curvature
from nmpc_planner.ocp import circle_list, hitch_limits, obstacle_clearances
from nmpc_planner.path import polyline_lengths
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
REFINED, AS_FOUND = "search, refined", "search"
""":attr:`Segment.guess` of a segment of the search's route: optimised, or as the search found it."""
SLACK_ACCEPTED = ROUTE_MARGIN
"""A trajectory is taken when it needs at most this much of its obstacle margin [m]: the route keeps
:data:`nmpc_planner.trajopt.ROUTE_MARGIN` beyond the safety margin, so the body still clears every
obstacle by the safety margin that the NMPC holds."""

@dataclasses.dataclass
class Segment:
    """One part of a manoeuvre driven in one direction."""

    direction: int
    """+1 forward, -1 reversing."""
    goal: np.ndarray
    """Pose ``(x, y, yaw)`` of the trailer axle where the segment ends [m, m, rad]."""
    trajectory: MissionTrajectory
    guess: str
    """Where the trajectory came from: the initial guess it converged from (``route``, ``dubins LSL x1.3``),
    or :data:`REFINED` (the search's route, optimised) or :data:`AS_FOUND` (as the search found it)."""


@dataclasses.dataclass
class Maneuver:
    """The segments from the start to the goal, and what planning them took."""

    segments: list[Segment]
    solves: int
    """Trajectory optimisations run (converged or not)."""
    time_s: float
    """Wall time of the planning [s]."""
    search: SearchResult | None = None
    """The search's result (None: a segment refined on one planned before)."""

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


def accepted_slack(settings, vehicle: VehicleParams, start: np.ndarray, obstacles: np.ndarray) -> float:
    """The most obstacle-margin slack [m] a trajectory from ``start`` may need to be taken:
    :data:`SLACK_ACCEPTED`, or a little more than the start itself needs (leaving a margin it starts
    inside, :func:`start_deficit`)."""
    return max(SLACK_ACCEPTED, start_deficit(settings, vehicle, start, obstacles) + 0.05)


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
    accepted = accepted_slack(settings, vehicle, start, obstacles)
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


def _search_trajectory(part: SearchSegment, start: np.ndarray) -> MissionTrajectory:
    """A search segment as a trajectory (no optimisation: its clearances are the search's), beginning at
    ``start``, where the segment before ended (a refined segment may end a cusp with another hitch
    than the search's; the vehicle stops there and the segment is refined again from where it is)."""
    states = part.states.copy()
    states[0] = start
    return MissionTrajectory(states, part.steer.copy(), part.travel, 0, 0.0)


def refine_segment(refiner: RouteRefiner, start: np.ndarray, goal: np.ndarray, direction: int,
                   states: np.ndarray, steer: np.ndarray, travel: float, obstacles: np.ndarray
                   ) -> MissionTrajectory | None:
    """The optimised trajectory from ``start`` to ``goal`` (x, y, yaw) warm-started on ``states``
    (K, 3 + N) with ``steer`` (K - 1,) and ``travel`` [m], or None when it does not converge within
    its margin (:func:`accepted_slack`)."""
    accepted = accepted_slack(refiner.settings, refiner.vehicle, start, obstacles)
    trajectory = refiner.refine(start, goal, direction, states[:, :2], obstacles, fallback=False,
                                guess=(states, steer, travel))
    if trajectory is None or trajectory.max_slack > accepted:
        return None
    return trajectory


def plan_maneuver(refiner: RouteRefiner, start: np.ndarray, goal: np.ndarray, direction: int, cusps: bool,
                  obstacles: np.ndarray, guess: Segment | None = None) -> Maneuver:
    """The manoeuvre from ``start`` (x, y, yaw, hitch...) to ``goal`` (x, y, yaw). In one ``direction``
    (+1, -1): the first local guess that converges (:func:`plan_segment`, two passes), else the search's
    route in that direction; with ``cusps`` (``direction: auto``): the search's route in both, with any
    number of changes of direction; each of its segments refined. ``guess``: a segment planned before (the next one at a cusp),
    refined from ``start`` on its trajectory, or driven as it is, without a new search. Raises
    :class:`NoRouteError` with the reason when the search finds no route."""
    t0 = time.perf_counter()
    start, goal = np.asarray(start, float), np.asarray(goal, float)[:3]
    obstacles = np.asarray(obstacles, float).reshape(-1, 3)
    settings, vehicle = refiner.settings, refiner.vehicle
    if guess is not None:
        old = guess.trajectory
        trajectory = refine_segment(refiner, start, goal, guess.direction, old.states, old.steer, old.travel,
                                    obstacles)
        name = f"{guess.guess}, refined again" if trajectory is not None else guess.guess
        return Maneuver([Segment(guess.direction, goal, trajectory or old, name)], 1, time.perf_counter() - t0)
    solves = 0
    if not cusps:       # one direction: the local guesses first (a fenced-in goal raises), then the search
        for near_box in (True, False):
            segment, n = plan_segment(refiner, start, goal, direction, obstacles, near_box=near_box)
            solves += n
            if segment is not None:
                return Maneuver([segment], solves, time.perf_counter() - t0)
    directions = (direction, -direction) if cusps else (direction,)
    try:
        found = lattice.search(vehicle, settings, start, goal, directions, obstacles)
    except NoRouteError as exc:
        exc.time_s = time.perf_counter() - t0      # how long the refusal took [s]
        raise
    segments: list[Segment] = []
    here = start
    for i, part in enumerate(found.segments):
        last = i == len(found.segments) - 1
        end = goal if last else part.states[-1, :3]
        trajectory = refine_segment(refiner, here, end, part.direction, part.states, part.steer, part.travel,
                                    obstacles)
        solves += 1
        if trajectory is None and segments and segments[-1].guess == REFINED:
            # the refined segment before may have ended at a hitch this one cannot reverse out of: both
            # as the search found them, and this one refined from the search's own state at the cusp
            prev = found.segments[i - 1]
            segments[-1] = Segment(prev.direction, prev.states[-1, :3], _search_trajectory(prev, segments[-1]
                                   .trajectory.states[0]), AS_FOUND)
            here = prev.states[-1]
            trajectory = refine_segment(refiner, here, end, part.direction, part.states, part.steer, part.travel,
                                        obstacles)
            solves += 1
        if trajectory is None:
            segments.append(Segment(part.direction, part.states[-1, :3] if not last else goal,
                                    _search_trajectory(part, here), AS_FOUND))
        else:
            segments.append(Segment(part.direction, end, trajectory, REFINED))
        here = segments[-1].trajectory.states[-1]
    return Maneuver(segments, solves, time.perf_counter() - t0, found)
