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

import bisect
import collections
import dataclasses
import math
import os
import threading
import time
from typing import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from ackermann_msgs.msg import AckermannDriveStamped
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Path
from nav2_msgs.msg import SpeedLimit
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from rclpy.parameter import Parameter

from tt_common.errors import ConfigError
from nmpc_planner.model import rates_numpy, tractor_axle
from nmpc_planner.feasibility import horizon_warning
from nmpc_planner.mission import COORDINATE_MAX, DIRECTIONS, Goal
from nmpc_planner.backend import make_solver
from nmpc_planner.ocp import SETTINGS_RANGES, STRUCTURAL, NmpcSettings
from nmpc_planner.path import ReferencePath
from nmpc_planner.route_worker import InlineWorker, RouteThread
from nmpc_planner.supervisor import MissionSupervisor, ended
from nmpc_planner.ros.nav2_actions import INACTIVE, Nav2Actions
from nmpc_planner.trajopt import STAGE_BUCKETS, RouteRefiner
from tt_common.ros.qos import LATCHED
from tt_common.ros.lifecycle import ManagedNode
from tt_common.ros.lockstep import Withheld
from tt_common.ros.node import ParamError, declare, run_node
from tt_common.topics import OBJECTS_TOPIC
from tt_common.ros.params import declare_fields, declare_vehicle, obstacle_triples
from tt_common.ros.diagnostics import Diagnostics
from tt_common.ros.watch import InputWatch
from tt_common.movers import advance
from tt_common.ros.conversions import moving_from_markers, obstacles_from_markers, pose_stamped, pose_xy_yaw, seconds_of, stamp_of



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
        d = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        self.vehicle = declare_vehicle(self)
        self.perceived = d("use_perceived_obstacles", True, "obstacles from perception's markers (besides the "
                           "'obstacles' parameter); false = only the parameter's", read_only=True)
        fixed = d("obstacles", Parameter.Type.DOUBLE_ARRAY, "known obstacles in the map frame, flat "
                  "[x1, y1, radius1, x2, ...] [m]; unset = none", read_only=True)
        goal = d("goal", Parameter.Type.DOUBLE_ARRAY, "goal of the trailer axle [x, y, yaw] in the map frame "
                 "[m, m, rad]; unset = wait for goal_pose (or the end of global_path)", read_only=True)
        self.goal_tolerance = d("goal_tolerance", 0.1, "position tolerance at the goal [m]", low=0.01, high=10.0)
        self.goal_yaw_tolerance = d("goal_yaw_tolerance", 0.1, "yaw tolerance at the goal [rad]", low=0.001,
                                    high=3.14)
        self.direction = d("direction", "auto", "forward, backward or auto (from the start pose and the goal or "
                           "path)", read_only=True)
        if self.direction not in DIRECTIONS:
            raise ParamError(f"parameter 'direction': must be one of {', '.join(DIRECTIONS)}, got {self.direction!r}")
        self.wait_for_path = d("wait_for_path", False, "do not start before global_path has arrived",
                               read_only=True)
        self.map_frame = d("map_frame", "map", "frame of poses, paths, goals and obstacles", read_only=True)
        self.base_frame = d("base_frame", "base_link", "frame id of the commands", read_only=True)
        self.hitch_joint = d("hitch_joint", "hitch_joint", "name of the hitch in joint_states (the first trailer's; "
                             "those behind it are hitch_joint_2 .. hitch_joint_N)", read_only=True)
        self.hitch_names = (self.hitch_joint, *self.vehicle.hitch_joints[1:])
        self.pose_timeout = d("pose_timeout", 0.5, "brake when the pose or hitch is older [s]", low=0.01, high=10.0)
        self.compensate = d("latency_compensation", True, "propagate the pose to the control tick")
        self.stop_on_goal = d("stop_on_goal", True, "hold zero speed once the goal is reached")
        self.route_lockstep = d("route_lockstep", False, "a tick waits for a running route (re-)plan: true with "
                                "a lockstep sim (tt-bringup sets it)", read_only=True)
        self.input_lockstep = d("input_lockstep", 0.0, "with a lockstep sim, the scan period p: a tick at t waits "
                                "(at most input_wait) for the hitch at t and the pose and obstacles of the newest scan "
                                "at or before t, and uses those, whatever else has arrived; 0 = off, the newest "
                                "inputs (tt-bringup sets the lidar period)", low=0.0, high=10.0, read_only=True)
        self.input_wait = d("input_wait", 0.5, "with input_lockstep: the longest a tick waits for its inputs [wall s]",
                            low=0.0, high=10.0, read_only=True)
        values = declare_fields(self, "planner", NmpcSettings, NmpcSettings(), SETTINGS_RANGES, read_only=STRUCTURAL)
        try:
            settings = NmpcSettings(**values).validate()
            self.goal_param = None if goal is None else self._goal_of(list(goal))
        except ConfigError as exc:
            raise ParamError(f"parameter {exc}") from None
        self.fixed_obstacles = obstacle_triples(fixed)
        self.settings = settings
        t0 = time.perf_counter()
        try:
            self.solver = make_solver(settings, self.vehicle)
        except ConfigError as exc:      # acados selected where it cannot be used: what is missing
            raise ParamError(f"parameter {exc}") from None
        self.get_logger().info(f"NLP built in {time.perf_counter() - t0:.2f} s: N={settings.steps} stages of "
                               f"{settings.dt:g} s, control period {settings.period:g} s, "
                               f"{settings.shooting} shooting, {settings.solver}; direction {self.direction}")
        short = horizon_warning(self.vehicle, settings)
        if short:
            self.get_logger().warn(short)
        self.refiner = RouteRefiner(settings, self.vehicle)
        self._pending_settings: NmpcSettings | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)

        control = MutuallyExclusiveCallbackGroup()
        sensors = MutuallyExclusiveCallbackGroup()
        self.pub_cmd = self.create_publisher(AckermannDriveStamped, "ctrl_raw", 10)
        self.pub_twist = self.create_publisher(TwistStamped, "twist_raw", 10)
        self.pub_local = self.create_publisher(Path, "local_path", 10)
        self.pub_local_tractor = self.create_publisher(Path, "local_path/tractor", 10)
        self.pub_status = self.create_publisher(DiagnosticArray, "nmpc/status", 10)
        self.diagnostics = Diagnostics(self, "control", "nmpc")
        self._solve_window: list[float] = []
        self.pub_mission = self.create_publisher(String, "nmpc/mission", LATCHED)
        self.create_subscription(PoseStamped, "ndt_pose", self._on_pose, 10, callback_group=sensors)
        self.create_subscription(JointState, "joint_states", self._on_joints, 10, callback_group=sensors)
        self.create_subscription(MarkerArray, OBJECTS_TOPIC, self._on_obstacles, 10, callback_group=sensors)
        # kept while inactive (driven once active): a latched path arrives as soon as configure subscribes
        self.create_subscription(Path, "global_path", self._on_path, LATCHED, callback_group=sensors, always=True)
        self.create_subscription(PoseStamped, "goal_pose", self._on_goal, 10, callback_group=sensors, always=True)
        self.create_subscription(SpeedLimit, "speed_limit", self._on_speed_limit, 10, callback_group=sensors)
        # in input lockstep, what a fault relay dropped or holds is not waited for (tt-bringup --fault)
        self.withheld = (Withheld(self, callback_group=sensors, on_notice=self._inputs_arrived)
                         if self.input_lockstep > 0 else None)
        self.period = settings.period
        """The control period [s]: planner.control_period, or planner.dt (read-only, fixed at start)."""
        self._cv = threading.Condition()
        self._inputs_cv = threading.Condition()
        """Notified by the input callbacks: a tick in input lockstep sleeps on it until its inputs are in."""
        self._busy = False
        self._stopping = False
        self._pending_tick: float | None = None
        self.missed_deadlines = 0
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        if self.sim_time:
            self.create_subscription(Clock, "/clock", self._on_clock, 10, callback_group=control)
        else:
            self.create_timer(self.period, lambda: self._trigger(self.get_clock().now().nanoseconds * 1e-9),
                              callback_group=control)
        self.pose: tuple[float, float, float, float] | None = None   # (t, x, y, yaw)
        self.hitch: tuple[float, np.ndarray] | None = None          # (t, every hitch angle, front to back)
        self.obstacles = self.fixed_obstacles
        self.obstacles_dirty = False
        self.moving: tuple[float, np.ndarray] = (0.0, np.zeros((0, 5)))
        """(stamp, rows x, y, radius, vx, vy) of the moving obstacles perceived last."""
        self.obstacles_received = not self.perceived
        self.input_timeouts = 0
        self.pose_history: collections.deque = collections.deque(maxlen=20)
        self.obstacle_history: collections.deque = collections.deque(maxlen=20)   # (stamp, static, moving)
        self._tick_pose = None
        self._tick_obstacles_stamp = None
        self._listen_lock = threading.Lock()
        self._pending_listener = None
        """Told how the mission it asked for (an action's goal) ended, once the control thread takes it up."""
        self._listener = None
        """Told how the mission being driven ended: ``listener(text)`` with the nmpc/mission text."""
        self.last_state: np.ndarray | None = None
        self.last_t = 0.0
        self.history: list[tuple[float, float, float]] = []         # (t, v, steer) sent
        self.next_tick = -math.inf
        self.rejected = {"pose": 0, "joint_states": 0, "obstacles": 0, "path": 0, "goal": 0, "speed_limit": 0}
        self.ticks = 0
        self.stale_ticks = 0
        # route (re-)plans (the whole-mission optimisation, ~1 s) run on their own thread, off the control
        # thread: the vehicle keeps to the current route (and avoids the new obstacles locally) meanwhile;
        # in route lockstep they run in line, in the tick that asks for them, as in the headless loop
        self._route_pool = RouteThread()
        self.supervisor = MissionSupervisor(
            self.vehicle, settings, self.solver, self.refiner,
            InlineWorker() if self.route_lockstep else self._route_pool, direction=self.direction,
            stop_on_goal=self.stop_on_goal, log=self._log, on_mission=self._on_mission, on_end=self._tell,
            on_take_up=self._take_up)
        self.supervisor.goal_tolerance, self.supervisor.goal_yaw_tolerance = self.goal_tolerance, self.goal_yaw_tolerance
        self.supervisor.set_default(self.goal_param)
        self.supervisor.set_obstacles(self.obstacles)
        self.supervisor.obstacles_dirty = False
        self.supervisor.say("inactive")
        # inputs that never come are said, not waited for in silence
        self.watch = InputWatch(self, timeout=5.0)
        if self.sim_time:
            self.watch.expect("/clock", "use_sim_time is true: is the simulator (or a bag player with --clock) "
                              "running on this ROS domain?")
        self.watch.expect("ndt_pose", "is ndt_localizer running, and does it have an initial pose "
                          "(initial_pose parameter or initialpose)?")
        self.watch.expect("joint_states", f"is the vehicle (or sim_bridge) publishing the '{self.hitch_joint}' angle?")
        if self.perceived:
            self.watch.expect(OBJECTS_TOPIC, "is perception running? (or set use_perceived_obstacles: false)")
        if self.goal_param is None:
            self.watch.expect("goal_pose", "no 'goal' parameter: send a goal (RViz 2D Goal Pose) or a "
                              "global_path", until=self.supervisor.has_goal)
        if self.wait_for_path:
            self.watch.expect("global_path", "wait_for_path is true: is waypoint_loader running?")
        if (settings.global_route and settings.route_optimize and not self.wait_for_path   # a path mission needs none
                and not self.route_lockstep):       # in line, a route builds what it needs itself
            self._prepare_routes(self.refiner)
        self._thread = threading.Thread(target=self._worker, name="nmpc_solver", daemon=True)
        self._thread.start()
        self.actions = Nav2Actions(self)     # navigate_to_pose, follow_path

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

    # -- inputs (store only) ----------------------------------------------------------------
    def _goal_of(self, xyz: list[float]) -> Goal:
        if len(xyz) != 3:
            raise ConfigError(f"'goal': expected [x, y, yaw], got {xyz}")
        return Goal(float(xyz[0]), float(xyz[1]), float(xyz[2]), 0.0, self.goal_tolerance, self.goal_yaw_tolerance)

    def _on_pose(self, msg: PoseStamped) -> None:
        self.watch.seen("ndt_pose")
        pose = pose_xy_yaw(msg)
        t = seconds_of(msg.header.stamp)
        if msg.header.frame_id != self.map_frame:
            self._reject("pose", f"ndt_pose rejected: frame {msg.header.frame_id!r}, expected {self.map_frame!r}")
            return
        if pose is None or max(abs(pose[0]), abs(pose[1])) > COORDINATE_MAX:
            self._reject("pose", "ndt_pose rejected: NaN/inf or out-of-range position, or degenerate orientation")
            return
        if self.pose is not None and t < self.pose[0]:
            self._reject("pose", f"ndt_pose rejected: stamp {t:.3f} older than {self.pose[0]:.3f}")
            return
        self.pose = (t, *pose)
        self.pose_history.append(self.pose)
        self._inputs_arrived()

    def _on_joints(self, msg: JointState) -> None:
        if self.hitch_joint not in msg.name:
            return
        self.watch.seen("joint_states")
        values = []
        for name in self.hitch_names:
            i = msg.name.index(name) if name in msg.name else len(msg.position)
            if i >= len(msg.position) or not math.isfinite(msg.position[i]):
                self._reject("joint_states", f"joint_states rejected: {name} position missing or non-finite")
                return
            values.append(float(msg.position[i]))
        self.hitch = (seconds_of(msg.header.stamp), np.array(values))
        self._inputs_arrived()

    def _on_obstacles(self, msg: MarkerArray) -> None:
        self.watch.seen(OBJECTS_TOPIC)
        obs = obstacles_from_markers(msg, self.map_frame)
        moving = moving_from_markers(msg, self.map_frame)
        if obs is None or moving is None:
            self._reject("obstacles", f"obstacle markers rejected: non-finite, bad scale or arrow, or not in "
                                      f"{self.map_frame!r}")
            return
        if not self.perceived:
            return
        stamp = seconds_of(msg.markers[0].header.stamp) if msg.markers else self._newest_obstacles()
        if self.input_lockstep > 0:      # the tick picks them by stamp
            self.obstacle_history.append((stamp, np.vstack([self.fixed_obstacles, obs]), moving))
            self._inputs_arrived()
        else:
            self.obstacles = np.vstack([self.fixed_obstacles, obs])
            self.moving = (stamp, moving)
            self.obstacles_dirty = True
        self.obstacles_received = True

    def _inputs_arrived(self) -> None:
        if self.input_lockstep > 0:
            with self._inputs_cv:
                self._inputs_cv.notify_all()

    def path_problem(self, msg: Path) -> str:
        """Why a path cannot be followed (empty when it can)."""
        return self._path_of(msg)[1]

    def _path_of(self, msg: Path) -> tuple[ReferencePath | None, str]:
        """``(path, "")`` of a nav_msgs/Path, or ``(None, why it is refused)``."""
        if msg.header.frame_id != self.map_frame:
            return None, f"path frame {msg.header.frame_id!r} != {self.map_frame!r}"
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
        if msg.header.frame_id != self.map_frame:
            return f"goal frame {msg.header.frame_id!r} != {self.map_frame!r}"
        return ""

    def request_goal(self, msg: PoseStamped, listener, source: str = "navigate_to_pose") -> str | None:
        """A point-to-point mission to ``msg`` (from ``source``); ``listener(text)`` (or None) is told how
        it ends. Returns why the pose is refused, or None."""
        why = self.goal_problem(msg)
        if why:
            return f"rejected: {why}"
        pose = pose_xy_yaw(msg)
        goal = Goal(pose[0], pose[1], pose[2], 0.0, self.goal_tolerance, self.goal_yaw_tolerance)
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
        speed = self.history[-1][1] if self.history else 0.0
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
            if self._busy and self.input_lockstep <= 0:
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

    def _on_mission(self, text: str) -> None:
        self.pub_mission.publish(String(data=text))
        self.get_logger().info(f"mission: {text}")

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
        if not started and not self.obstacles_received:
            return None, "waiting for perception (obstacle markers)"   # never start moving blind
        if not started and self.wait_for_path and self.supervisor.path_msg is None:
            return None, "waiting for global_path"
        if not started and self.supervisor.mission_goal() is None:
            return None, "waiting for a goal (goal parameter, goal_pose or global_path)"
        pose = self._tick_pose if self.input_lockstep > 0 else self.pose
        if pose is None or self.hitch is None:
            return None, "waiting for " + ("ndt_pose" if pose is None else "joint_states")
        age = t - pose[0]
        if age > self.pose_timeout:
            return None, f"pose stale ({age:.2f} s)"
        if t - self.hitch[0] > self.pose_timeout:
            return None, f"hitch stale ({t - self.hitch[0]:.2f} s)"
        if self.vehicle.n_trailers == 1:
            state = np.array([pose[1], pose[2], pose[3], self.hitch[1][0]])
        else:   # ndt_pose is the axle of the first trailer, the one carrying the lidar
            state = self.vehicle.state_from_first_trailer(pose[1], pose[2], pose[3], self.hitch[1])
        if self.compensate and age > 1e-6:
            state = self._propagate(state, pose[0], t)
            state[3:] = self.hitch[1]    # the joint encoders are fresher than the scan
        return state, "ok"

    def _propagate(self, state: np.ndarray, t0: float, t1: float) -> np.ndarray:
        """Integrate the model from t0 to t1 with the commands in effect (Euler, 20 ms steps)."""
        times = [h[0] for h in self.history]
        t = t0
        veh = self.vehicle
        while t < t1 - 1e-9:
            i = bisect.bisect_right(times, t + 1e-9) - 1
            u = np.array(self.history[i][1:]) if i >= 0 else np.zeros(2)
            h = min(0.02, t1 - t)
            state = state + h * rates_numpy(state, u, veh)
            t += h
        return state

    def _newest_obstacles(self) -> float:
        """Stamp of the newest obstacle set received (input lockstep); -inf before the first."""
        return max((stamp for stamp, *_ in list(self.obstacle_history)), default=-math.inf)

    def _wait_for_inputs(self, t: float) -> None:
        """Lockstep on the inputs: a tick uses the data stamped up to its time, not whichever of it the
        executor happened to take first, so a lockstep run is the same on any machine. An input that
        has never arrived is not waited for; one that does not come within input_wait is counted. What a
        fault relay announced dropped is not waited for, and one it holds is waited for from its release."""
        p = self.input_lockstep
        scan = math.floor(t / p + 1e-6) * p       # the newest scan at or before t
        checks = {}
        if self.hitch is not None:
            checks["hitch"] = lambda: self.hitch[0] >= t - 1e-6
        settled = lambda topics, newest: self.withheld.settled(topics, scan, p, t,  # noqa: E731
                                                               lambda s: newest() >= s - 1e-6)
        if self.pose is not None:
            checks["pose"] = lambda: settled(("ndt_pose", "points_raw"), lambda: self.pose[0])
        if self.perceived and self._newest_obstacles() > -math.inf:
            checks["obstacles"] = lambda: settled(("points_raw", OBJECTS_TOPIC.rsplit("/", 1)[-1]),
                                                  self._newest_obstacles)
        # an input that does not come (its producer died) is waited for at every tick: which tick it
        # comes back at is then the same in every run (a tick that skipped it would take it, or not)
        with self._inputs_cv:
            arrived = self._inputs_cv.wait_for(lambda: all(ok() for ok in checks.values()), self.input_wait)
        if not arrived:
            self.input_timeouts += 1
        newest = lambda history, stamp_of: max((h for h in list(history) if stamp_of(h) <= scan + 1e-6),  # noqa: E731
                                               key=stamp_of, default=None)
        self._tick_pose = newest(self.pose_history, lambda h: h[0])
        obstacles = newest(self.obstacle_history, lambda h: h[0])
        if obstacles is not None and (self._tick_obstacles_stamp != obstacles[0]):
            self.obstacles, self._tick_obstacles_stamp = obstacles[1], obstacles[0]
            self.moving = (obstacles[0], obstacles[2])
            self.obstacles_dirty = True

    def _tick(self, t: float) -> None:
        """One control step (on the solver thread). Ticks fall on the grid k * dt of sim time,
        where the sim's lockstep waits for them."""
        self.ticks += 1
        if self.input_lockstep > 0:
            self._wait_for_inputs(t)
        if self._pending_settings is not None:
            self._rebuild(self._pending_settings)
        sup = self.supervisor
        state, why = self._state_at(t)
        if state is not None:
            self.last_state, self.last_t = state, t
        if self.obstacles_dirty:
            self.obstacles_dirty = False
            sup.set_obstacles(self.obstacles)
        stamp, moving = self.moving       # where the moving obstacles are now, at their velocity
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
            self._status(t, "wait", tick.message, None, None)
            return
        if tick.hold_steering:
            self.stale_ticks += 1
            self._send(t, 0.0, 0.0 if not self.history else self.history[-1][2], None)
            self._status(t, "stop", tick.message, None, None)
            return
        self._send(t, tick.u[0], tick.u[1], tick.predicted)
        self._status(t, tick.mode, tick.message, tick.out, state if tick.mode != "stop" else None)

    def _stop(self, t: float, tick) -> None:
        self._send(t, 0.0, 0.0, None)
        self._status(t, "stop", tick.message, None, None)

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
        s = self.settings
        if not (math.isfinite(v) and math.isfinite(steer)):
            v, steer = 0.0, 0.0
        v = max(-s.speed_max, min(s.speed_max, v))
        steer = max(-s.steering_max, min(s.steering_max, steer))
        self.history.append((t, v, steer))
        if len(self.history) > 200:
            del self.history[:100]
        cmd = AckermannDriveStamped()
        cmd.header.stamp = stamp_of(t)
        cmd.header.frame_id = self.base_frame
        cmd.drive.speed, cmd.drive.steering_angle = v, steer
        cmd.drive.steering_angle_velocity, cmd.drive.acceleration = s.steer_rate_max, s.accel_max
        self.pub_cmd.publish(cmd)
        tw = TwistStamped()
        tw.header = cmd.header
        tw.twist.linear.x = v
        tw.twist.angular.z = v * math.tan(steer) / self.vehicle.tractor_wheelbase
        self.pub_twist.publish(tw)
        if predicted is not None:
            veh = self.vehicle
            for pub, pts in ((self.pub_local, predicted[:, :2]),
                             (self.pub_local_tractor, np.array([tractor_axle(x, veh) for x in predicted]))):
                path = Path()
                path.header.frame_id = self.map_frame
                path.header.stamp = cmd.header.stamp
                path.poses = [pose_stamped(self.map_frame, t + k * self.settings.dt, p[0], p[1], float(predicted[k, 2]))
                              for k, p in enumerate(pts)]
                pub.publish(path)

    def _status(self, t: float, mode: str, message: str, out, state: np.ndarray | None) -> None:
        st = DiagnosticStatus(name="nmpc_planner", hardware_id="nmpc", message=message,
                              level=DiagnosticStatus.OK if mode in ("track", "goal") else DiagnosticStatus.WARN)
        values = {"mode": mode, "mission": self.mission, "ticks": str(self.ticks), "stale_ticks": str(self.stale_ticks),
                  "missed_deadlines": str(self.missed_deadlines), "input_timeouts": str(self.input_timeouts),
                  "obstacles": str(len(self.obstacles)), "moving_obstacles": str(len(self.moving[1]))}
        refused = self.supervisor.rejected
        values.update({f"rejected_{k}": str(v + refused.get(k, 0)) for k, v in self.rejected.items()})
        if out is not None:
            values.update({"solver_status": out.result.status, "solve_time_ms": f"{1e3 * out.result.solve_time_s:.2f}",
                           "iterations": str(out.result.iterations), "distance_to_goal": f"{out.pos_err:.3f}",
                           "to_go": f"{out.to_go:.3f}", **self.supervisor.status_values()})
        if state is not None:
            values["hitch"] = f"{state[3]:.4f}"
            for i, value in enumerate(state[4:], start=2):      # the trailers behind the first
                values[f"hitch_{i}"] = f"{value:.4f}"
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray()
        msg.header.stamp = stamp_of(t)
        msg.status = [st]
        self.pub_status.publish(msg)
        if out is not None:
            self._solve_window.append(1e3 * out.result.solve_time_s)
        summary = {k: values[k] for k in ("mode", "mission", "ticks", "missed_deadlines", "stale_ticks", "obstacles",
                                           "solver_failures", "replans") if k in values}
        if self._solve_window:
            w = np.array(self._solve_window)
            summary.update(solve_time_ms_median=f"{np.median(w):.2f}", solve_time_ms_max=f"{w.max():.2f}",
                           solves=str(len(w)))
        if self.diagnostics.update(t, st.level, message, summary):
            self._solve_window = []


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("nmpc_planner", lambda args: NmpcPlannerNode(args), argv)


if __name__ == "__main__":
    raise SystemExit(main())
