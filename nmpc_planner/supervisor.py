"""The mission supervisor: the one place that decides how a mission goes and how it ends.

The planner node and the headless loop both drive a :class:`MissionSupervisor`: each control tick
they hand it the time and the measured state and apply the command it returns. It owns the mission's
state machine around :class:`nmpc_planner.planner.LocalPlanner` (which keeps the receding-horizon
control):

- a mission is asked for (a goal pose, a path, or the default goal) and taken up at the next tick:
  its direction resolved (``auto``: from the start and the goal or path; cusps allowed for a goal),
  refused before the vehicle moves when it cannot succeed (:func:`feasibility.check_mission`);
- its route jobs (the first plan, a new goal, new obstacles on the route, a cusp, a stall, the end of a
  jackknife recovery, a curvature change ahead) run through one route worker: in line (headless, a
  lockstep stack: the same results on any machine) or on a thread of their own (the vehicle drives on
  the current route meanwhile);
- it ends once, with one text from :data:`OUTCOMES` (published on ``nmpc/mission``, the actions'
  results, ``metrics.json``'s ``outcome`` through :func:`outcome_kind`).

Time comes in as an argument (sim or wall clock). Pure Python: no rclpy.
"""

from __future__ import annotations

import dataclasses
import math
import time
from concurrent.futures import Future
from typing import Callable

import numpy as np

from nmpc_planner.feasibility import InfeasibleMission, check_mission, path_change_limits
from nmpc_planner.mission import Goal, Mission, direction_name, resolve_direction
from nmpc_planner.ocp import ControlBackend, NmpcSettings
from nmpc_planner.path import ReferencePath
from nmpc_planner.planner import LocalPlanner, RouteJob, StepOutput
from nmpc_planner.route import NoRouteError
from nmpc_planner.route_worker import InlineWorker
from nmpc_planner.trajopt import RouteRefiner
from tt_common.vehicle import VehicleParams

GOAL_REACHED = "goal_reached"
CANCELED = "canceled"
OUTCOMES = {
    GOAL_REACHED: "goal",
    "failed: no_route": "no_route",
    "failed: stalled": "stalled",
    "failed: solver": "solver_failure",
    "failed: missed": "missed",
    "rejected": "rejected",
    CANCELED: "canceled",
    "stopped": "stopped",
}
"""How a mission ends: the start of its ``nmpc/mission`` text (``failed: no_route: <why>``,
``rejected: <why>``, ``stopped: <why>``) and the ``outcome`` it is in ``metrics.json``. While it runs the
text is ``waiting``, ``running`` or ``running: segment i/n <direction>``."""


def outcome_kind(text: str) -> str:
    """The ``metrics.json`` outcome of a mission text (:data:`OUTCOMES`); ``""`` while it runs."""
    for head, kind in OUTCOMES.items():
        if text == head or text.startswith(head + ":"):
            return kind
    return ""


def outcome_reason(text: str) -> str:
    """What follows the outcome in a mission text (``failed: no_route: <reason>``): the reason."""
    for head in OUTCOMES:
        if text.startswith(head + ": "):
            return text[len(head) + 2:]
    return ""


def ended(text: str) -> bool:
    return bool(outcome_kind(text))


@dataclasses.dataclass
class Tick:
    """What one tick asks of the vehicle."""

    u: tuple[float, float] | None
    """Command (speed [m/s], steering [rad]); None: send nothing (no mission started yet)."""
    mode: str
    """``track``, ``fallback``, ``recover``, ... (:class:`StepOutput`), or ``goal``, ``stop``, ``wait``."""
    message: str
    out: StepOutput | None = None
    """The planner's step, when it solved this tick."""
    hold_steering: bool = False
    """Stop with the wheels where they are (the state is not known: stale or missing)."""

    @property
    def predicted(self) -> np.ndarray | None:
        return self.out.result.x if self.out is not None else None


STOP = (0.0, 0.0)


