"""The ``nmpc_planner`` node: poses, hitch, obstacles, a goal and a path in; ``ctrl_raw`` out.

Everything the planner needs is a ROS input: the vehicle (``vehicle.*`` parameters, e.g. from
``config/vehicle.yaml``), the NMPC settings (``planner.*``), the goal (the ``goal`` parameter or
``goal_pose``), the path (``global_path``) and the obstacles (perception's markers, plus any
fixed ones in the ``obstacles`` parameter). Topic names are relative, so ``__ns:=/robot1``
moves them; frame ids are parameters.

Subscribes ``ndt_pose`` (trailer axle PoseStamped in the map frame), ``joint_states`` (the
``hitch_joint`` position), ``detection/lidar_detector/objects`` (MarkerArray),
``global_path`` (nav_msgs/Path), ``goal_pose`` (PoseStamped, as RViz sends it) and ``speed_limit``
(nav2_msgs/SpeedLimit). Serves ``navigate_to_pose`` and ``follow_path`` (Nav2's actions,
:mod:`nmpc_planner.ros.nav2_actions`).
Publishes every control period (planner.control_period, else planner.dt) ``ctrl_raw`` (ackermann_msgs/AckermannDriveStamped: drive.speed = tractor
rear-axle speed [m/s, negative = reverse], drive.steering_angle = front steering angle [rad],
drive.steering_angle_velocity and drive.acceleration = the planner's rate limits
``planner.steer_rate_max`` and ``planner.accel_max``), ``twist_raw`` (TwistStamped: linear.x =
speed, angular.z = the tractor's yaw rate), ``local_path`` and ``local_path/tractor`` (predicted paths), ``nmpc/status``
(DiagnosticArray) and ``nmpc/mission`` (latched std_msgs/String: waiting, running,
goal_reached, failed: ..., rejected: ..., canceled, stopped: ...).

The mission itself (taking a goal or path up, refusing it, its routes, cusps, stalls, how it ends) is
decided by :class:`nmpc_planner.supervisor.MissionSupervisor`, the headless loop's too; this node
turns messages into its calls and its ticks into messages. The parameters are declared in
:mod:`nmpc_planner.ros.planner_params`, the inputs checked in :mod:`nmpc_planner.ros.planner_inputs`,
the outputs written in :mod:`nmpc_planner.ros.planner_outputs`.

Safety: a pose or hitch older than ``pose_timeout`` (or NaN) brakes to a stop until fresh
data returns; every command is finite and inside the limits. The solve runs on its own
thread, fed by the control tick; the executor thread only stores messages, so sensor
callbacks never wait for a solve. A tick that finds the previous solve still running is a
missed deadline: the shifted previous plan is applied at once. (rclpy's multi-threaded
executor was measured to starve the solve of the GIL here: 3-7 s per tick.) Latency
compensation: the pose is propagated from its stamp to the control tick with the commands
sent since.
"""

from __future__ import annotations

import dataclasses
import math
import os
import threading
import time
from typing import Sequence

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from nav2_msgs.msg import SpeedLimit
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rosgraph_msgs.msg import Clock

from tt_common.errors import ConfigError
from nmpc_planner.feasibility import horizon_warning
from nmpc_planner.mission import COORDINATE_MAX, Goal
from nmpc_planner.backend import make_solver
from nmpc_planner.ocp import NmpcSettings
from nmpc_planner.path import ReferencePath
from nmpc_planner.route_worker import InlineWorker, RouteThread
from nmpc_planner.supervisor import MissionSupervisor, Tick, ended
from nmpc_planner.ros.nav2_actions import INACTIVE, Nav2Actions
from nmpc_planner.ros.planner_inputs import PlannerInputs
from nmpc_planner.ros.planner_outputs import PlannerOutputs
from nmpc_planner.ros.planner_params import declare_params
from nmpc_planner.trajopt import STAGE_BUCKETS, RouteRefiner
from tt_common.ros.qos import LATCHED
from tt_common.ros.lifecycle import ManagedNode
from tt_common.ros.node import ParamError, run_node
from tt_common.topics import OBJECTS_TOPIC
from tt_common.ros.watch import InputWatch
from tt_common.movers import advance
from tt_common.ros.conversions import pose_xy_yaw, seconds_of


