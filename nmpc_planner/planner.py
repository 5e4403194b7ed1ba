"""One receding-horizon step of the local planner (Algorithm 1), shared by every loop.

:class:`LocalPlanner` owns the solver, the path tracker (the mission's path, ``/global_path``
or the coarse route around obstacles), the fallback on failed solves and the
no-progress detector. The headless closed loop, the ROS planner node and a user's own simulation loop all
call :meth:`LocalPlanner.step` with a measured state and apply what it returns, so they
cannot drift apart. Pure Python: no rclpy.

Example::

    planner = LocalPlanner(VehicleParams.load(), NmpcSettings(solver="rti"),
                           Mission(Goal(20.0, 0.0, 0.0)), start=state)
    while True:
        out = planner.step(state)          # out.u = (speed [m/s], steering [rad])
        state = my_vehicle.apply(out.u)    # for settings.period seconds (dt, or control_period)
        if planner.after_move(state)[0]:   # goal reached
            break
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from nmpc_planner.model import wrap_angle
from nmpc_planner.backend import make_solver
from nmpc_planner.ocp import ControlBackend, NmpcSettings, SolveResult, hitch_bounds, hitch_limits, obstacle_clearances
from nmpc_planner.path import PathTracker, ReferencePath
from nmpc_planner.maneuver import Maneuver, Segment, coarse_route, plan_maneuver
from nmpc_planner.route import NoRouteError
from nmpc_planner import transient
from nmpc_planner.mission import Goal, Mission, direction_name
from nmpc_planner.trajopt import RouteRefiner
from tt_common.movers import COLUMNS, as_rows
from tt_common.vehicle import VehicleParams

MAX_CONSECUTIVE_FAILURES = 5
RECOVERY_ENTER = 0.05
"""Reversing with |hitch| above hitch_max + this [rad] starts a jackknife recovery."""
RECOVERY_EXIT = 0.8
"""The recovery ends once |hitch| is below this fraction of hitch_max."""
RECOVERY_PROGRESS = 0.02
"""A jackknife recovery that has not brought its worst hitch this fraction of its limit nearer straight
for ``planner.stall_time`` ends the mission stalled (pulled forward against a wall or an obstacle, it
would otherwise recover until ``max_time``: a lane turn did, its hitch at 0.76 rad for 500 s)."""
RECOVERY_EXIT_CHAIN = 0.25
"""With more than one trailer, the recovery ends once every |hitch| is below this fraction of its limit:
in reverse the rear hitches keep growing until the hitches ahead have changed sign, so a chain pulled
only back within its limits can fold again before any steering takes effect (no trajectory reverses
out of it within the limits), while a chain pulled nearly straight reverses under control."""
REAPPROACH_RADIUS = 1.0
"""A reversing mission that stalls within this of the goal, outside its tolerance, re-approaches [m]."""
REAPPROACH_DISTANCE = 1.5
"""A re-approach pulls forward this many trailer lengths before reversing in again."""
REAPPROACH_MAX_TIME = 30.0
"""... or for at most this long (something in the way) [s]."""
TRANSIENT_LOOKAHEAD = 0.3
"""A curvature change of a given path gets its planned transient once it is this fraction of the
transient's length (``transient_horizon`` at ``speed_max``) ahead."""
TRANSIENT_MIN_ERROR = 0.02
"""A curvature change whose bound is below this [m] is left to the preview reference (which takes
such a change within a few centimetres): in the PyBullet full stack, tracking plans of the yard loop's
corners (bounds of 3 mm) made the reversing loop's max path error 17.5 cm instead of 10.3 cm."""
PRECHECK_COARSEN = 4
"""A curvature change's plan is first bounded with stages this many times longer: a quarter of the
stages, 4-12x less IPOPT time. That bound was within 1.1 mm of the fine one on the yard loop's
corners, the figure eight's crossing and the S-curve's reversal (``scripts/transient_precheck.py``)."""
PRECHECK_MARGIN = 0.5
"""The change is left to the preview reference without the fine plan when the coarse bound is below
this fraction of :data:`TRANSIENT_MIN_ERROR` (the coarse bound may lie a little below the fine one)."""
SETTLE_FRACTION = 0.5
"""Inside the goal tolerance, a mission that is still closing in runs on until it is within this
fraction of the tolerance or stops getting closer. Stopping at the first tick inside left the
vehicle on the tolerance's edge, where a few millimetres of localization error decided success."""
SETTLE_PROGRESS = 0.002
"""Closing in = at least this much nearer the goal than at the last tick [m]."""
CUSP_TOLERANCE = (0.3, 0.15)
"""Position [m] and yaw [rad] tolerance of a cusp: the next segment is planned from where the vehicle stops."""
CUSP_SPEED = 0.05
"""The next segment starts once the commanded speed is below this [m/s]: the vehicle stops at a cusp."""
GOAL_SPEED = CUSP_SPEED
"""A goal is reached once the commanded speed is below this [m/s] too: the vehicle stops there (Nav2's
StoppedGoalChecker). Declared while still driving at 0.2-0.4 m/s, a goal left the simulated truck
0.1-0.2 m further on once its wheels had stopped it. Steering-only missions (the caller's speed) are
judged where they cross the goal's line instead."""
STALL_PROGRESS = 0.2
"""Getting this much (or half the way left, if less) nearer the end [m] than at the last stall is
progress: it clears the stall detector's strikes."""


STALL_REPLANS_MAX = 8
"""A mission that stalls again after this many stall re-plans ends ``stalled``: each re-plan that gets
closer (by :data:`STALL_PROGRESS`, or half the way left) clears the strikes, and so does each cusp of
the re-planned manoeuvre, so a vehicle that edges towards the goal by halves, or through new cusps,
would re-plan without end (seen in lane turns: 21-22 re-plans until max_time)."""

CROSSING_RADIUS = 2.0
"""A steering-only mission ends where its trailer axle crosses the goal's line within this of the goal [m]."""


@dataclasses.dataclass
class StepOutput:
    u: np.ndarray
    """Command (speed [m/s], steering [rad]), clipped to the limits and finite."""
    result: SolveResult
    mode: str
    """``track`` (fresh solve), ``fallback`` (shifted previous plan), ``stop`` (failures or goal)."""
    reached: bool
    pos_err: float
    yaw_err: float
    to_go: float
    replanned: bool
    requested_speed: float | None = None
    """Steering-only mode (``step(state, speed=...)``): the speed the planner needs instead of the
    caller's [m/s], during a jackknife recovery or a re-approach (mode ``needs_speed``); else None."""