class MissionSupervisor:
    """One vehicle's missions, one at a time (see the module's text).

    ``worker``: where route jobs run (:mod:`nmpc_planner.route_worker`); in line, a job is installed in
    the tick that asks for it, else at the first tick after it is done. ``direction``: forward, backward
    or auto; ``cusps``: a goal mission may change direction (default: ``direction == "auto"``).
    ``lead``: with a threaded worker, a route planned while driving starts where the current plan puts
    the vehicle once it is solved (see :meth:`_lead_state`). ``on_mission(text)``: the mission text
    changed; ``on_end(text)``: the mission being driven ended; ``on_take_up()``: a mission asked for is
    taken up; ``log(level, text)``: ``info``, ``warn``, ``throttled`` (a warning said at most once a
    second) or ``error``."""

    def __init__(self, vehicle: VehicleParams, settings: NmpcSettings, solver: ControlBackend,
                 refiner: RouteRefiner, worker=None, *, direction: str = "auto", cusps: bool | None = None,
                 stop_on_goal: bool = True, log: Callable[[str, str], None] | None = None,
                 on_mission: Callable[[str], None] | None = None, on_end: Callable[[str], None] | None = None,
                 on_take_up: Callable[[], None] | None = None):
        self.vehicle, self.settings, self.solver, self.refiner = vehicle, settings, solver, refiner
        self.worker = worker or InlineWorker()
        self.inline = bool(getattr(self.worker, "inline", False))
        self.direction, self.cusps, self.stop_on_goal = direction, cusps, stop_on_goal
        self._log = log or (lambda level, text: None)
        self._on_mission = on_mission or (lambda text: None)
        self._on_end = on_end or (lambda text: None)
        self._on_take_up = on_take_up or (lambda: None)
        self.planner: LocalPlanner | None = None
        """The planner of the mission being driven; None between missions."""
        self.driven: LocalPlanner | None = None
        """The planner of the last mission started (kept once it ends: its counts, manoeuvres, reasons)."""
        self.mission = ""
        """The mission text: waiting, running, running: segment i/n <direction>, or an outcome (:data:`OUTCOMES`)."""
        self.goal_msg: Goal | None = None
        """The newest goal asked for (goal_pose, navigate_to_pose), until a mission takes it."""
        self.goal_param: Goal | None = None
        """The default goal (the node's ``goal`` parameter, a scenario's goal)."""
        self.path_msg: ReferencePath | None = None
        self.obstacles = np.zeros((0, 3))
        self.obstacles_dirty = False
        self.moving = np.zeros((0, 5))
        self.started_at: float | None = None
        """Time the mission being driven started."""
        self.no_route_time_s: float | None = None
        """The planning time of the last mission refused ``no_route`` at its start [s]."""
        self.rejected = {"path": 0, "goal": 0}
        self._cancel = False
        self._stepped = False
        """The last tick solved a step: this tick's state is where its command led."""
        self._start_future: Future | None = None
        self._route: tuple[Future, RouteJob, LocalPlanner, float] | None = None
        """The running route job: its future, the job, the planner it is for, when it started."""
        self._queued_job: RouteJob | None = None
        self.period = settings.period

    # -- what is asked for (any thread) ------------------------------------------------------
    def request_goal(self, goal: Goal) -> None:
        """A point-to-point mission to ``goal``, taken up at the next tick (it replaces the one driven)."""
        self.goal_msg = goal
        self._cancel = False

    def request_path(self, path: ReferencePath) -> None:
        """A mission along ``path`` to its end, taken up at the next tick."""
        self.path_msg, self.goal_msg, self.goal_param = path, None, None
        self._cancel = False

    def set_default(self, goal: Goal | None, path: ReferencePath | None = None) -> None:
        """The mission to drive when none is asked for: the ``goal`` (a parameter, a scenario's goal) and
        the ``path`` along to it."""
        self.goal_param, self.path_msg = goal, path

    def set_path(self, path: ReferencePath) -> None:
        """A path to follow (global_path): the goal asked for, if any, stays the mission's goal."""
        self.path_msg = path
        self._cancel = False

    def cancel(self) -> None:
        """End the mission driven (or asked for) at the next tick: ``canceled``."""
        self._cancel = True

    def set_obstacles(self, obstacles: np.ndarray) -> None:
        """The static obstacles known now (rows x, y, radius); the route is re-planned when a new one
        lies on it (:meth:`LocalPlanner.obstacle_job`)."""
        self.obstacles = np.asarray(obstacles, float).reshape(-1, 3)
        self.obstacles_dirty = True

    def set_moving(self, rows: np.ndarray) -> None:
        """The moving obstacles now (rows x, y, radius, vx, vy)."""
        self.moving = rows

    def has_goal(self) -> bool:
        return self.planner is not None or self.mission_goal() is not None

    def mission_goal(self) -> Goal | None:
        """The goal to start with: the newest asked for, else the default goal, else the path's end."""
        if self.goal_msg is not None:
            return self.goal_msg
        if self.goal_param is not None:
            return self.goal_param
        if self.path_msg is not None:
            end, heading = self.path_msg.points[-1], float(self.path_msg.heading[-1])
            tol = self._tolerances
            return Goal(float(end[0]), float(end[1]), heading, 0.0, *tol)
        return None

    goal_tolerance = 0.1
    goal_yaw_tolerance = 0.1

    @property
    def _tolerances(self) -> tuple[float, float]:
        return self.goal_tolerance, self.goal_yaw_tolerance

    # -- the tick ----------------------------------------------------------------------------------
    def tick(self, t: float, state: np.ndarray | None, why: str = "", speed: float | None = None) -> Tick:
        """One control tick at time ``t`` [s] with the measured ``state`` (None: ``why`` it is not
        known: stale, missing). ``speed``: steering-only, the caller's speed (see
        :meth:`LocalPlanner.step`)."""
        if self._cancel:
            self._cancel = False
            self._take_up()
            return self.end(t, CANCELED)
        if state is None:
            if self.planner is None and self._start_future is None:
                if ended(self.mission):     # a mission refused or ended: hold the vehicle still
                    return Tick(STOP, "stop", self.mission)
                return Tick(None, "wait", why)       # not started: nothing is commanded
            self._stepped = False
            if "stale" in why and self.planner is not None:
                self.say(f"stopped: {why.split(' (')[0]}")
            return Tick(STOP, "stale", why, hold_steering=True)
        if self.planner is not None and self.mission == GOAL_REACHED and (
                (self.goal_msg is not None and self.goal_msg != self.planner.final.goal)
                or (self.path_msg is not None and self.path_msg is not self.planner.path)):
            # the mission is over: a new goal or path is a new mission, its direction (auto), cusps and
            # feasibility decided from here (the ended one's planner would keep its direction)
            self.planner = None
        if self.planner is None:
            waiting = self._start(t, state)
            if waiting is not None:
                return waiting
        try:
            return self._drive(t, state, speed)
        except NoRouteError as exc:     # an in-line re-plan (a recovery's end) found no way on
            return self.end(t, f"failed: no_route: {exc}")

    def _drive(self, t: float, state: np.ndarray, speed: float | None) -> Tick:
        planner = self.planner
        if not self._poll_route(t):
            return self._ended_tick()
        if self.mission == GOAL_REACHED:         # holding the goal: drive back should it drift out
            if planner.goal_status(state)[2]:
                return Tick(STOP, "goal", "goal reached")
            planner.set_moving(self.moving)
            out = planner.step(state, speed)
            return Tick((float(out.u[0]), float(out.u[1])), out.mode, out.result.status, out)
        if self._stepped:                        # judge where the last command led
            self._stepped = False
            reached, _ = planner.after_move(state)
            if planner.stalled is not None:
                return self.end(t, f"failed: stalled: {planner.stalled}")
            if planner.missed is not None:
                return self.end(t, f"failed: missed: {planner.missed}")
            self._submit_deferred()
            if not self._poll_route(t):
                return self._ended_tick()
        else:
            reached = planner.goal_status(state)[2]
        if not self._take_new_path_or_goal(t, state):
            return self._ended_tick()
        if self.obstacles_dirty:
            self.obstacles_dirty = False
            job = planner.obstacle_job(self.obstacles, state, start=self._lead_state(state))
            if job is not None:
                self._submit_route(job)
                if not self._poll_route(t):
                    return self._ended_tick()
        if reached and (self.stop_on_goal or planner.crossing is not None):
            self.say(GOAL_REACHED)
            self._tell(GOAL_REACHED)
            return Tick(STOP, "goal", "goal reached")
        planner.set_moving(self.moving)
        out = planner.step(state, speed)
        self._stepped = True
        if not out.result.success:
            self._log("throttled", f"solve failed ({out.result.status}, {1e3 * out.result.solve_time_s:.1f} ms); "
                              f"{out.mode}")
        if planner.failed:
            # the vehicle stops and the mission (with its action goal) is over, not resumed by the next
            # solve that succeeds
            return self.end(t, "failed: solver")
        self._submit_deferred()
        self.say(self._running())
        return Tick((float(out.u[0]), float(out.u[1])), out.mode, out.result.status, out)

    def _ended_tick(self) -> Tick:
        return Tick(STOP, "stop", self.mission)

    def _take_new_path_or_goal(self, t: float, state: np.ndarray) -> bool:
        """A path or a goal asked for while a mission runs replaces it from here (after the feasibility
        checks). False when it is refused (the mission is then over)."""
        planner = self.planner
        if self.path_msg is not None and planner.path is not self.path_msg:
            self._take_up()
            self.started_at = t
            if not self._feasible(t, state, dataclasses.replace(planner.mission, path=self.path_msg,
                                                                goal=self.mission_goal(),
                                                                obstacles=planner.obstacles)):
                return False
            planner.set_path(self.path_msg, state, goal=self.mission_goal())
        if self.goal_msg is not None and planner.final.goal != self.goal_msg:
            self._take_up()
            self.started_at = t
            if not self._feasible(t, state, dataclasses.replace(planner.final, goal=self.goal_msg,
                                                                obstacles=planner.obstacles)):
                return False
            self._submit_route(planner.goal_job(self.goal_msg, state, start=self._lead_state(state)))
            self.goal_msg = None
            self.say(self._running())
            if not self._poll_route(t):
                return False
        return True

    # -- starting, ending ----------------------------------------------------------------------------
    def _start(self, t: float, state: np.ndarray) -> Tick | None:
        """Make the mission's planner (and its first route) on the route worker; the vehicle stands
        still meanwhile. None once the planner is there, else the tick to send."""
        if self._start_future is None:
            goal = self.mission_goal()
            if goal is None:
                if ended(self.mission):     # a mission refused or ended: hold the vehicle still
                    return self._ended_tick()
                return Tick(None, "wait", "waiting for a goal (goal parameter, goal_pose or global_path)")
            self._take_up()
            self.started_at = t
            self._stepped = False
            direction = resolve_direction(self.direction, state, goal, self.path_msg)
            cusps = self.direction == "auto" if self.cusps is None else self.cusps
            mission = Mission(goal, direction, self.path_msg, self.obstacles, cusps=cusps and self.path_msg is None)
            if not self._feasible(t, state, mission):
                return self._ended_tick()
            self._log("info", f"mission: goal ({goal.x:.2f}, {goal.y:.2f}, {goal.yaw:.3f}), {direction}, "
                              f"{'path' if self.path_msg is not None else 'point to point'}, "
                              f"{len(self.obstacles)} obstacles")
            self._start_future = self.worker.submit(self._new_planner, mission, np.array(state, float),
                                                    self.solver, self.refiner)
            self.obstacles_dirty = False
        if not self._start_future.done():
            return Tick(STOP, "wait", "planning the route")
        future, self._start_future = self._start_future, None
        try:
            self.planner = self.driven = future.result()
        except NoRouteError as exc:
            self.no_route_time_s = getattr(exc, "time_s", None)
            return self.end(t, f"failed: no_route: {exc}")
        except InfeasibleMission as exc:   # a curvature change of the path (path_change_limits)
            return self._refuse(t, str(exc))
        self.planner.defer_routes = not self.inline
        self.say(self._running())              # (no longer the last mission's goal_reached)
        m = self.planner.maneuver
        plan = ("; trajectory: " + " then ".join(f"{direction_name(seg.direction)} "
                                                 f"{seg.trajectory.travel:.1f} m" for seg in m.segments)
                + f", planned in {m.time_s:.2f} s ({m.solves} optimisations)") if m is not None else ""
        self._log("info", f"planner started at ({state[0]:.2f}, {state[1]:.2f}); route: "
                          f"{'yes' if self.planner.route is not None else 'no'}{plan}")
        return None

    def _new_planner(self, mission: Mission, state: np.ndarray, solver: ControlBackend,
                     refiner: RouteRefiner | None) -> LocalPlanner:
        """The mission's planner (on the route worker), once its path's curvature changes are checked
        against ``planner.path_error_max`` (:class:`InfeasibleMission` when one asks more)."""
        if mission.path is not None:
            for warning in path_change_limits(self.vehicle, self.settings, mission.path, mission.direction_sign()):
                self._log("warn", f"mission accepted near its limits: {warning}")
        return LocalPlanner(self.vehicle, self.settings, mission, state, solver, refiner=refiner)

    def _feasible(self, t: float, state: np.ndarray, mission: Mission) -> bool:
        """Refuse a mission that cannot succeed (feasibility.check_mission) before the vehicle moves."""
        try:
            for warning in check_mission(self.vehicle, self.settings, state, mission):
                self._log("warn", f"mission accepted near its limits: {warning}")
        except InfeasibleMission as exc:
            self._refuse(t, str(exc))
            return False
        return True

    def _refuse(self, t: float, reason: str) -> Tick:
        """End a mission refused before it moves: the path or the goal it names is dropped."""
        self.rejected["path" if reason.startswith("path") else "goal"] += 1
        return self.end(t, f"rejected: {reason}")

    def end(self, t: float, text: str) -> Tick:
        """The mission is over (refused, no route, stalled, canceled, stopped): stop, and wait for a new
        goal or path (the ended one's goal and path are dropped: it does not start again by itself)."""
        self._log("warn", f"mission {text}")
        self.planner = None
        self._start_future = self._queued_job = None
        self.goal_msg = self.goal_param = self.path_msg = None
        self._stepped = False
        self._tell(text)
        self.say(text)
        return Tick(STOP, "stop", text)

    def busy(self) -> bool:
        """A mission is being driven or planned (deactivating ends it)."""
        return self.planner is not None or self._start_future is not None

    def rebuild(self, settings: NmpcSettings, solver: ControlBackend, refiner: RouteRefiner) -> None:
        """New settings: the mission restarts from where the vehicle is (next tick); a running route job
        belongs to the old planner and is dropped when it ends."""
        self.settings, self.solver, self.refiner = settings, solver, refiner
        self._queued_job = self._start_future = None
        self.planner = None
        self._stepped = False

    # -- what a client sees ------------------------------------------------------------------------
    def _running(self) -> str:
        """``running``, or which segment of a manoeuvre with a cusp is driven (``running: segment 2/2
        backward``)."""
        p = self.planner
        if p is None or p.segment_count == 1:
            return "running"
        return f"running: segment {p.segment + 1}/{p.segment_count} {p.mission.direction}"

    def say(self, text: str) -> None:
        """Set the mission text (the node: ``inactive``, ``waiting``); the callback hears of a change."""
        if text != self.mission:
            self.mission = text
            self._on_mission(text)

    def _take_up(self) -> None:
        self._on_take_up()

    def _tell(self, text: str) -> None:
        self._on_end(text)

    def progress(self, state: np.ndarray | None, t: float, speed: float) -> dict | None:
        """What an action's feedback reports, or None before the mission starts: the state, the way
        still to go [m], the commanded speed [m/s], re-plans plus jackknife recoveries, time [s] driven;
        ``eta_s`` at the speed allowed."""
        planner = self.planner
        if planner is None or state is None or self.started_at is None:
            return None
        remaining = planner.remaining(state)
        return {"state": state.copy(), "remaining": remaining, "speed": speed,
                "recoveries": planner.replans + planner.recoveries, "elapsed": t - self.started_at,
                "eta_s": remaining / max(self.solver.speed_allowed, 1e-3)}

    def status_values(self) -> dict[str, str]:
        """The mission's entries of ``nmpc/status`` (empty without a planner)."""
        p = self.planner
        if p is None:
            return {}
        values = {"solver_failures": str(p.failures), "replans": str(p.replans),
                  "route_optimizations": str(p.refiner.attempts), "route_solver_fallbacks": str(p.refiner.fallbacks),
                  "route_pending": "yes" if self._route is not None else "no",
                  "segment": f"{p.segment + 1}/{p.segment_count}",
                  "cusps_left": str(p.segment_count - p.segment - 1), "direction": p.mission.direction}
        if p.maneuver is not None:
            m = p.maneuvers[0]
            values.update({"maneuver": ",".join(direction_name(seg.direction) for seg in p.maneuver.segments),
                           "maneuver_time_s": f"{m.time_s:.3f}", "maneuvers": str(len(p.maneuvers))})
        return values

    # -- routes ------------------------------------------------------------------------------------
    def _lead_state(self, state: np.ndarray) -> np.ndarray:
        """In line: ``state``. Threaded: where the current plan puts the vehicle once a route solve
        (median so far, else 1 s) is done: the new route starts there, so it is ready before the
        vehicle gets there."""
        plan = self.planner.last_prediction if self.planner is not None else None
        if plan is None or self.inline:
            return state
        times = self.planner.refiner.solve_times
        lead = (float(np.median(times)) if times else 1.0) + self.period
        return plan[min(len(plan) - 1, 1 + math.ceil(lead / self.settings.dt))].copy()

    def _lead_transient(self, job: RouteJob) -> RouteJob:
        """Threaded: a transient planned while driving starts where the current plan puts the vehicle
        once it is solved (median of the transient solves so far, else 3 s), with the steering planned
        there."""
        planner = self.planner
        if job.steer0 is None or self.inline or planner.plan is None or planner.last_prediction is None:
            return job
        times = [p.solve_time_s for p in planner.transients if not p.presteer]
        k = min(len(planner.plan) - 1, 1 + math.ceil((float(np.median(times)) if times else 3.0) / self.settings.dt))
        return dataclasses.replace(job, start=planner.last_prediction[k].copy(), steer0=float(planner.plan[k - 1][1]))

    def _submit_deferred(self) -> None:
        """The re-plans the planner left for the worker (a stall's, a recovery's, a cusp's, a curvature
        change's)."""
        while self.planner is not None and self.planner.deferred:
            self._submit_route(self._lead_transient(self.planner.deferred.pop(0)))

    def _submit_route(self, job: RouteJob) -> None:
        if self._route is not None:
            self._queued_job = job          # the latest request wins; it runs when this one is done
            return
        t0 = time.perf_counter()
        self._route = (self.worker.submit(job.run), job, self.planner, t0)

    def _poll_route(self, t: float) -> bool:
        """Install a finished route (unless the planner was replaced meanwhile); start the queued one.
        False when the route search found no way on (the mission is then over)."""
        while self._route is not None and self._route[0].done():
            (future, job, owner, t0), self._route = self._route, None
            if owner is self.planner and self.planner is not None:
                try:
                    result = future.result()
                    self.planner.install(job, result)
                    what = (f"re-planned around {len(job.obstacles)} obstacles" if job.replan else
                            "to the new goal" if job.reset else "updated")
                    optimised = (f"; {job.refiner.last}" if result[1] is not None and job.refiner is not None
                                 and job.settings.route_optimize else "")
                    where = "in line" if self.inline else "off the control thread"
                    self._log("info", f"route {what} in {time.perf_counter() - t0:.2f} s ({where}){optimised}")
                except NoRouteError as exc:
                    self.end(t, f"failed: {'stalled: no progress and' if job.stall else 'no_route:'} {exc}")
                    return False
                except Exception as exc:   # keep the current route; the vehicle is still tracking it
                    self._log("error", f"route planning failed: {exc!r}; keeping the current route")
            if self._queued_job is not None:
                job, self._queued_job = self._queued_job, None
                self._submit_route(job)
        return True
