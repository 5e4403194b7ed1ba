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
import itertools
import dataclasses
import math
import os
import queue
import threading
import time
from concurrent.futures import Future, wait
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
from nmpc_planner.feasibility import InfeasibleMission, check_mission, horizon_warning, path_change_limits
from nmpc_planner.mission import COORDINATE_MAX, DIRECTIONS, Goal, Mission, direction_name, resolve_direction
from nmpc_planner.backend import make_solver
from nmpc_planner.ocp import SETTINGS_RANGES, STRUCTURAL, ControlBackend, NmpcSettings
from nmpc_planner.path import ReferencePath
from nmpc_planner.planner import LocalPlanner, RouteJob
from nmpc_planner.route import NoRouteError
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



ROUTE_LOCKSTEP_TIMEOUT = 8.0
"""With ``route_lockstep``, the longest a tick waits for a route job [wall s] (route solves take
0.2-5 s here; tt-bringup gives the sim's tick wait, ``lockstep_timeout``, 10 s)."""


def _process_age() -> float | None:
    """Seconds since this process started (Linux: /proc), or None where that cannot be read."""
    try:
        start = int(open("/proc/self/stat").read().rsplit(")", 1)[1].split()[19])
        return float(open("/proc/uptime").read().split()[0]) - start / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


class _RouteThread:
    """One daemon thread that runs route jobs in turn and hands back Futures; a ``background`` job
    (building the route optimiser's problems) runs only when no other job waits.

    Not a ThreadPoolExecutor: the interpreter joins its workers at exit without a bound, and a route
    solve can take several seconds of IPOPT (more on a loaded machine). :meth:`shutdown` drops the
    jobs not started and waits a bounded time for the running one (a process that exits while this
    thread is inside CasADi crashes). The jobs are pure computations; dropping one loses nothing.
    """

    def __init__(self) -> None:
        self._jobs: queue.PriorityQueue = queue.PriorityQueue()
        self._order = itertools.count()
        self._thread = threading.Thread(target=self._run, name="route", daemon=True)
        self._thread.start()

    def submit(self, fn, *args, background: bool = False, **kwargs) -> Future:
        future: Future = Future()
        self._jobs.put((1 if background else 0, next(self._order), (future, fn, args, kwargs)))
        return future

    def shutdown(self, timeout: float = 10.0) -> None:
        """Drop the jobs not started and wait (at most ``timeout`` s) for the running one: a process
        that exits with this thread inside CasADi crashes."""
        self._jobs.put((-1, next(self._order), None))
        self._thread.join(timeout)

    def _run(self) -> None:
        while (item := self._jobs.get()[2]) is not None:
            future, fn, args, kwargs = item
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(fn(*args, **kwargs))
            except BaseException as exc:  # handed to whoever reads the future, as an executor does
                future.set_exception(exc)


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
        self.planner: LocalPlanner | None = None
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
        self.path_msg: ReferencePath | None = None
        self.goal_msg: Goal | None = None
        self._listen_lock = threading.Lock()
        self._pending_listener = None
        """Told how the mission it asked for (an action's goal) ended, once the control thread takes it up."""
        self._listener = None
        """Told how the mission being driven ended: ``listener(text)`` with the nmpc/mission text."""
        self._cancel = False
        self.started_at: float | None = None
        """Sim time the mission being driven started."""
        self.last_state: np.ndarray | None = None
        self.last_t = 0.0
        self.history: list[tuple[float, float, float]] = []         # (t, v, steer) sent
        self.next_tick = -math.inf
        self.mission = ""
        self.rejected = {"pose": 0, "joint_states": 0, "obstacles": 0, "path": 0, "goal": 0, "speed_limit": 0}
        self.ticks = 0
        self.stale_ticks = 0
        self._set_mission("inactive")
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
                              "global_path", until=lambda: self.goal_msg is not None or self.path_msg is not None
                              or self.planner is not None)
        if self.wait_for_path:
            self.watch.expect("global_path", "wait_for_path is true: is waypoint_loader running?")
        # route (re-)plans (the whole-mission optimisation, ~1 s) run here, off the control thread:
        # the vehicle keeps to the current route (and avoids the new obstacles locally) meanwhile
        self._route_pool = _RouteThread()
        if settings.global_route and settings.route_optimize and not self.wait_for_path:   # a path mission needs none
            self._prepare_routes(self.refiner)
        self._start_future: Future | None = None
        self._route: tuple[Future, RouteJob, LocalPlanner, float] | None = None
        """The running route job: its future, the job, the planner it is for, when it started."""
        self._queued_job: RouteJob | None = None
        self._thread = threading.Thread(target=self._worker, name="nmpc_solver", daemon=True)
        self._thread.start()
        self.actions = Nav2Actions(self)     # navigate_to_pose, follow_path

    # -- the lifecycle (tt_common/ros/lifecycle.py) --------------------------------------------------
    def activate(self) -> None:
        self._set_mission("waiting")

    def deactivate(self) -> None:
        """Stop: the tick being solved finishes, the mission (if any) ends ``stopped: deactivated``, a
        zero command goes out; no tick runs until the next activate."""
        with self._cv:
            self._cv.wait_for(lambda: not self._busy, timeout=10.0)
            self._pending_tick = None
        t = self.get_clock().now().nanoseconds * 1e-9
        self._take_up()
        if self.planner is not None or self._start_future is not None or self._listener is not None:
            self._end_mission(t, "stopped: deactivated")
        else:
            self._send(t, 0.0, 0.0, None)
        self.next_tick = -math.inf
        self._set_mission("inactive")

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
        self._thread.join(timeout=5.0)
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
        self._ask(None, lambda: setattr(self, "path_msg", path))     # a path on the topic replaces an action's
        self.get_logger().info(f"global_path: {len(msg.poses)} poses, {self.path_msg.length:.1f} m")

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
            self._cancel = False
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
        self._ask(listener, lambda: setattr(self, "goal_msg", goal))
        self.get_logger().info(f"{source}: ({pose[0]:.2f}, {pose[1]:.2f}, {pose[2]:.3f})")
        return None

    def request_path(self, msg: Path, listener) -> str | None:
        """A path mission along ``msg`` (as global_path); ``listener(text)`` is told how it ends.
        Returns why the path is refused, or None."""
        path, why = self._path_of(msg)
        if path is None:
            return f"rejected: {why}"
        def apply() -> None:
            self.path_msg, self.goal_msg, self.goal_param = path, None, None
        self._ask(listener, apply)
        self.get_logger().info(f"follow_path: {len(msg.poses)} poses, {path.length:.1f} m")
        return None

    def cancel_mission(self) -> None:
        """Stop the mission being driven (or asked for) on the next tick: it ends ``canceled``."""
        self._cancel = True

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
        planner, state = self.planner, self.last_state
        if planner is None or state is None or self.started_at is None or self._pending_listener is not None:
            return None          # (a goal not yet taken up: the planner there is the last mission's)
        remaining = planner.remaining(state)
        speed = self.history[-1][1] if self.history else 0.0
        top = self.solver.speed_allowed
        return {"state": state.copy(), "remaining": remaining, "speed": speed,
                "recoveries": planner.replans + planner.recoveries, "elapsed": self.last_t - self.started_at,
                "eta_s": remaining / max(top, 1e-3)}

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
        planner = self.planner       # one read: the solver thread may end the mission meanwhile
        if planner is None and self._start_future is None and not self.mission.startswith(
                ("rejected", "failed", "canceled")):
            return                   # no mission started: nothing is commanded (as _tick does)
        plan = planner.plan if planner is not None else None
        if plan is not None and planner.plan_age + 1 < len(plan):
            planner.plan_age += 1
            u = plan[planner.plan_age]
            self._send(t, float(u[0]), float(u[1]), None)
        else:
            self._send(t, 0.0, 0.0, None)

    def _running(self) -> str:
        """``running``, or which segment of a manoeuvre with a cusp is driven (``running: segment 2/2
        backward``)."""
        p = self.planner
        if p is None or p.segment_count == 1:
            return "running"
        return f"running: segment {p.segment + 1}/{p.segment_count} {p.mission.direction}"

    def _set_mission(self, text: str) -> None:
        if text != self.mission:
            self.mission = text
            self.pub_mission.publish(String(data=text))
            self.get_logger().info(f"mission: {text}")

    def _state_at(self, t: float) -> tuple[np.ndarray | None, str]:
        if self.planner is None and not self.obstacles_received:
            return None, "waiting for perception (obstacle markers)"   # never start moving blind
        if self.planner is None and self.wait_for_path and self.path_msg is None:
            return None, "waiting for global_path"
        if self.planner is None and self._mission_goal() is None:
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
        if self._cancel:
            self._cancel = False
            self._take_up()
            self._end_mission(t, "canceled")
            return
        state, why = self._state_at(t)
        if state is not None:
            self.last_state, self.last_t = state, t
        if state is None and self.planner is None:
            if self.mission.startswith(("rejected", "failed", "canceled")):
                self._send(t, 0.0, 0.0, None)     # a mission refused or ended: hold the vehicle still
                self._status(t, "stop", self.mission, None, None)
                return
            # not started yet: send nothing (a lockstep sim waits for the first command and keeps
            # publishing its first scan) and retry on the next clock message
            self.next_tick = -math.inf
            self._status(t, "wait", why, None, None)
            return
        if state is None:
            self.stale_ticks += 1
            self._send(t, 0.0, 0.0 if not self.history else self.history[-1][2], None)
            self._status(t, "stop", why, None, None)
            if self.planner is not None and "stale" in why:
                self._set_mission(f"stopped: {why.split(' (')[0]}")
            return
        if self.planner is not None and self.mission == "goal_reached" and (
                (self.goal_msg is not None and self.goal_msg != self.planner.final.goal)
                or (self.path_msg is not None and self.path_msg is not self.planner.path)):
            # the mission is over: a new goal or path is a new mission, its direction (auto), cusps and
            # feasibility decided from here (the ended one's planner would keep its direction)
            self.planner = None
        if self.planner is None and not self._start_planner(t, state):
            return
        if self.route_lockstep and self._route is not None:
            self._wait_for_route(self._route[0])
        if not self._poll_route(t):
            return
        if self.path_msg is not None and self.planner.path is not self.path_msg:
            self._take_up()
            self.started_at = t
            if not self._feasible(t, state, dataclasses.replace(self.planner.mission, path=self.path_msg,
                                                                goal=self._mission_goal(),
                                                                obstacles=self.planner.obstacles)):
                return
            self.planner.set_path(self.path_msg, state, goal=self._mission_goal())
        if self.goal_msg is not None and self.planner.final.goal != self.goal_msg:
            self._take_up()
            self.started_at = t
            if not self._feasible(t, state, dataclasses.replace(self.planner.final, goal=self.goal_msg,
                                                                obstacles=self.planner.obstacles)):
                return
            self._submit_route(self.planner.goal_job(self.goal_msg, state, start=self._lead_state(state)))
            self.goal_msg = None
            self._set_mission(self._running())
        with self._listen_lock:     # asked for the mission already driven (the same goal again)
            if (self._pending_listener is not None
                    and (self.goal_msg is None or self.goal_msg == self.planner.final.goal)
                    and (self.path_msg is None or self.path_msg is self.planner.path)):
                self._listener, self._pending_listener = self._pending_listener, None
        if self.obstacles_dirty:
            self.obstacles_dirty = False
            job = self.planner.obstacle_job(self.obstacles, state, start=self._lead_state(state))
            if job is not None:
                self._submit_route(job)
        _, _, reached = self.planner.goal_status(state)
        if reached and self.stop_on_goal:
            self._send(t, 0.0, 0.0, None)
            self._set_mission("goal_reached")
            self._tell("goal_reached")
            self._status(t, "goal", "goal reached", None, state)
            return
        stamp, moving = self.moving       # where the moving obstacles are now, at their velocity
        self.planner.set_moving(advance(moving, t - stamp))
        out = self.planner.step(state)
        if not out.result.success:
            self.get_logger().warn(f"solve failed ({out.result.status}, {1e3 * out.result.solve_time_s:.1f} ms); "
                                   f"{out.mode}", throttle_duration_sec=1.0)
        self.planner.after_move(state)
        if self.planner.stalled is not None:
            self._end_mission(t, f"failed: stalled: {self.planner.stalled}")
            return
        while self.planner.deferred:       # a stall's, a recovery's, a cusp's or a curvature change's re-plan: on the route thread
            self._submit_route(self._lead_transient(self.planner.deferred.pop(0)))
        if self.planner.failed:
            # as tt-headless ends it: the vehicle stops and the mission (with its action goal) is over,
            # not resumed by the next solve that succeeds
            self._end_mission(t, "failed: solver")
            return
        if self.mission != "goal_reached":
            self._set_mission(self._running())
        self._send(t, float(out.u[0]), float(out.u[1]), out.result.x)
        self._status(t, out.mode, out.result.status, out, state)

    # -- routes, off the control thread -----------------------------------------------------
    def _start_planner(self, t: float, state: np.ndarray) -> bool:
        """Make the mission's planner (and its first route) on the route thread; the vehicle stands
        still meanwhile. True once the planner is there."""
        if self._start_future is None:
            self._take_up()
            self.started_at = t
            goal = self._mission_goal()
            direction = resolve_direction(self.direction, state, goal, self.path_msg)
            mission = Mission(goal, direction, self.path_msg, self.obstacles,
                              cusps=self.direction == "auto" and self.path_msg is None)
            if not self._feasible(t, state, mission):
                return False
            self.get_logger().info(f"mission: goal ({goal.x:.2f}, {goal.y:.2f}, {goal.yaw:.3f}), {direction}, "
                                   f"{'path' if self.path_msg is not None else 'point to point'}, "
                                   f"{len(self.obstacles)} obstacles")
            self._start_future = self._route_pool.submit(self._new_planner, mission, state.copy(), self.solver,
                                                         self.refiner)
            self.obstacles_dirty = False
        if self.route_lockstep:
            self._wait_for_route(self._start_future)
        if not self._start_future.done():
            self._send(t, 0.0, 0.0, None)
            self._status(t, "wait", "planning the route", None, state)
            return False
        future, self._start_future = self._start_future, None
        try:
            self.planner = future.result()  # another error is logged by _worker, which stops the vehicle
        except NoRouteError as exc:
            self._end_mission(t, f"failed: no_route: {exc}")
            return False
        except InfeasibleMission as exc:   # a curvature change of the path (path_change_limits)
            self._refuse(t, str(exc))
            return False
        self.planner.defer_routes = True
        m = self.planner.maneuver
        plan = ("; trajectory: " + " then ".join(f"{direction_name(seg.direction)} "
                                                 f"{seg.trajectory.travel:.1f} m" for seg in m.segments)
                + f", planned in {m.time_s:.2f} s ({m.solves} optimisations)") if m is not None else ""
        age = _process_age()
        self.get_logger().info(f"planner started at ({state[0]:.2f}, {state[1]:.2f}); route: "
                               f"{'yes' if self.planner.route is not None else 'no'}{plan}"
                               + (f"; {age:.2f} s after the process started" if age is not None else ""))
        return True

    def _new_planner(self, mission: Mission, state: np.ndarray, solver: ControlBackend,
                     refiner: RouteRefiner | None) -> LocalPlanner:
        """The mission's planner (on the route thread), once its path's curvature changes are checked
        against ``planner.path_error_max`` (:class:`InfeasibleMission` when one asks more)."""
        if mission.path is not None:
            for warning in path_change_limits(self.vehicle, self.settings, mission.path, mission.direction_sign()):
                self.get_logger().warn(f"mission accepted near its limits: {warning}")
        return LocalPlanner(self.vehicle, self.settings, mission, state, solver, refiner=refiner)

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

    def _feasible(self, t: float, state: np.ndarray, mission: Mission) -> bool:
        """Refuse a mission that cannot succeed (feasibility.check_mission) before the vehicle moves."""
        try:
            for warning in check_mission(self.vehicle, self.settings, state, mission):
                self.get_logger().warn(f"mission accepted near its limits: {warning}")
        except InfeasibleMission as exc:
            self._refuse(t, str(exc))
            return False
        return True

    def _refuse(self, t: float, reason: str) -> None:
        """End a mission refused before it moves: the path or the goal it names is dropped."""
        self.rejected["path" if reason.startswith("path") else "goal"] += 1
        if reason.startswith("path"):
            self.path_msg = None
        else:
            self.goal_msg = self.goal_param = None
        self._end_mission(t, f"rejected: {reason}")

    def _end_mission(self, t: float, text: str) -> None:
        """The mission is over (refused, no route, stalled, canceled): stop, and wait for a new goal or
        path (the ended one's goal and path are dropped: it does not start again by itself)."""
        self.get_logger().warn(f"mission {text}")
        self.planner = None
        self._start_future = self._queued_job = None
        self.goal_msg = self.goal_param = self.path_msg = None
        self._tell(text)
        self._set_mission(text)
        self._send(t, 0.0, 0.0, None)
        self._status(t, "stop", text, None, None)

    def _mission_goal(self) -> Goal | None:
        """The goal to start with: the newest goal_pose, else the goal parameter, else the end of the path."""
        if self.goal_msg is not None:
            return self.goal_msg
        if self.goal_param is not None:
            return self.goal_param
        if self.path_msg is not None:
            end, heading = self.path_msg.points[-1], float(self.path_msg.heading[-1])
            return Goal(float(end[0]), float(end[1]), heading, 0.0, self.goal_tolerance, self.goal_yaw_tolerance)
        return None

    def _lead_state(self, state: np.ndarray) -> np.ndarray:
        """Where the current plan puts the vehicle once a route solve (median so far, else 1 s) is
        done: the new route starts there, so it is ready before the vehicle gets there."""
        plan = self.planner.last_prediction if self.planner is not None else None
        if plan is None:
            return state
        times = self.planner.refiner.solve_times
        # in route lockstep the route is in place at the next tick; else after about a median solve
        lead = (0.0 if self.route_lockstep else float(np.median(times)) if times else 1.0) + self.period
        return plan[min(len(plan) - 1, 1 + math.ceil(lead / self.settings.dt))].copy()

    def _lead_transient(self, job: RouteJob) -> RouteJob:
        """A transient planned while driving starts where the current plan puts the vehicle once it is
        solved (median of the transient solves so far, else 3 s), with the steering planned there."""
        if job.steer0 is None or self.route_lockstep or self.planner.plan is None \
                or self.planner.last_prediction is None:
            return job
        times = [p.solve_time_s for p in self.planner.transients if not p.presteer]
        k = min(len(self.planner.plan) - 1, 1 + math.ceil((float(np.median(times)) if times else 3.0) / self.settings.dt))
        return dataclasses.replace(job, start=self.planner.last_prediction[k].copy(),
                                   steer0=float(self.planner.plan[k - 1][1]))

    def _wait_for_route(self, future: Future) -> None:
        """Lockstep: hold this tick (and so the sim) until a route job (the start's or a running one)
        is done, so that a route solve takes no sim time, as the control solve does not; routes then
        do not depend on how fast the machine runs the sim. Real time: never called (the vehicle
        drives on meanwhile)."""
        if not wait([future], timeout=ROUTE_LOCKSTEP_TIMEOUT).done:
            self.get_logger().warn(f"route job still running after {ROUTE_LOCKSTEP_TIMEOUT} s; not waiting for it")

    def _submit_route(self, job: RouteJob) -> None:
        if self._route is not None:
            self._queued_job = job          # the latest request wins; it runs when this one is done
            return
        self._route = (self._route_pool.submit(job.run), job, self.planner, time.perf_counter())

    def _poll_route(self, t: float) -> bool:
        """Install a finished route (unless the planner was replaced meanwhile); start the queued one.
        False when the route search found no way on (the mission is then over)."""
        if self._route is None or not self._route[0].done():
            return True
        (future, job, owner, t0), self._route = self._route, None
        if owner is self.planner:
            try:
                result = future.result()
                self.planner.install(job, result)
                what = (f"re-planned around {len(job.obstacles)} obstacles" if job.replan else
                        "to the new goal" if job.reset else "updated")
                # a new route (not a transient) was refined by this job: say how
                optimised = (f"; {job.refiner.last}" if result[1] is not None and job.refiner is not None
                             and job.settings.route_optimize else "")
                self.get_logger().info(f"route {what} in {time.perf_counter() - t0:.2f} s (off the control thread)"
                                       f"{optimised}")
            except NoRouteError as exc:
                self._end_mission(t, f"failed: {'stalled: no progress and' if job.stall else 'no_route:'} {exc}")
                return False
            except Exception as exc:   # keep the current route; the vehicle is still tracking it
                self.get_logger().error(f"route planning failed: {exc!r}; keeping the current route")
        if self._queued_job is not None:
            job, self._queued_job = self._queued_job, None
            self._submit_route(job)
        return True

    def _rebuild(self, settings: NmpcSettings) -> None:
        t0 = time.perf_counter()
        self._pending_settings = None
        self.solver = make_solver(settings, self.vehicle)
        self.refiner = RouteRefiner(settings, self.vehicle)   # built lazily from here on
        self.settings = settings
        # the mission restarts from where the vehicle is (next tick, route on the route thread); a
        # running route job belongs to the old planner and is dropped when it ends
        self._queued_job = self._start_future = None
        self.planner = None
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
        values.update({f"rejected_{k}": str(v) for k, v in self.rejected.items()})
        if out is not None:
            values.update({"solver_status": out.result.status, "solve_time_ms": f"{1e3 * out.result.solve_time_s:.2f}",
                           "iterations": str(out.result.iterations), "distance_to_goal": f"{out.pos_err:.3f}",
                           "to_go": f"{out.to_go:.3f}", "solver_failures": str(self.planner.failures),
                           "replans": str(self.planner.replans),
                           "route_optimizations": str(self.planner.refiner.attempts),
                           "route_solver_fallbacks": str(self.planner.refiner.fallbacks),
                           "route_pending": "yes" if self._route is not None else "no",
                           "segment": f"{self.planner.segment + 1}/{self.planner.segment_count}",
                           "cusps_left": str(self.planner.segment_count - self.planner.segment - 1),
                           "direction": self.planner.mission.direction})
            if self.planner.maneuver is not None:
                m = self.planner.maneuvers[0]
                values.update({"maneuver": ",".join(direction_name(seg.direction) for seg in self.planner.maneuver.segments),
                               "maneuver_time_s": f"{m.time_s:.3f}", "maneuvers": str(len(self.planner.maneuvers))})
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