class StallDetector:
    """True when the distance still to go has not shrunk by ``min_progress`` metres in ``window`` seconds."""

    def __init__(self, dt: float, window: float = 10.0, min_progress: float = 0.2):
        self.n = max(2, int(round(window / dt)))
        self.min_progress = min_progress
        self.history: list[float] = []

    def update(self, to_go: float) -> bool:
        self.history.append(to_go)
        if len(self.history) < self.n:
            return False
        stalled = self.history[-self.n] - min(self.history[-self.n:]) < self.min_progress
        if stalled:
            self.history.clear()
        return stalled


def route_blocked(points: np.ndarray, obstacles: np.ndarray, margin: float) -> bool:
    """True when any route point lies within ``margin`` of an obstacle's edge."""
    if len(obstacles) == 0 or len(points) == 0:
        return False
    d = np.hypot(points[:, None, 0] - obstacles[None, :, 0], points[:, None, 1] - obstacles[None, :, 1])
    return bool(np.any(d < obstacles[None, :, 2] + margin))


def _new_or_grown(obstacles: np.ndarray, known: np.ndarray, moved: float = 0.3) -> np.ndarray:
    """The obstacles not matching a known one within ``moved`` metres (centre and radius)."""
    if len(known) == 0:
        return obstacles
    d = np.hypot(obstacles[:, None, 0] - known[None, :, 0], obstacles[:, None, 1] - known[None, :, 1])
    j = np.argmin(d, axis=1)
    same = (d[np.arange(len(obstacles)), j] < moved) & (obstacles[:, 2] <= known[j, 2] + moved)
    return obstacles[~same]


def goal_reached(goal: Goal, state: np.ndarray, tracker: PathTracker | None) -> tuple[float, float, bool]:
    """``(position error, yaw error, reached)`` of the trailer axle against ``goal``; with a
    tracker, the path must also be run to its end."""
    pos_err = float(np.hypot(state[0] - goal.x, state[1] - goal.y))
    yaw_err = float(abs(wrap_angle(state[2] - goal.yaw)))
    ok = pos_err <= goal.tolerance and yaw_err <= goal.yaw_tolerance
    if tracker is not None:
        ok = ok and tracker.remaining() <= max(goal.tolerance, 0.5)
    return pos_err, yaw_err, ok


def relevant_obstacles(obstacles: np.ndarray, settings, vehicle) -> np.ndarray:
    """The obstacles that can touch the vehicle while its trailer axle stays inside the position box."""
    obstacles = np.asarray(obstacles, float).reshape(-1, 3)
    reach = vehicle.trailer_body_length + vehicle.tractor_length + settings.safety_margin
    (x0, x1), (y0, y1) = settings.x_range, settings.y_range
    keep = ((obstacles[:, 0] + obstacles[:, 2] > x0 - reach) & (obstacles[:, 0] - obstacles[:, 2] < x1 + reach)
            & (obstacles[:, 1] + obstacles[:, 2] > y0 - reach) & (obstacles[:, 1] - obstacles[:, 2] < y1 + reach))
    return obstacles[keep]


def relax_margins(state: np.ndarray, obstacles: np.ndarray, circles, vehicle, margin: float) -> np.ndarray:
    """Obstacles with the radius shrunk by how far the vehicle already sits inside its safety
    margin (at most the margin, plus 2 cm to spare).

    From a start inside the margin, a soft margin constraint is violated at every stage of the
    horizon whatever the vehicle does, and the NMPC sits still in that local minimum; relaxed,
    the margin holds at the current state, so the OCP asks only not to get any closer. The true
    radius is never reduced beyond the margin, and the relaxation shrinks as the vehicle gets out."""
    obstacles = np.asarray(obstacles, float)
    if not obstacles.size:
        return obstacles
    clearance = np.array(obstacle_clearances(state, vehicle, circles, obstacles[:, :3].T, margin), float)
    deficit = -np.min(clearance.reshape(len(circles), len(obstacles)), axis=0)
    relax = np.where(deficit > 0.0, np.minimum(deficit + 0.02, margin), 0.0)
    out = obstacles.copy()
    out[:, 2] -= relax
    return out


def yield_stops(tracker: PathTracker, moving: np.ndarray, vehicle: VehicleParams, margin: float,
                dt: float) -> np.ndarray | None:
    """How far along the path (arc length [m]) each stage's reference may go so that the vehicle's
    leading end stays ``margin`` + 0.5 m short of every moving obstacle that, at the stage's time and
    at its current velocity, covers the path (comes within its radius + half the vehicle's width +
    ``margin`` of it) ahead of the trailer axle. ``inf`` where nothing blocks; None without any.

    The NMPC's obstacle rows alone keep the body clear but let the optimiser weave round a cart
    that walks along the lane; with the stops the reference waits behind it, follows it at its
    pace, or lets a crossing one pass."""
    if tracker is None or tracker.index is None or not len(moving):
        return None
    path, i0, N = tracker.path, tracker.index, tracker.N
    forward = tracker.direction > 0
    lead = (vehicle.chain_length + vehicle.tractor_wheelbase + vehicle.tractor_front_overhang) if forward \
        else vehicle.trailers[-1].rear_overhang
    reach = tracker.speed * dt * N + lead + margin + 1.0
    s0 = float(path.s[i0])
    j1 = int(np.searchsorted(path.s, s0 + reach))
    ahead = slice(i0, min(j1 + 1, len(path.s)))
    pts, arc = path.points[ahead], path.s[ahead]
    if len(pts) == 0:
        return None
    beyond = s0 + reach - float(path.s[-1])
    if beyond > 0:      # the leading end goes past the path's end: the path goes on straight there
        h = float(path.heading[-1])
        d = np.arange(0.1, beyond + 0.1, 0.1)
        pts = np.vstack([pts, path.points[-1] + d[:, None] * np.array([math.cos(h), math.sin(h)])])
        arc = np.concatenate([arc, path.s[-1] + d])
    stops = np.full(N + 1, np.inf)
    times = np.arange(N + 1) * dt
    for x, y, r, vx, vy in moving:
        cx, cy = x + vx * times, y + vy * times                       # (N+1,)
        d = np.hypot(pts[None, :, 0] - cx[:, None], pts[None, :, 1] - cy[:, None])   # (N+1, P)
        covered = d < r + 0.5 * vehicle.width + margin
        first = np.where(covered.any(axis=1), arc[np.argmax(covered, axis=1)], np.inf)
        stops = np.minimum(stops, first - lead - margin - 0.5)
    return stops if np.isfinite(stops).any() else None