def _process_age() -> float | None:
    """Seconds since this process started (Linux: /proc), or None where that cannot be read."""
    try:
        start = int(open("/proc/self/stat").read().rsplit(")", 1)[1].split()[19])
        return float(open("/proc/uptime").read().split()[0]) - start / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


class NmpcPlannerNode(ManagedNode):
    """The planner, a managed node: configure reads the parameters and builds the NLP; only an active
    planner takes goals and commands (deactivate stops the vehicle and ends the mission)."""

    def __init__(self, args: Sequence[str] | None = None, context=None):
        super().__init__("nmpc_planner", context=context)
        self._thread: threading.Thread | None = None     # configure starts the control and route threads

    def configure(self) -> None:
        p = self.params = declare_params(self)
        self.vehicle, self.settings, self.map_frame = p.vehicle, p.settings, p.map_frame
        t0 = time.perf_counter()
        try:
            self.solver = make_solver(p.settings, p.vehicle)
        except ConfigError as exc:      # acados selected where it cannot be used: what is missing
            raise ParamError(f"parameter {exc}") from None
        s = p.settings
        self.get_logger().info(f"NLP built in {time.perf_counter() - t0:.2f} s: N={s.steps} stages of "
                               f"{s.dt:g} s, control period {s.period:g} s, {s.shooting} shooting, "
                               f"{s.solver}; direction {p.direction}")
        short = horizon_warning(p.vehicle, s)
        if short:
            self.get_logger().warn(short)
        self.refiner = RouteRefiner(s, p.vehicle)
        self._pending_settings: NmpcSettings | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        control, sensors = MutuallyExclusiveCallbackGroup(), MutuallyExclusiveCallbackGroup()
        self.rejected = {"pose": 0, "joint_states": 0, "obstacles": 0, "path": 0, "goal": 0, "speed_limit": 0}
        self.outputs = PlannerOutputs(self, p)
        self.inputs = PlannerInputs(self, p, sensors, self._reject)
        # kept while inactive (driven once active): a latched path arrives as soon as configure subscribes
        self.create_subscription(Path, "global_path", self._on_path, LATCHED, callback_group=sensors, always=True)
        self.create_subscription(PoseStamped, "goal_pose", self._on_goal, 10, callback_group=sensors, always=True)
        self.create_subscription(SpeedLimit, "speed_limit", self._on_speed_limit, 10, callback_group=sensors)
        self.period = s.period
        """The control period [s]: planner.control_period, or planner.dt (read-only, fixed at start)."""
        self._cv = threading.Condition()
        self._busy = self._stopping = False
        self._pending_tick: float | None = None
        self.missed_deadlines = self.ticks = self.stale_ticks = 0
        self.next_tick = -math.inf
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        if self.sim_time:
            self.create_subscription(Clock, "/clock", self._on_clock, 10, callback_group=control)
        else:
            self.create_timer(self.period, lambda: self._trigger(self.get_clock().now().nanoseconds * 1e-9),
                              callback_group=control)
        self._listen_lock = threading.Lock()
        self._pending_listener = None
        """Told how the mission it asked for (an action's goal) ended, once the control thread takes it up."""
        self._listener = None
        """Told how the mission being driven ended: ``listener(text)`` with the nmpc/mission text."""
        self.last_state: np.ndarray | None = None
        self.last_t = 0.0
        # route (re-)plans (the whole-mission optimisation, ~1 s) run on their own thread, off the control
        # thread: the vehicle keeps to the current route (and avoids the new obstacles locally) meanwhile;
        # in route lockstep they run in line, in the tick that asks for them, as in the headless loop
        self._route_pool = RouteThread()
        self.supervisor = MissionSupervisor(
            p.vehicle, s, self.solver, self.refiner, InlineWorker() if p.route_lockstep else self._route_pool,
            direction=p.direction, stop_on_goal=p.stop_on_goal, log=self._log, on_mission=self.outputs.mission,
            on_end=self._tell, on_take_up=self._take_up)
        self.supervisor.goal_tolerance, self.supervisor.goal_yaw_tolerance = p.goal_tolerance, p.goal_yaw_tolerance
        self.supervisor.set_default(p.goal)
        self.supervisor.set_obstacles(p.fixed_obstacles)
        self.supervisor.obstacles_dirty = False
        self.supervisor.say("inactive")
        self._expect_inputs()
        if s.global_route and s.route_optimize and not p.wait_for_path and not p.route_lockstep:
            self._prepare_routes(self.refiner)   # (a path mission needs none; in line, a route builds its own)
        self._thread = threading.Thread(target=self._worker, name="nmpc_solver", daemon=True)
        self._thread.start()
        self.actions = Nav2Actions(self)     # navigate_to_pose, follow_path

    def _expect_inputs(self) -> None:
        """Inputs that never come are said, not waited for in silence."""
        p = self.params
        self.watch = InputWatch(self, timeout=5.0)
        if self.sim_time:
            self.watch.expect("/clock", "use_sim_time is true: is the simulator (or a bag player with --clock) "
                              "running on this ROS domain?")
        self.watch.expect("ndt_pose", "is ndt_localizer running, and does it have an initial pose "
                          "(initial_pose parameter or initialpose)?")
        self.watch.expect("joint_states", f"is the vehicle (or sim_bridge) publishing the '{p.hitch_joint}' angle?")
        if p.perceived:
            self.watch.expect(OBJECTS_TOPIC, "is perception running? (or set use_perceived_obstacles: false)")
        if p.goal is None:
            self.watch.expect("goal_pose", "no 'goal' parameter: send a goal (RViz 2D Goal Pose) or a "
                              "global_path", until=self.supervisor.has_goal)
        if p.wait_for_path:
            self.watch.expect("global_path", "wait_for_path is true: is waypoint_loader running?")

    # -- the lifecycle (tt_common/ros/lifecycle.py) --------------------------------------------------
    def activate(self) -> None:
        self.supervisor.say("waiting")

    def deactivate(self) -> None:
        """Stop: the tick being solved finishes, the mission (if any) ends ``stopped: deactivated``, a
        zero command goes out; no tick runs until the next activate."""
        with self._cv:
            self._cv.wait_for(lambda: not self._busy, timeout=10.0)
            self._pending_tick = None
        t = self.get_clock().now().nanoseconds * 1e-9
        self._take_up()
        if self.supervisor.busy() or self._listener is not None:
            self._stop(t, self.supervisor.end(t, "stopped: deactivated"))
        else:
            self._send(t, 0.0, 0.0, None)
        self.next_tick = -math.inf
        self.supervisor.say("inactive")

    def release(self) -> None:
        """Stop the control, route and action threads (a process that exits while one is inside CasADi
        crashes)."""
        try:
            self.remove_on_set_parameters_callback(self._on_set_parameters)
        except ValueError:   # configure failed before adding it
            pass
        if self._thread is None:
            return
        with self._cv:
            self._stopping = True
            self._cv.notify()
        self._thread.join(timeout=10.0)
        self._route_pool.shutdown()
        self.actions.shutdown()
        self._thread = None

    # -- parameters -------------------------------------------------------------------------
    def _on_set_parameters(self, params):
        from rcl_interfaces.msg import SetParametersResult
        changes = {}
        for p in params:
            if not p.name.startswith("planner."):
                continue
            # ranges and read-only flags are enforced by rclpy from the descriptors before this runs
            name = p.name[len("planner."):]
            changes[name] = tuple(p.value) if name in ("x_range", "y_range") else p.value
        if not changes:
            return SetParametersResult(successful=True)
        try:
            new = dataclasses.replace(self._pending_settings or self.settings, **changes).validate()
        except (ConfigError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending_settings = new
        return SetParametersResult(successful=True)

    # -- goals and paths ---------------------------------------------------------------------
    def path_problem(self, msg: Path) -> str:
        """Why a path cannot be followed (empty when it can)."""
        return self._path_of(msg)[1]

    def _path_of(self, msg: Path) -> tuple[ReferencePath | None, str]:
        """``(path, "")`` of a nav_msgs/Path, or ``(None, why it is refused)``."""
        if msg.header.frame_id != self.params.map_frame:
            return None, f"path frame {msg.header.frame_id!r} != {self.params.map_frame!r}"
        pts = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses], dtype=float).reshape(-1, 2)
        if len(pts) < 2 or not np.all(np.isfinite(pts)) or np.abs(pts).max() > COORDINATE_MAX:
            return None, f"path of {len(pts)} poses (need >= 2 finite, within +-{COORDINATE_MAX:g} m)"
        try:
            return ReferencePath.from_waypoints(pts), ""
        except ValueError as exc:
            return None, f"path: {exc}"

    def _on_path(self, msg: Path) -> None:
        self.watch.seen("global_path")
        path, why = self._path_of(msg)
        if path is None:
            self._reject("path", f"global_path rejected: {why}")
            return
        self._ask(None, lambda: self.supervisor.set_path(path))     # a path on the topic replaces an action's
        self.get_logger().info(f"global_path: {len(msg.poses)} poses, {path.length:.1f} m")

    def _on_goal(self, msg: PoseStamped) -> None:
        if not self.active:
            self._reject("goal", f"goal_pose rejected: {INACTIVE}")
            return
        self.watch.seen("goal_pose")
        why = self.request_goal(msg, None, source="goal_pose")     # a goal on the topic replaces an action's
        if why:
            self._reject("goal", f"goal_pose {why}")

    def _on_speed_limit(self, msg: SpeedLimit) -> None:
        """nav2_msgs/SpeedLimit: percentage of speed_max or absolute [m/s]; 0 = none. From the next tick."""
        value = float(msg.speed_limit)
        if not math.isfinite(value) or value < 0.0 or (msg.percentage and value > 100.0):
            self._reject("speed_limit", f"speed_limit rejected: {value!r} (0 = none, else > 0; a percentage <= 100)")
            return
        cap = None if value == 0.0 else (value / 100.0 * self.settings.speed_max if msg.percentage else value)
        if cap != self.solver.speed_cap:
            self.solver.speed_cap = cap
            self.get_logger().info("speed limit: " + ("none" if cap is None else f"{cap:.2f} m/s"))

    # -- the missions an action asks for (nmpc_planner/ros/nav2_actions.py) ----------------------
    def _ask(self, listener, apply=None) -> None:
        """A new mission is asked for (``apply()`` sets its goal or path, under the same lock): the one
        asked for before, and the one being driven, are told they are replaced; ``listener`` waits for
        the control thread to take the new one up."""
        with self._listen_lock:
            old = [x for x in (self._pending_listener, self._listener) if x is not None]
            self._pending_listener, self._listener = listener, None
            if apply is not None:
                apply()
        for x in old:
            x("preempted: replaced by a newer goal")

    def goal_problem(self, msg: PoseStamped) -> str:
        """Why a goal pose cannot be taken (empty when it can)."""
        pose = pose_xy_yaw(msg)
        if pose is None or max(abs(pose[0]), abs(pose[1])) > COORDINATE_MAX:
            return f"goal pose non-finite or beyond +-{COORDINATE_MAX:g} m"
        if msg.header.frame_id != self.params.map_frame:
            return f"goal frame {msg.header.frame_id!r} != {self.params.map_frame!r}"
        return ""

    def request_goal(self, msg: PoseStamped, listener, source: str = "navigate_to_pose") -> str | None:
        """A point-to-point mission to ``msg`` (from ``source``); ``listener(text)`` (or None) is told how
        it ends. Returns why the pose is refused, or None."""
        why = self.goal_problem(msg)
        if why:
            return f"rejected: {why}"
        pose = pose_xy_yaw(msg)
        goal = Goal(pose[0], pose[1], pose[2], 0.0, self.params.goal_tolerance, self.params.goal_yaw_tolerance)
        self._ask(listener, lambda: self.supervisor.request_goal(goal))
        self.get_logger().info(f"{source}: ({pose[0]:.2f}, {pose[1]:.2f}, {pose[2]:.3f})")
        return None

    def request_path(self, msg: Path, listener) -> str | None:
        """A path mission along ``msg`` (as global_path); ``listener(text)`` is told how it ends.
        Returns why the path is refused, or None."""
        path, why = self._path_of(msg)
        if path is None:
            return f"rejected: {why}"
        self._ask(listener, lambda: self.supervisor.request_path(path))
        self.get_logger().info(f"follow_path: {len(msg.poses)} poses, {path.length:.1f} m")
        return None

    def cancel_mission(self) -> None:
        """Stop the mission being driven (or asked for) on the next tick: it ends ``canceled``."""
        self.supervisor.cancel()

    def _take_up(self) -> None:
        """The control thread starts on the mission asked for: its listener is the one told."""
        with self._listen_lock:
            if self._pending_listener is not None:
                self._listener, self._pending_listener = self._pending_listener, None

    def _tell(self, text: str) -> None:
        """The mission being driven ended with ``text``."""
        with self._listen_lock:
            listener, self._listener = self._listener, None
        if listener is not None:
            listener(text)

    def progress(self) -> dict | None:
        """What an action's feedback reports, or None before the mission starts: the state, the way
        still to go [m], the commanded speed [m/s], re-plans plus jackknife recoveries, sim time [s]
        driven; ``eta_s`` at the speed allowed."""
        if self._pending_listener is not None:
            return None          # (a goal not yet taken up: the planner there is the last mission's)
        speed = self.outputs.history[-1][1] if self.outputs.history else 0.0
        return self.supervisor.progress(self.last_state, self.last_t, speed)

    def _reject(self, key: str, text: str) -> None:
        self.rejected[key] += 1
        self.get_logger().warn(text, throttle_duration_sec=2.0)

    # -- control ----------------------------------------------------------------------------
    def _on_clock(self, msg: Clock) -> None:
        self.watch.seen("/clock")
        self._trigger(seconds_of(msg.clock))

    def _trigger(self, t: float) -> None:
        """A control tick: hand it to the solver thread, or, if that is still busy with the last
        tick (a missed deadline), apply the next input of the last plan right away."""
        if t < self.next_tick - 1e-6:
            return
        self.next_tick = (math.floor(t / self.period + 1e-6) + 1) * self.period
        with self._cv:
            if self._busy and self.params.input_lockstep <= 0:
                self.missed_deadlines += 1
                late = True
            else:
                # in input lockstep a tick that finds the last one still finishing (its status, after the
                # command went out) waits for it: the lockstep sim waits for this tick's command anyway
                self._busy = True
                self._pending_tick = t
                self._cv.notify()
                late = False
        if late:
            self.get_logger().warn(f"tick at {t:.2f} s: the previous solve is still running; applying the "
                                   "shifted plan", throttle_duration_sec=5.0)
            self._send_fallback(t)

    def _worker(self) -> None:
        while True:
            with self._cv:
                while self._pending_tick is None and not self._stopping:
                    self._cv.wait()
                if self._stopping:
                    return
                t, self._pending_tick = self._pending_tick, None
                self._busy = True
            try:
                self._tick(t)
            except Exception as exc:   # never let the control thread die: stop the vehicle and say why
                if not self.context.ok():
                    return             # shut down (SIGINT) during the tick: nothing left to publish to
                self.get_logger().error(f"control tick at {t:.2f} s failed: {exc!r}; commanding a stop")
                self._send(t, 0.0, 0.0, None)
            finally:
                with self._cv:
                    self._busy = self._pending_tick is not None
                    self._cv.notify_all()        # deactivate waits for the tick to end

    def _send_fallback(self, t: float) -> None:
        planner = self.supervisor.planner       # one read: the solver thread may end the mission meanwhile
        if not self.supervisor.busy() and not ended(self.supervisor.mission):
            return                   # no mission started: nothing is commanded (as _tick does)
        plan = planner.plan if planner is not None else None
        if plan is not None and planner.plan_age + 1 < len(plan):
            planner.plan_age += 1
            u = plan[planner.plan_age]
            self._send(t, float(u[0]), float(u[1]), None)
        else:
            self._send(t, 0.0, 0.0, None)

    @property
    def mission(self) -> str:
        """The mission text (``nmpc/mission``)."""
        return self.supervisor.mission

    def _log(self, level: str, text: str) -> None:
        age = _process_age() if text.startswith("planner started") else None
        if age is not None:      # start-up time, as tt-bench-start reads it
            text += f"; {age:.2f} s after the process started"
        logger = self.get_logger()      # one call site per severity (rclpy keeps a call site's)
        if level == "info":
            logger.info(text)
        elif level == "warn":
            logger.warning(text)
        elif level == "throttled":
            logger.warning(text, throttle_duration_sec=1.0)
        else:
            logger.error(text)

    def _state_at(self, t: float) -> tuple[np.ndarray | None, str]:
        started = self.supervisor.busy()
        if not started and not self.inputs.obstacles_received:
            return None, "waiting for perception (obstacle markers)"   # never start moving blind
        if not started and self.params.wait_for_path and self.supervisor.path_msg is None:
            return None, "waiting for global_path"
        if not started and self.supervisor.mission_goal() is None:
            return None, "waiting for a goal (goal parameter, goal_pose or global_path)"
        return self.inputs.state_at(t, self.outputs.history)

    def _tick(self, t: float) -> None:
        """One control step (on the solver thread). Ticks fall on the grid k * dt of sim time,
        where the sim's lockstep waits for them."""
        self.ticks += 1
        inputs, sup = self.inputs, self.supervisor
        if self.params.input_lockstep > 0:
            inputs.wait_for(t)
        if self._pending_settings is not None:
            self._rebuild(self._pending_settings)
        state, why = self._state_at(t)
        if state is not None:
            self.last_state, self.last_t = state, t
        if inputs.obstacles_dirty:
            inputs.obstacles_dirty = False
            sup.set_obstacles(inputs.obstacles)
        stamp, moving = inputs.moving       # where the moving obstacles are now, at their velocity
        sup.set_moving(advance(moving, t - stamp))
        tick = sup.tick(t, state, why)
        with self._listen_lock:     # asked for the mission already driven (the same goal again)
            planner = sup.planner
            if (self._pending_listener is not None and planner is not None
                    and (sup.goal_msg is None or sup.goal_msg == planner.final.goal)
                    and (sup.path_msg is None or sup.path_msg is planner.path)):
                self._listener, self._pending_listener = self._pending_listener, None
        if tick.u is None:
            # not started yet: send nothing (a lockstep sim waits for the first command and keeps
            # publishing its first scan) and retry on the next clock message
            self.next_tick = -math.inf
            self._status(t, Tick(None, "wait", tick.message), None)
            return
        if tick.hold_steering:
            self.stale_ticks += 1
            history = self.outputs.history
            self._send(t, 0.0, 0.0 if not history else history[-1][2], None)
            self._status(t, Tick(None, "stop", tick.message), None)
            return
        self._send(t, tick.u[0], tick.u[1], tick.predicted)
        self._status(t, tick, state if tick.mode != "stop" else None)

    def _stop(self, t: float, tick: Tick) -> None:
        self._send(t, 0.0, 0.0, None)
        self._status(t, tick, None)

    def _prepare_routes(self, refiner: RouteRefiner) -> None:
        """Build the route optimiser's problems on the route thread in the background, one bucket per
        job, so that a re-plan costs one solve: the node is up and a first plan runs meanwhile (it
        builds the buckets it needs itself)."""
        spent = []

        def build(m: int) -> None:
            spent.append(refiner.prepare((m,)))
            if len(spent) == len(STAGE_BUCKETS) and refiner is self.refiner:
                self.get_logger().info(f"route optimiser built in the background in {sum(spent):.2f} s")
        for m in STAGE_BUCKETS:
            self._route_pool.submit(build, m, background=True)

    def _rebuild(self, settings: NmpcSettings) -> None:
        t0 = time.perf_counter()
        self._pending_settings = None
        self.solver = make_solver(settings, self.vehicle)
        self.refiner = RouteRefiner(settings, self.vehicle)   # built lazily from here on
        self.settings = settings
        self.supervisor.rebuild(settings, self.solver, self.refiner)
        self.get_logger().info(f"settings changed: NLP rebuilt in {time.perf_counter() - t0:.2f} s")
        short = horizon_warning(self.vehicle, settings)
        if short:
            self.get_logger().warn(short)

    def _send(self, t: float, v: float, steer: float, predicted: np.ndarray | None) -> None:
        self.outputs.send(t, v, steer, predicted, self.settings)

    def _status(self, t: float, tick: Tick, state: np.ndarray | None) -> None:
        inputs, sup = self.inputs, self.supervisor
        values = {"mission": sup.mission, "ticks": str(self.ticks), "stale_ticks": str(self.stale_ticks),
                  "missed_deadlines": str(self.missed_deadlines), "input_timeouts": str(inputs.input_timeouts),
                  "obstacles": str(len(inputs.obstacles)), "moving_obstacles": str(len(inputs.moving[1]))}
        values.update({f"rejected_{k}": str(v + sup.rejected.get(k, 0)) for k, v in self.rejected.items()})
        if tick.out is not None:
            values.update(sup.status_values())
        self.outputs.status(t, tick.mode, tick.message, values, tick.out, state)


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("nmpc_planner", lambda args: NmpcPlannerNode(args), argv)


if __name__ == "__main__":
    raise SystemExit(main())