def needs_route(settings: NmpcSettings, path: ReferencePath | None, obstacles: np.ndarray) -> bool:
    """Point-to-point missions track a planned trajectory to the goal pose (``planner.global_route``)."""
    return path is None and settings.global_route


def with_transient(settings: NmpcSettings, vehicle: VehicleParams, direction: int, path: ReferencePath,
                   start: np.ndarray, steer0: float | None = None, index: int | None = None
                   ) -> tuple[ReferencePath, transient.Transient | transient.TransientError | None]:
    """``(path to track, plan)``: ``path`` preceded by a planned transient from ``start``
    (:mod:`nmpc_planner.transient`) when ``start`` is off the path's steady state. ``(path, None)``
    when it is on it, or when the path left is too short to plan on; ``(path, plan)`` when the plan
    does not settle on the path before the path ends, or when a curvature change's bound is below
    :data:`TRANSIENT_MIN_ERROR` (then possibly only the coarse bound of :data:`PRECHECK_COARSEN`
    times longer stages, when that is well below it); ``(path, TransientError)`` when the transient
    OCP fails. In these cases the path is tracked from the first stage.

    ``steer0`` None: a start at rest (the wheels turned first, at a standstill). A number: the
    steering of a vehicle driving on the path, planning for a curvature change ahead; the plan is
    made whatever the state's offset. ``index``: the path index near ``start`` to search from (a path
    that passes close to itself); default: the whole path. A plan that does not settle is tried
    once more over twice the stages, where the path is long enough."""
    start = np.asarray(start, float)
    offset = transient.steady_offset(path, vehicle, direction, start, index)
    if steer0 is None and all(o <= lim for o, lim in zip(offset, transient.OFF_STEADY)):
        return path, None
    s = settings
    limits = transient.Limits(s.dt, s.speed_max, s.steering_max, s.steer_rate_max, hitch_bounds(s, vehicle))
    nearest = path.nearest(start[:2], index)
    steps = transient.steps_for(path, limits, nearest, s.transient_horizon)
    if steps < 10:
        return path, None
    try:
        if steer0 is not None:
            coarse = dataclasses.replace(limits, dt=PRECHECK_COARSEN * limits.dt)
            check = transient.plan(path, vehicle, coarse, start, direction, steps // PRECHECK_COARSEN,
                                   steer0=steer0, settle=False, start_index=nearest)
            if check.error < PRECHECK_MARGIN * TRANSIENT_MIN_ERROR:
                return path, check
        plan = transient.plan(path, vehicle, limits, start, direction, steps, steer0=steer0, start_index=nearest)
        longest = transient.steps_for(path, limits, nearest, 2.0 * s.transient_horizon)
        if not plan.settled and longest > 1.3 * steps:
            plan = transient.plan(path, vehicle, limits, start, direction, longest, steer0=steer0,
                                  start_index=nearest)
    except transient.TransientError as exc:
        return path, exc
    if not plan.settled or (steer0 is not None and plan.error < TRANSIENT_MIN_ERROR):
        return path, plan
    return transient.join(path, vehicle, direction, plan, s.hitch_max), plan


def mission_tracker(settings: NmpcSettings, vehicle: VehicleParams, mission: Mission, start: np.ndarray,
                    path: ReferencePath | None,
                    obstacles: np.ndarray, refiner: RouteRefiner | None = None,
                    steer0: float | None = None, path_index: int | None = None, strict: bool = True,
                    guess: Segment | None = None) -> tuple[PathTracker | None, np.ndarray | None]:
    """``(tracker, route)`` of a mission: the given path, or a trajectory from ``start`` to the goal
    pose (its points returned as the route), or ``(None, None)`` for the paper's goal-only reference
    (``planner.global_route`` false). ``steer0``, ``path_index``: plan a transient from ``start``
    driving with this steering, near this path index (see :func:`with_transient`).

    A point-to-point trajectory is the first segment of :func:`nmpc_planner.maneuver.plan_maneuver`
    (``mission.cusps``: possibly more segments, found on ``tracker.maneuver``), optimised by
    ``refiner`` (``planner.route_optimize``); without a refiner, the coarse route as is. When no
    trajectory converges, :class:`NoRouteError` is raised (``strict``, a mission's first plan) or the
    coarse route is tracked (a re-plan on the way, which keeps the vehicle going). ``guess``: the
    segment planned before for this part (the next segment at a cusp), refined from ``start``."""
    s = settings
    route = None
    maneuver = None
    if path is None:
        if not needs_route(s, path, obstacles):
            return None, None
        if goal_reached(mission.goal, start, None)[2]:
            return None, None                   # there already: nothing to plan
        sign = mission.direction_sign()
        if refiner is not None and s.route_optimize:
            try:
                maneuver = plan_maneuver(refiner, start, mission.goal.state[:3], sign, mission.cusps, obstacles,
                                         guess=guess)
            except NoRouteError:
                if strict:
                    raise
        if maneuver is not None:
            first = maneuver.segments[0].trajectory
            path = ReferencePath.from_trajectory(first.states, first.steer)
            sign = maneuver.segments[0].direction
        else:
            points = coarse_route(s, vehicle, start, mission.goal.state, sign, obstacles)
            path = ReferencePath.from_waypoints(points, points=max(2000, int(20 * len(points))))
        route = path.points
    else:
        sign = mission.direction_sign()
    plan = None
    if route is None and s.transient_plan and s.mode == "preview":
        path, plan = with_transient(s, vehicle, sign, path, start, steer0, path_index)
    tracker = PathTracker(path, vehicle, sign, s.steps, s.dt, s.speed_max, s.mode,
                          s.lookahead_distance, s.hitch_max)
    tracker.transient = plan
    tracker.maneuver = maneuver
    return tracker, route


@dataclasses.dataclass
class RouteJob:
    """A route (re-)plan with its inputs frozen, so that it can run off the control thread:
    :meth:`run` is pure, and :meth:`LocalPlanner.install` puts the result in place."""

    settings: NmpcSettings
    vehicle: VehicleParams
    mission: Mission
    start: np.ndarray
    path: ReferencePath | None
    obstacles: np.ndarray
    refiner: RouteRefiner | None
    replan: bool
    """Counts as a re-plan (a route around new obstacles), not only a route dropped or a new goal."""
    reset: bool = False
    """Drop the solver's warm start when installed (a new goal)."""
    steer0: float | None = None
    """A transient planned from ``start`` while driving with this steering (a curvature change ahead)."""
    path_index: int | None = None
    """... from near this index of ``path``."""
    whole: bool = False
    """The whole manoeuvre to the mission's goal (its first plan, a new goal, a stall's re-plan): every
    segment is planned (``mission.cusps``) and a goal that no trajectory reaches raises
    :class:`NoRouteError`; else only the segment being driven is re-planned, falling back on the coarse
    route."""
    stall: bool = False
    """A stall's re-plan: when it raises :class:`NoRouteError` the mission has stalled."""
    guess: Segment | None = None
    """The segment planned before for this part of the manoeuvre (the next one at a cusp): refined from
    ``start`` on its trajectory, or driven as it is, without a new search."""

    def run(self) -> tuple[PathTracker | None, np.ndarray | None]:
        return mission_tracker(self.settings, self.vehicle, self.mission, self.start, self.path, self.obstacles,
                               self.refiner, self.steer0, self.path_index, strict=self.whole, guess=self.guess)


class LocalPlanner:
    """The planner of one mission: the vehicle, the NMPC settings, the mission (goal, direction,
    optional path, known obstacles) and the state it starts from.

    ``solver`` and ``refiner`` may be passed in to reuse ones already built for the same vehicle
    and settings (building the NLP takes seconds); ``obstacles`` and ``path`` override the
    mission's."""

    def __init__(self, vehicle: VehicleParams, settings: NmpcSettings, mission: Mission, start: np.ndarray,
                 solver: ControlBackend | None = None, obstacles: np.ndarray | None = None,
                 path: ReferencePath | None = None, refiner: RouteRefiner | None = None):
        self.final = mission
        """The mission as asked (its goal, its first direction, ``cusps``)."""
        self.mission = mission
        """The part being driven: :attr:`final`, or one segment of a manoeuvre with a cusp (its end
        pose as the goal, its direction)."""
        self.segments: list[Segment] = []
        """The segments of the manoeuvre still to drive after the current one."""
        self.segment = 0
        """Index of the segment being driven (0 without cusps)."""
        self.segment_count = 1
        self.maneuver: Maneuver | None = None
        """The manoeuvre planned for the goal (None: a path mission, or the goal-only reference)."""
        self.maneuvers: list[Maneuver] = []
        """Every manoeuvre planned in this mission: the first, and those of new goals and stalls."""
        self.stalled: str | None = None
        """Why the mission stopped making progress (it is then over); None while it makes progress."""
        self.missed: str | None = None
        """Steering-only (``step(state, speed=...)``): how the trailer axle crossed the goal's line outside
        the goal's tolerances (the mission is then over: at the caller's speed it cannot stop there)."""
        self.crossing: tuple[float, float] | None = None
        """Steering-only: ``(lateral offset [m], yaw error [rad])`` where the trailer axle crossed the
        goal's line, once it has."""
        self._steered_from: np.ndarray | None = None
        """The state of the last steering-only step (None: the last step chose its speed)."""
        self._stall_strikes = 0
        self._stall_best = math.inf
        self._stall_replans = 0
        self.settings = settings
        self.vehicle = vehicle
        self.hitch_limits = hitch_limits(settings, vehicle)
        """The limit on each |hitch| [rad], front to back."""
        self._recovery_exit = RECOVERY_EXIT if vehicle.n_trailers == 1 else RECOVERY_EXIT_CHAIN
        self.solver = solver or make_solver(self.settings, self.vehicle)
        self.solver.reset()
        self.obstacles = np.asarray(mission.obstacles if obstacles is None else obstacles, float).reshape(-1, 3)
        self.path = mission.path if path is None else path
        self.tracker: PathTracker | None = None
        self.route: np.ndarray | None = None
        self.u_prev = np.zeros(2)
        self.plan: np.ndarray | None = None
        self.last_prediction: np.ndarray | None = None
        """Predicted states (N+1, 4) of the last successful solve."""
        self.plan_age = 0
        self.failures = 0
        self.consecutive = 0
        self.replans = 0
        self.stall = self._stall_detector()
        self.recovering = False
        self.recoveries = 0
        self._recovery_best, self._recovery_idle = math.inf, 0
        """The recovery's worst hitch (a fraction of its limit) at its best, and the steps since it improved."""
        self.reapproach_from: np.ndarray | None = None
        """Where the running re-approach started (trailer axle x, y); None when there is none."""
        self._reapproach_steps = 0
        self.reapproaches = 0
        self._goal_memo: tuple[tuple, tuple[float, float, bool]] | None = None
        """The last state asked about, ``((goal, state), answer)``: also the last tick's distance."""
        self._route_obstacles = np.zeros((0, 3))
        self.moving = np.zeros((0, COLUMNS))
        """Moving obstacles now, rows ``x, y, radius, vx, vy`` (:meth:`set_moving`): avoided by the OCP at
        their predicted positions, never routed around."""
        self.defer_routes = False
        """With True, the re-plans of a stall or of a recovery's end are not run in place but left in
        :attr:`deferred` for the caller's route thread (the planner node); the current route is kept meanwhile."""
        self.deferred: list[RouteJob] = []
        self._path_hitch: np.ndarray | None = None
        self._path_index: int | None = None
        self._asked_until = 0.0
        """Arc length of the given path up to which curvature changes have been planned for [m]."""
        self.transients: list = []
        """Every transient planned in this mission (:class:`nmpc_planner.transient.Transient`)."""
        self.presteer: float | None = None
        """The steering a planned transient starts with, while the wheels are still being turned to it
        at a standstill (:mod:`nmpc_planner.transient`); None otherwise."""
        self.refiner = refiner or RouteRefiner(self.settings, self.vehicle)
        self.obstacles = self._relevant(self.obstacles)
        self._plan_after_recovery = self.path is None and self._jackknifed(np.asarray(start, float))
        """A reversing point-to-point mission that starts folded beyond the hitch limit is planned once
        the jackknife recovery has pulled it straight (no trajectory reverses out of a fold)."""
        if not self._plan_after_recovery:
            job = self._job(np.asarray(start, float), replan=False, whole=True)
            self.install(job, job.run())

    # -- references -----------------------------------------------------------------------
    def uses_route(self) -> bool:
        return needs_route(self.settings, self.path, self.obstacles)

    def set_path(self, path: ReferencePath | None, state: np.ndarray, goal: Goal | None = None) -> None:
        """A new path to follow from ``state``; ``goal``: the mission's goal with it (the new path's end)."""
        self.path = path
        if goal is not None:
            self.final = self.mission = dataclasses.replace(self.final, goal=goal, path=path)
            self.segments = []
            self._reset_stall(new_mission=True)
        job = self._job(state, replan=False, reset=True, whole=True)
        self.install(job, job.run())

    def set_goal(self, goal, state: np.ndarray) -> None:
        """A new goal (:class:`nmpc_planner.mission.Goal`): the route is re-planned from ``state``."""
        job = self.goal_job(goal, state)
        self.install(job, job.run())

    def goal_job(self, goal, state: np.ndarray, start: np.ndarray | None = None) -> RouteJob:
        """Take the new goal now; the route to it is the returned job (from ``start``, default ``state``).
        Until it is installed the vehicle keeps to the current route."""
        self.final = dataclasses.replace(self.final, goal=goal)
        self.mission = self.final
        self.segments = []
        self._reset_stall(new_mission=True)
        return self._job(state if start is None else start, replan=False, reset=True, whole=True)

    def set_obstacles(self, obstacles: np.ndarray, state: np.ndarray) -> bool:
        """Update the known obstacles (e.g. perceived ones); True if the coarse route was re-planned."""
        job = self.obstacle_job(obstacles, state)
        if job is None:
            return False
        self.install(job, job.run())
        return job.replan

    def obstacle_job(self, obstacles: np.ndarray, state: np.ndarray, start: np.ndarray | None = None
                     ) -> RouteJob | None:
        """Take the obstacles now (the OCP avoids them from the next step on); a :class:`RouteJob`
        when the route must change, from ``start`` (default ``state``).

        Obstacles that cannot touch the vehicle inside its position box are dropped. The
        route is re-planned only when an obstacle that is new (or grew) since the route was
        made lies on the route ahead, so a flickering perception cannot cause a re-plan per
        tick.
        """
        start = state if start is None else start
        obstacles = self._relevant(obstacles)
        had_route = self.uses_route()
        self.obstacles = obstacles
        if not self.uses_route():
            return self._job(start, replan=False) if had_route else None
        if not had_route or self.tracker is None or self.route is None:
            return self._job(start, replan=True)
        changed = _new_or_grown(obstacles, self._route_obstacles)
        if len(changed) == 0:
            return None
        ahead = self.tracker.path.points[self.tracker.index or 0:]
        near = np.hypot(ahead[:, 0] - state[0], ahead[:, 1] - state[1])
        ahead = ahead[near > 1.0]
        if route_blocked(ahead, changed, 0.5 * self.settings.route_clearance):
            return self._job(start, replan=True)
        return None

    def set_moving(self, rows: np.ndarray) -> None:
        """The moving obstacles now, rows ``x, y, radius, vx, vy`` (see :mod:`tt_common.movers`).

        They change every tick, so they never re-plan the route: the OCP keeps clear of where each
        will be over the horizon, slowing or stopping the vehicle to let it pass, and the vehicle
        waits (the no-progress detector is paused) while one is near."""
        rows = as_rows(rows)
        self.moving = rows[np.all(np.isfinite(rows), axis=1)]

    def moving_near(self, state: np.ndarray) -> bool:
        """True while a moving obstacle is within the vehicle's length (plus the safety margin and 1 m)
        of the trailer axle: where :func:`yield_stops` holds the vehicle back."""
        if not len(self.moving):
            return False
        reach = self.vehicle.trailer_body_length + self.vehicle.tractor_length + self.settings.safety_margin + 1.0
        d = np.hypot(self.moving[:, 0] - state[0], self.moving[:, 1] - state[1]) - self.moving[:, 2]
        return bool(np.any(d < reach))

    def _job(self, start: np.ndarray, replan: bool, reset: bool = False, whole: bool = False,
             guess: Segment | None = None) -> RouteJob:
        return RouteJob(self.settings, self.vehicle, self.final if whole else self.mission,
                        np.asarray(start, float).copy(), self.path, self.obstacles.copy(), self.refiner, replan,
                        reset, whole=whole, guess=guess)

    def install(self, job: RouteJob, result: tuple[PathTracker | None, np.ndarray | None]) -> None:
        """Put the result of ``job.run()`` in place (on the control thread)."""
        self.tracker, self.route = result
        maneuver = getattr(self.tracker, "maneuver", None)
        if job.whole:
            self.maneuver = maneuver
            if maneuver is not None:
                self.maneuvers.append(maneuver)
            self.segment = 0
            self.segment_count = len(maneuver.segments) if maneuver is not None else 1
            self.segments = list(maneuver.segments[1:]) if maneuver is not None else []
            first = maneuver.segments[0] if maneuver is not None else None
            self.mission = self._segment_mission(first)
        elif maneuver is not None:                  # a segment re-planned: its direction may be its own
            self.mission = dataclasses.replace(self.mission, direction=direction_name(maneuver.segments[0].direction))
        plan = None if self.tracker is None else self.tracker.transient
        self.presteer = (float(plan.steer[0]) if isinstance(plan, transient.Transient) and plan.settled
                         and plan.presteer else None)
        if isinstance(plan, transient.Transient):
            self.transients.append(plan)
            if plan.presteer and self.path is not None:   # a start's plan has seen the first stretch
                here = float(self.path.s[self.path.nearest(plan.states[0, :2])])
                self._asked_until = here + self._transient_lookahead()
        if self.route is not None:
            self._route_obstacles = job.obstacles.copy()
        if job.replan:
            self.replans += 1
        if job.reset:
            self.solver.reset()

    def _segment_mission(self, segment: Segment | None) -> Mission:
        """The mission of one segment: the final goal for the last one, else the cusp pose with
        :data:`CUSP_TOLERANCE` (the next segment is planned from wherever the vehicle stops)."""
        if segment is None:
            return self.final
        direction = direction_name(segment.direction)
        if not self.segments:
            return dataclasses.replace(self.final, direction=direction, cusps=False)
        goal = self.final.goal
        x, y, yaw = (float(v) for v in segment.goal)
        cusp = Goal(x, y, yaw, 0.0, max(goal.tolerance, CUSP_TOLERANCE[0]), max(goal.yaw_tolerance, CUSP_TOLERANCE[1]))
        return dataclasses.replace(self.final, goal=cusp, direction=direction, cusps=False)

    def _next_segment(self, state: np.ndarray) -> None:
        """At a cusp, stopped: the next segment, planned from here."""
        self.segment += 1
        segment = self.segments.pop(0)
        self.mission = self._segment_mission(segment)
        self.solver.reset()
        self._reset_stall()      # the mission's stall re-plans stay counted (STALL_REPLANS_MAX)
        job = self._job(state, replan=False, reset=True, guess=segment)
        if self.defer_routes:
            self.deferred.append(job)
        else:
            self.install(job, job.run())

    def _stall_detector(self) -> StallDetector:
        return StallDetector(self.settings.period, window=self.settings.stall_time)

    def _reset_stall(self, new_mission: bool = False) -> None:
        """The stall detector anew (a new segment's progress is judged from here); ``new_mission`` (a new
        goal or path): its stall re-plans are counted from none too."""
        self.stall = self._stall_detector()
        self._stall_strikes = 0
        self._stall_best = math.inf
        if new_mission:
            self._stall_replans = 0

    def _relevant(self, obstacles: np.ndarray) -> np.ndarray:
        return relevant_obstacles(obstacles, self.settings, self.vehicle)

    def reference(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.tracker is not None:
            stops = None
            if len(self.moving) and self.tracker.mode == "preview":
                self.tracker.progress(state)
                stops = yield_stops(self.tracker, self.moving, self.vehicle, self.settings.safety_margin,
                                    self.settings.dt)
            return self.tracker.reference(state, stops)
        N = self.settings.steps
        goal = self.mission.goal.state.copy()
        goal[2] = state[2] + float(wrap_angle(goal[2] - state[2]))
        if self.vehicle.n_trailers > 1:     # the goal's hitch for the first trailer, the others straight
            goal = np.concatenate([goal, np.zeros(self.vehicle.n_trailers - 1)])
        return np.tile(goal, (N + 1, 1)), np.zeros((N, 2))

    def goal_status(self, state: np.ndarray) -> tuple[float, float, bool]:
        """``(position error, yaw error, reached)``: within the tolerance (and at the path's end),
        stopped (:data:`GOAL_SPEED`) and settled (see ``SETTLE_FRACTION``). Asking again about the same
        state (after the same command) gives the same answer."""
        goal = self.mission.goal
        target = (goal.x, goal.y, goal.yaw)
        key = (target, tuple(float(v) for v in state[:4]), float(self.u_prev[0]))
        memo = self._goal_memo
        if memo is not None and memo[0] == key:
            return memo[1]
        pos_err, yaw_err, ok = goal_reached(goal, state, self.tracker)
        ok = ok and not self.segments             # a cusp is not the goal
        if ok and self._steered_from is None and abs(self.u_prev[0]) >= GOAL_SPEED:
            ok = False                  # still driving: stop at the goal first
        last = memo[1][0] if memo is not None and memo[0][0] == target else None
        if ok and pos_err > SETTLE_FRACTION * goal.tolerance and last is not None \
                and pos_err < last - SETTLE_PROGRESS:
            ok = False                  # still closing in: run on towards the goal itself
        self._goal_memo = (key, (pos_err, yaw_err, ok))
        return pos_err, yaw_err, ok

    # -- the step -------------------------------------------------------------------------
    def recovery_reference(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Jackknife recovery: pull forward along the trailer's heading with the hitch straight.

        Driving forward makes the hitch stable, so the trailer folds back in behind the tractor;
        the hitch limit is soft, so the OCP stays feasible from beyond it.
        """
        s = self.settings
        N = s.steps
        k = np.arange(N + 1)
        dist = np.minimum(k * s.dt * s.speed_max * 0.5, 2.0 * self.vehicle.trailer_length)
        ref = np.column_stack([state[0] + dist * np.cos(state[2]), state[1] + dist * np.sin(state[2]),
                               np.full(N + 1, state[2]), np.zeros((N + 1, self.vehicle.n_trailers))])
        return ref, np.column_stack([np.full(N, 0.5 * s.speed_max), np.zeros(N)])

    def _recovery_update(self, state: np.ndarray) -> bool:
        """Enter recovery when reversing beyond the hitch limit; leave it once well inside."""
        hitches = [abs(float(state[3 + i])) for i in range(len(self.hitch_limits))]
        worst = max(h / limit for h, limit in zip(hitches, self.hitch_limits))
        if not self.recovering and self._jackknifed(state):
            self.recovering = True
            self.recoveries += 1
            self.solver.reset()
            self._recovery_best, self._recovery_idle = worst, 0
        elif self.recovering and worst > self._recovery_exit and self.stalled is None:
            if worst < self._recovery_best - RECOVERY_PROGRESS:
                self._recovery_best, self._recovery_idle = worst, 0
            else:
                self._recovery_idle += 1
            if self._recovery_idle * self.settings.period >= self.settings.stall_time:
                i = int(np.argmax([h / limit for h, limit in zip(hitches, self.hitch_limits)]))
                self.stalled = (f"the jackknife recovery made no progress for {self.settings.stall_time:g} s: "
                                f"{'hitch' if i == 0 else f'hitch {i + 1}'} at {hitches[i]:.2f} rad (it ends "
                                f"below {self._recovery_exit * self.hitch_limits[i]:.2f} rad)")
        elif self.recovering and all(h < self._recovery_exit * limit for h, limit in zip(hitches, self.hitch_limits)):
            self.recovering = False
            self.solver.reset()
            self.stall = self._stall_detector()
            # resume the mission from here (its first plan, when it started folded)
            self._replan_from(state, whole=self._plan_after_recovery)
            self._plan_after_recovery = False
        return self.recovering

    def _jackknifed(self, state: np.ndarray) -> bool:
        """Reversing with a hitch beyond its limit (and the margin that starts a recovery)."""
        return self.mission.direction_sign() < 0 and any(abs(float(state[3 + i])) > limit + RECOVERY_ENTER
                                                         for i, limit in enumerate(self.hitch_limits))

    def _replan_from(self, state: np.ndarray, stall: bool = False, whole: bool = False) -> None:
        """A new route from ``state``: in place, or left in :attr:`deferred` (``defer_routes``).
        ``whole``: the whole manoeuvre to the goal (see :attr:`RouteJob.whole`). ``stall``: that, after
        a stall (an ``auto`` mission may back out of where it is stuck); when no trajectory leads on
        from here the mission has stalled (:attr:`stalled`)."""
        job = dataclasses.replace(self._job(state, replan=False, whole=stall or whole),
                                  stall=stall)
        if self.defer_routes:
            self.deferred.append(job)
            return
        try:
            self.install(job, job.run())
        except NoRouteError as exc:
            if not stall:
                raise
            self.stalled = f"no progress for {self.settings.stall_time:g} s and {exc}"

    def _reapproach_update(self, state: np.ndarray) -> bool:
        """A re-approach (see :meth:`after_move`) pulls forward as a recovery does; once the trailer
        is ``REAPPROACH_DISTANCE`` trailer lengths on (or after ``REAPPROACH_MAX_TIME``), the
        mission resumes from there on a new route to the goal, obstacles or not."""
        if self.reapproach_from is None:
            return False
        self._reapproach_steps += 1
        gone = float(np.hypot(*(state[:2] - self.reapproach_from)))
        if (gone < REAPPROACH_DISTANCE * self.vehicle.trailer_length
                and self._reapproach_steps * self.settings.period < REAPPROACH_MAX_TIME):
            return True
        self.reapproach_from = None
        self.solver.reset()
        self.stall = self._stall_detector()
        self._replan_from(state)
        return False

    def step(self, state: np.ndarray, speed: float | None = None) -> StepOutput:
        """One control step from the measured ``state`` (x, y, yaw, hitch).

        ``speed``: steering-only mode. The caller drives at this speed [m/s, signed: < 0 reversing]
        (a driver on the pedals, a speed controller of its own) and the NMPC plans the steering for
        it instead of choosing a speed; the reference advances at that pace. A jackknife recovery or
        a re-approach needs another speed (forward): the step then says so (mode ``needs_speed``,
        :attr:`StepOutput.requested_speed`) and returns the steering planned for that speed.
        """
        s = self.settings
        state = np.asarray(state, dtype=float)
        fixed = None
        self._steered_from = state.copy() if speed is not None else None
        if speed is not None:
            if not math.isfinite(speed):
                raise ValueError(f"speed: must be finite, got {speed!r}")
            fixed = float(np.clip(speed, -s.speed_max, s.speed_max))
            if self.tracker is not None:
                self.tracker.speed = max(abs(fixed), 1e-3)
                self.tracker.run_through = True     # at the caller's speed the vehicle passes the end
        elif self.tracker is not None:      # the reference advances at the speed allowed
            self.tracker.speed = max(self.solver.speed_allowed, 1e-3)
        reapproach = self._reapproach_update(state)
        requested = None
        if self._recovery_update(state) or reapproach:
            ref, uref = self.recovery_reference(state)
            if fixed is not None:
                requested = fixed = float(uref[0, 0])     # the recovery's pull-forward speed
        else:
            ref, uref = self.reference(state)
        obstacles = np.vstack([as_rows(self.obstacles), self.moving])
        obstacles = relax_margins(state, obstacles, self.solver.circles, self.vehicle, s.safety_margin)
        # near a moving obstacle the vehicle stops and waits, never backs away: reversing a trailer
        # in haste is how it jackknifes, and a cart coming at it is to stop for the vehicle as well
        sign = self.mission.direction_sign()
        no_retreat = sign if (fixed is None and not self.recovering and not reapproach
                              and self.u_prev[0] * sign >= 0.0 and self.moving_near(state)) else 0
        presteer = self.presteer is not None and fixed is None and not (self.recovering or reapproach)
        if presteer:    # a planned transient begins with its wheels turned: turn them at a standstill
            fixed = 0.0
        result = self.solver.solve(state, self.u_prev, ref, uref, obstacles, fixed_speed=fixed, no_retreat=no_retreat)
        if presteer:
            rate = s.steer_rate_max * s.period
            u = np.array([0.0, self.u_prev[1] + np.clip(self.presteer - self.u_prev[1], -rate, rate)])
            if abs(u[1] - self.presteer) < 1e-9:
                self.presteer = None
            self.u_prev = u
            return StepOutput(u, result, "presteer", False, *self._progress_after(state), False, None)
        if result.success:
            self.plan, self.plan_age, self.consecutive = result.u, 0, 0
            self.last_prediction = result.x
            u, mode = result.u[0], "recover" if self.recovering else "reapproach" if reapproach else "track"
            if requested is not None:
                mode = "needs_speed"
        else:
            self.failures += 1
            self.consecutive += 1
            self.plan_age += 1
            age = int(self.plan_age * s.period / s.dt + 1e-9)     # stages of the plan gone by
            if self.plan is not None and age < len(self.plan) and \
                    self.consecutive < MAX_CONSECUTIVE_FAILURES:
                u, mode = self.plan[age], "fallback"   # shifted previous plan
            else:
                u, mode = np.zeros(2), "stop"
        if not np.all(np.isfinite(u)):
            u, mode = np.zeros(2), "stop"
        u = np.clip(u, [-s.speed_max, -s.steering_max], [s.speed_max, s.steering_max])
        if fixed is not None and mode != "stop":
            u = np.array([fixed, u[1]])
        self.u_prev = u
        return StepOutput(u, result, mode, False, *self._progress_after(state), False, requested)

    def _progress_after(self, state: np.ndarray) -> tuple[float, float, float]:
        pos_err, yaw_err, _ = self.goal_status(state)
        to_go = self.tracker.remaining() if self.tracker is not None else pos_err
        return pos_err, yaw_err, to_go

    def after_move(self, state: np.ndarray) -> tuple[bool, bool]:
        """Call with the state reached after applying a step's command. Returns ``(reached, replanned)``.

        At a cusp (the end of a segment, within :data:`CUSP_TOLERANCE`, stopped) the next segment is
        planned from here. On no progress for ``planner.stall_time`` (a local minimum) the warm start is
        dropped and the route re-planned from here; a reversing mission stalled within
        ``REAPPROACH_RADIUS`` of the goal but outside its tolerance (centimetres sideways, or a little
        yaw, which a reversing trailer cannot take out where it stands) pulls forward and reverses in
        again instead. A second stall without having got :data:`STALL_PROGRESS` closer since the first
        ends the mission: :attr:`stalled` says why.
        """
        pos_err, yaw_err, reached = self.goal_status(state)
        replanned = False
        if self._steered_from is not None and not self.segments:
            crossed = self._goal_line_crossing(self._steered_from, state)
            if crossed is not None:     # a vehicle at the caller's speed is judged where it passes the goal
                self.crossing = lateral, yaw_off = crossed
                goal = self.mission.goal
                if lateral <= goal.tolerance and yaw_off <= goal.yaw_tolerance:
                    return True, False
                self.missed = (f"crossed the goal's line {lateral:.2f} m aside and {yaw_off:.2f} rad off "
                               f"(tolerances {goal.tolerance:g} m, {goal.yaw_tolerance:g} rad)")
                return False, False
        if self.segments and not self.recovering and self.reapproach_from is None \
                and goal_reached(self.mission.goal, state, self.tracker)[2] and abs(self.u_prev[0]) < CUSP_SPEED:
            self._next_segment(state)
            return False, True
        if not reached:
            self._transient_update(state)
        if self.moving_near(state):
            self.stall.history.clear()           # waiting for a moving obstacle is not a stall
        elif not reached and not self.recovering and self.reapproach_from is None:
            to_go = self._to_go(state, pos_err)
            if to_go < self._stall_best - min(STALL_PROGRESS, 0.5 * self._stall_best):
                self._stall_strikes = 0
            if self.stall.update(to_go):
                self._stall_best = min(self._stall_best, to_go)
                self._stall_strikes += 1
                if self._stall_strikes >= 2:
                    self.stalled = (f"no progress for {self.settings.stall_time:g} s after a re-plan: "
                                    f"{pos_err:.2f} m and {yaw_err:.2f} rad from the goal")
                    return False, False
                if self._stall_replans >= STALL_REPLANS_MAX:
                    self.stalled = (f"no progress for {self.settings.stall_time:g} s after {STALL_REPLANS_MAX} "
                                    f"re-plans: {pos_err:.2f} m and {yaw_err:.2f} rad from the goal")
                    return False, False
                self._stall_replans += 1
                self.replans += 1
                replanned = True
                self.solver.reset()
                if self.mission.direction_sign() < 0 and pos_err <= REAPPROACH_RADIUS:
                    self.reapproach_from = np.array(state[:2], dtype=float)
                    self._reapproach_steps = 0
                    self.reapproaches += 1
                elif self.uses_route():
                    self._replan_from(state, stall=True)
        return reached, replanned

    def _goal_line_crossing(self, before: np.ndarray, after: np.ndarray) -> tuple[float, float] | None:
        """``(lateral offset [m], yaw error [rad])`` where the trailer axle, moving from ``before`` to
        ``after``, crossed the goal's line (through the goal, across its direction of travel) within
        :data:`CROSSING_RADIUS` of the goal, near the end of a tracked path; None when it did not."""
        goal = self.mission.goal
        sign = self.mission.direction_sign()
        travel = sign * np.array([math.cos(goal.yaw), math.sin(goal.yaw)])
        along = [float(np.dot(x[:2] - (goal.x, goal.y), travel)) for x in (before, after)]
        if not along[0] < 0.0 <= along[1]:
            return None
        if self.tracker is not None and self.tracker.remaining() > CROSSING_RADIUS:
            return None
        f = along[0] / (along[0] - along[1])
        at = before + f * (after - before)
        lateral = abs(float(np.dot(at[:2] - (goal.x, goal.y), [-travel[1], travel[0]])))
        if lateral > CROSSING_RADIUS:
            return None
        return lateral, float(abs(wrap_angle(at[2] - goal.yaw)))

    def _to_go(self, state: np.ndarray, pos_err: float) -> float:
        """How far the mission still has to go [m], the measure of progress: along the tracked path from
        its nearest point, plus the way to that point (a vehicle closing in on a path from afar makes
        progress while the nearest point stays the first); the goal's distance without a path."""
        if self.tracker is None:
            return pos_err
        if self.tracker.index is None:
            return self.tracker.path.length + float(np.hypot(*(state[:2] - self.tracker.path.points[0])))
        return self.tracker.remaining() + float(np.hypot(*(state[:2] - self.tracker.path.points[self.tracker.index])))

    def _transient_lookahead(self) -> float:
        """How far ahead a curvature change gets its planned transient [m]."""
        s = self.settings
        return TRANSIENT_LOOKAHEAD * s.transient_horizon * s.speed_max

    def _transient_update(self, state: np.ndarray) -> None:
        """Plan the transient of a curvature change ahead on a given path (``planner.transient_plan``):
        from here, driving, over ``transient_horizon``, once the change is within
        :data:`TRANSIENT_LOOKAHEAD` of that distance. Each stretch of the path is asked about once."""
        s = self.settings
        if (not s.transient_plan or s.mode != "preview" or self.path is None or self.tracker is None
                or self.recovering or self.reapproach_from is not None or self.presteer is not None):
            return
        if self._path_hitch is None:
            self._path_hitch = transient.steady_hitches(self.path, self.vehicle, self.mission.direction_sign(),
                                                        s.hitch_max)
        self._path_index = self.path.nearest(state[:2], self._path_index)
        here = float(self.path.s[self._path_index])
        lookahead = self._transient_lookahead()
        if not transient.change_ahead(self.path, self._path_hitch, self._path_index, lookahead, self._asked_until):
            return
        self._asked_until = here + 2.0 * lookahead      # the change and the stretch after it: planned for
        job = dataclasses.replace(self._job(state, replan=False), steer0=float(self.u_prev[1]),
                                  path_index=self._path_index)
        if self.defer_routes:
            self.deferred.append(job)
        else:
            self.install(job, job.run())

    @property
    def failed(self) -> bool:
        return self.consecutive >= MAX_CONSECUTIVE_FAILURES

    def remaining(self, state: np.ndarray) -> float:
        """How far the mission still has to go from ``state`` [m] (see :meth:`_to_go`); a manoeuvre's
        later segments included."""
        later = sum(seg.trajectory.travel for seg in self.segments)
        return self._to_go(state, self.distance_to_goal(state)) + later

    def distance_to_goal(self, state: np.ndarray) -> float:
        return math.hypot(state[0] - self.mission.goal.x, state[1] - self.mission.goal.y)
