"""``tt-bringup``: start the full stack as separate processes, watch the mission, write metrics.

Each node of the simulated stack (the table in :mod:`tt_common.stack`, which the launch files
read too) runs as its own OS process through its executable with ``--ros-args --params-file``
for each of its parameter files (what ``ros2 launch`` does), on an isolated ROS domain with
localhost-only discovery. The scenario becomes parameters: the vehicle, the goal, the NMPC
settings and the known obstacles for the planner; the world, start pose and obstacles for the
simulator; the initial pose for the localizer (:func:`stack_parameters`). The bringup's own monitor node records ground truth,
localization, commands and solver status, ends the run on goal / failure / timeout / a
dead node, shuts every process down with SIGINT (then SIGTERM, SIGKILL), and writes
``DIR/metrics.json`` (the headless keys plus full-stack ones), the plots and each node's
log under ``DIR/logs``.
"""

from __future__ import annotations

import argparse
import dataclasses
import difflib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np
import yaml

from evaluation.closed_loop import RunLog, _stats_ms, compute_metrics, true_clearance
from tt_common.movers import movers_text
from tt_common.errors import ConfigError
from evaluation.scenario import Scenario, load_scenario
from nmpc_planner.ocp import NmpcSettings
from nmpc_planner.supervisor import outcome_kind
from tt_common.resources import find_executable, package_share
from tt_common.stack import managed_names, param_files, stack_nodes
from tt_common.topics import DEFAULT_RECORD, OBJECTS_TOPIC

FAULTS = ("drop_pose", "drop_points", "delay_pose", "pose_noise", "stall_localizer", "kill_localizer",
          "kill_perception")
FAULT_HELP = ("KIND:VALUE[@START[+DURATION]]: drop_pose:FRACTION, drop_points:FRACTION, delay_pose:SECONDS, "
              "pose_noise:STD_M, stall_localizer:SECONDS (from START), kill_localizer:SIM_TIME (killed, restarted "
              "2 s of sim time later from its last pose), kill_perception:SIM_TIME (killed, restarted 2 s later)")

RELAYED = {"drop_pose": "/ndt_pose", "delay_pose": "/ndt_pose", "pose_noise": "/ndt_pose",
           "stall_localizer": "/ndt_pose", "drop_points": "/points_raw"}
"""The faults a tt-fault-relay places, and the topic each disturbs (the kill faults stop a node)."""


KILLED = {"kill_localizer": "ndt_localizer", "kill_perception": "perception"}
"""The faults that kill a node, and the node."""
KILLED_OUTPUTS = {"ndt_localizer": ("/ndt_pose", "/" + OBJECTS_TOPIC), "perception": ("/" + OBJECTS_TOPIC,)}
"""What the planner misses while a node is down (perception drops the scans of a missing lidar pose)."""
RESTART_AFTER = 2.0
"""A killed node is restarted this long after it was killed [s]: of sim time in lockstep, of wall time
in real time."""
RESTART_TIMEOUT = 120.0
"""The longest a hold waits for a restarted node to answer a scan [wall s]."""


@dataclasses.dataclass
class Fault:
    kind: str
    value: float = 0.0
    start: float = 0.0
    """Sim time the fault begins [s]."""
    duration: float = 1e6


def parse_fault(text: str) -> Fault:
    """``drop_pose:0.3@5+10`` -> Fault(drop_pose, 0.3, start 5, duration 10)."""
    kind, _, rest = text.partition(":")
    if kind not in FAULTS:
        raise ConfigError(f"--fault {text!r}: unknown kind {kind!r}; one of {', '.join(FAULTS)}")
    value, _, when = rest.partition("@")
    start, _, duration = when.partition("+")
    try:
        f = Fault(kind, float(value), float(start or 0.0), float(duration or 1e6))
    except ValueError:
        raise ConfigError(f"--fault {text!r}: expected {FAULT_HELP}") from None
    if not all(math.isfinite(v) and v >= 0 for v in (f.value, f.start, f.duration)):
        raise ConfigError(f"--fault {text!r}: values must be finite and >= 0")
    if kind in ("drop_pose", "drop_points") and f.value > 1.0:
        raise ConfigError(f"--fault {text!r}: a drop fraction must be within [0, 1]")
    if kind == "stall_localizer":
        f.duration = f.value
    return f


def kill_holds(faults, scan_period: float, control_period: float) -> dict[float, list[tuple[str, str, float]]]:
    """Where a lockstep simulation holds for the kill faults: ``{sim time: [(node, "kill" or "restart",
    the restart's hold)]}``,
    at the first scan at or after the kill time (and ``RESTART_AFTER`` later) that is not a control
    tick, when the planner has answered its tick and the scan consumers the last scan: the node is
    killed, or restarted, between the same two messages in every run."""
    def scan_after(t: float) -> float:
        k = math.ceil(t / scan_period - 1e-9)
        while abs(k * scan_period / control_period - round(k * scan_period / control_period)) < 1e-6:
            k += 1
        return round(k * scan_period, 9)
    holds = {}
    for f in faults:
        if f.kind in KILLED:
            kill = scan_after(f.value)
            restart = scan_after(kill + RESTART_AFTER)
            holds.setdefault(kill, []).append((KILLED[f.kind], "kill", restart))
            holds.setdefault(restart, []).append((KILLED[f.kind], "restart", restart))
    return holds


def fault_seed(seed: int, index: int) -> int:
    """The seed of the run's ``index``-th fault relay, drawn from the run's ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0] & 0x7FFFFFFF)


def _script(name: str) -> str:
    found = find_executable(name)
    if not found:
        raise ConfigError(f"executable {name!r} not found in lib/tractor_trailer_nmpc of AMENT_PREFIX_PATH, next to "
                          f"{sys.executable} or on PATH")
    return found


def _floats(values) -> list[float]:
    return [float(v) for v in values]


def planner_parameters(scenario: Scenario, known_obstacles: bool = False, goal_param: bool = True) -> dict:
    """The planner node's parameters for a scenario's mission: the settings (every field, typed as
    the node declares it), the goal (unless ``goal_param`` is false: it comes on ``goal_pose``), the
    direction and, with ``known_obstacles``, the obstacles."""
    settings = {}
    for f in dataclasses.fields(NmpcSettings):
        value = getattr(scenario.settings, f.name)
        if isinstance(f.default, float):
            value = float(value)
        elif isinstance(value, tuple):
            value = _floats(value)
        settings[f.name] = value
    if not known_obstacles:
        settings["max_obstacles"] = NmpcSettings().max_obstacles    # slots for what perception finds
    g = scenario.goal
    params = {"planner": settings, "goal": _floats([g.x, g.y, g.yaw]), "goal_tolerance": float(g.tolerance),
              "goal_yaw_tolerance": float(g.yaw_tolerance), "direction": "auto" if scenario.cusps else scenario.direction,
              "use_perceived_obstacles": not known_obstacles, "wait_for_path": scenario.path is not None}
    if known_obstacles and len(scenario.obstacles):
        params["obstacles"] = _floats(scenario.obstacles.ravel())
    if not goal_param:
        del params["goal"]
    return params


def _lidar_rate() -> float:
    """The simulated lidar's scan rate, from the shipped config/sim_bridge.yaml [Hz]."""
    data = yaml.safe_load(package_share("config", "sim_bridge.yaml").read_text())
    return float(next(iter(data.values()))["ros__parameters"]["lidar"]["rate_hz"])


def vehicle_parameters(scenario: Scenario) -> dict:
    """The scenario's ``vehicle.*`` parameters (an empty list left out: it is no ROS parameter value)."""
    return {"vehicle": {k: [float(x) for x in v] if isinstance(v, tuple) else float(v)
                        for k, v in dataclasses.asdict(scenario.vehicle).items() if v != ()}}


def stack_parameters(scenario: Scenario, *, known_obstacles: bool = False, realtime: bool = False,
                     gui: bool = False, waypoints_file: Path | None = None,
                     goal_param: bool = True) -> dict[str, dict]:
    """The run's own parameters of each node of the simulated stack (applied after the shipped files);
    every node gets the scenario's vehicle (state_publisher and ndt_localizer generate its URDF from
    it, as the simulator builds its body). A fault run waits as long as any other: what its relays drop or hold,
    and what a killed node does not publish, is announced on lockstep/withheld, so no tick waits
    for a message that will not come, and a busy machine changes nothing."""
    sensor_wait, input_wait = 5.0, 10.0
    # the localizer's pose is the axle of the trailer carrying the lidar (the first)
    x, y, yaw = (float(v) for v in scenario.vehicle.axle_poses([float(v) for v in scenario.start])[1])
    world = {"world": scenario.world, "start": _floats(scenario.start), "realtime": bool(realtime), "gui": bool(gui),
             "control_period": float(scenario.settings.period), "max_sim_time": float(scenario.max_time + 5.0),
             # longer than the planner's wait for a route job in route lockstep (8 s)
             "lockstep_timeout": 10.0, "sensor_timeout": sensor_wait,
             # the localizer gets the start as its initial_pose parameter (and again after a restart)
             "publish_initial_pose": False}
    if len(scenario.obstacles):
        world["obstacles"] = _floats(scenario.obstacles.ravel())
    if scenario.movers:
        world["moving_obstacles"] = movers_text(scenario.movers)
    params = {
        "sim_bridge": world,
        "ndt_localizer": {"initial_pose": [x, y, yaw]},
        "state_publisher": {},
        "perception": {},
        # in lockstep, route solves take no sim time, as control solves do not (the sim waits for both)
        "nmpc_planner": {**planner_parameters(scenario, known_obstacles, goal_param), "route_lockstep": not realtime,
                         # in lockstep, a tick takes the hitch, pose and obstacles of its own time
                         "input_lockstep": 0.0 if realtime else 1.0 / _lidar_rate(),
                         # waits that end early only on a lost message: a slow machine is not one
                         "input_wait": input_wait},
    }
    if waypoints_file is not None:
        params["waypoint_loader"] = {"waypoints_file": str(waypoints_file)}
    vehicle = vehicle_parameters(scenario)
    return {node: {**vehicle, **p} for node, p in params.items()}


def node_param_files(node: str, run_file: Path | None) -> list[Path]:
    """The shipped parameter files of a node of the simulated stack, then the run's own (if any)."""
    spec = next(n for n in stack_nodes("sim") if n.executable == node)
    return [package_share(*f.split("/")) for f in param_files("sim", spec)] + ([run_file] if run_file else [])


OUTPUTS_WAIT = 120.0
"""The longest the monitor holds the simulator's start for the stack's outputs to match [wall s]."""
MONITOR_DEPTH = 5000
"""Queue depth of the monitor's metric topics: a busy machine may leave the monitor minutes behind
the stack, and a dropped sample would change the run's metrics (the localization error is taken
over the poses and ground truth the monitor received)."""


MANAGED = ("-p", "autostart:=false")
"""The managed nodes' last arguments: the lifecycle_manager brings them up, in order. (Keyed /**, after
the shipped files, also keyed /**: a run's own file keyed /**/<node> would not be overridden by a -p.)"""

NAVIGATE_EVERY = 1.0
"""``--navigate``: the goal is sent again this often [sim s] while the mission runs (bt_navigator's
default replanning rate): each one is acknowledged while the planner solves."""


class Monitor:
    """In-process rclpy node recording what the metrics need."""

    def __init__(self, scenario: Scenario, lockstep: bool = True, navigate: bool = False):
        from diagnostic_msgs.msg import DiagnosticArray
        from ackermann_msgs.msg import AckermannDriveStamped
        from geometry_msgs.msg import PoseStamped
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String, UInt32
        from visualization_msgs.msg import MarkerArray

        from tt_common.ros.qos import LATCHED
        from tt_common.topics import OBJECTS_TOPIC
        from tt_common.ros.conversions import (moving_from_markers, obstacles_from_markers, pose_xy_yaw, seconds_of,
                                               stamp_of)
        from tt_common.topics import HELD_TOPIC, RESUME_TOPIC, SCAN_DONE_TOPIC

        from tt_common.ros.node import GuardedExecutor, LeanNode, make_executor

        self.node = LeanNode("tt_bringup_monitor")
        # one executor for the whole run: rclpy.spin_once(node) adds and removes the node on every call
        # (an action client needs the Python executor: rclpy's events executor serves no actions)
        self.executor = GuardedExecutor(make_executor("single" if navigate else None), self.node.get_logger().warn)
        self.executor.add_node(self.node)
        self.scenario = scenario
        self.lockstep = lockstep
        self.sim_time = 0.0
        self.gt: dict[int, tuple[float, float, float]] = {}
        self.hitch: dict[int, tuple[float, ...]] = {}   # every hitch, front to back
        self.ndt: list[tuple[float, float, float, float]] = []
        self.cmds: list[tuple[float, float, float]] = []
        self.status: list[dict] = []
        self.mission = ""
        self.collisions = 0
        self.sim_status: dict = {}
        self.diagnostics: dict[str, dict] = {}
        self.markers: list[np.ndarray] = []
        self.moving_markers: list[tuple[float, np.ndarray]] = []
        """(stamp, rows x, y, radius, vx, vy) of perception's moving obstacles, per marker array."""
        self._seconds = seconds_of
        self._xy = pose_xy_yaw
        key = lambda t: int(round(t * 1000))  # noqa: E731  milliseconds as dict keys
        self._key = key
        n = self.node
        n.create_subscription(Clock, "/clock", lambda m: setattr(self, "sim_time", seconds_of(m.clock)), 10)
        n.create_subscription(JointState, "/joint_states", self._on_joints, MONITOR_DEPTH)
        # the stack's outputs the metrics are taken over: the ground truth subscription, which the
        # simulator waits for before it starts, is made once each of them is matched (see spin)
        self._outputs = [n.create_subscription(PoseStamped, "/ndt_pose", self._on_ndt, MONITOR_DEPTH),
                         n.create_subscription(AckermannDriveStamped, "/ctrl_raw", lambda m: self.cmds.append(
                             (seconds_of(m.header.stamp), m.drive.speed, m.drive.steering_angle)), MONITOR_DEPTH),
                         n.create_subscription(DiagnosticArray, "/nmpc/status", self._on_status, MONITOR_DEPTH)]
        self._gt_type = PoseStamped
        self._gt_sub = None
        self._made = time.monotonic()
        from std_msgs.msg import Header
        from tt_common.ros.lockstep import ScanAnswers, WithheldNotice
        self.held: float | None = None
        """Sim time of the simulation's latest hold (lockstep/held; kill faults in lockstep)."""
        n.create_subscription(Header, "/" + HELD_TOPIC, lambda m: setattr(self, "held", seconds_of(m.stamp)), LATCHED)
        self._resume = n.create_publisher(Header, "/" + RESUME_TOPIC, LATCHED)
        self._header, self._stamp_of = Header, stamp_of
        self.answers = ScanAnswers(n, "/" + SCAN_DONE_TOPIC)
        self._withheld = WithheldNotice(n)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 50)
        n.create_subscription(String, "/nmpc/mission", lambda m: setattr(self, "mission", m.data), LATCHED)
        n.create_subscription(UInt32, "/sim/collisions", lambda m: setattr(self, "collisions", m.data), LATCHED)
        n.create_subscription(MarkerArray, OBJECTS_TOPIC, self._on_markers, 10)
        self._obstacles_from = obstacles_from_markers
        self._moving_from = moving_from_markers
        self._goal_pub = None
        self.goal_sent = False
        self._nav = self._nav_pending = self._nav_handle = None
        self._nav_next = 0.0
        self.action = {"goals": 0, "replaced": 0, "rejected": 0, "ack_ms": [], "feedback": 0,
                       "distance_remaining": [], "status": None, "error_code": None, "error_msg": None}
        """What the navigate_to_pose client saw (``tt-bringup --navigate``)."""

    def planner_active(self) -> bool:
        """The planner has been activated (its ``nmpc/mission`` says more than ``inactive``): an inactive
        planner rejects goals, and a goal_pose is not sent twice."""
        return self.mission not in ("", "inactive")

    def send_goal_pose(self) -> bool:
        """Publish the scenario's goal on ``/goal_pose`` (PoseStamped in ``map``, as RViz's 2D Goal Pose
        does) once the planner subscribes to it; True once it is sent."""
        if self.goal_sent:
            return True
        from geometry_msgs.msg import PoseStamped

        from tt_common.ros.conversions import quat_from_yaw

        if self._goal_pub is None:
            self._goal_pub = self.node.create_publisher(PoseStamped, "/goal_pose", 10)
        if self._goal_pub.get_subscription_count() == 0 or not self.planner_active():
            return False
        g = self.scenario.goal
        msg = PoseStamped()
        msg.header.frame_id = "map"
        msg.pose.position.x, msg.pose.position.y = float(g.x), float(g.y)
        msg.pose.orientation = quat_from_yaw(g.yaw)
        self._goal_pub.publish(msg)
        self.goal_sent = True
        return True

    def send_navigate(self, every: float) -> None:
        """The scenario's goal as a ``navigate_to_pose`` action goal (as a Nav2 client sends it), once
        the server is up, and again every ``every`` seconds of sim time while the mission runs (as
        bt_navigator re-sends its goals): each acknowledgement's wall time is kept, and the last goal's
        feedback and result."""
        from nav2_msgs.action import NavigateToPose
        from rclpy.action import ActionClient

        from tt_common.ros.conversions import quat_from_yaw

        if self._nav is None:
            self._nav = ActionClient(self.node, NavigateToPose, "/navigate_to_pose")
        if self._nav_pending is not None or not self._nav.server_is_ready() or not self.planner_active():
            return
        if self.goal_sent and (self.mission != "running" and not self.mission.startswith("running")
                               or self.sim_time < self._nav_next):
            return
        g = self.scenario.goal
        goal = NavigateToPose.Goal()
        goal.pose.header.frame_id = "map"
        goal.pose.pose.position.x, goal.pose.pose.position.y = float(g.x), float(g.y)
        goal.pose.pose.orientation = quat_from_yaw(g.yaw)
        t0 = time.perf_counter()
        future = self._nav.send_goal_async(goal, feedback_callback=self._on_nav_feedback)
        self._nav_pending = future
        self._nav_next = self.sim_time + every

        def answered(f) -> None:
            self.action["ack_ms"].append(1e3 * (time.perf_counter() - t0))
            self._nav_pending = None
            handle = f.result()
            if not handle.accepted:
                self.action["rejected"] += 1
                return
            self.action["goals"] += 1
            self._nav_handle = handle
            handle.get_result_async().add_done_callback(lambda r, h=handle: self._on_nav_result(h, r.result()))
        future.add_done_callback(answered)
        self.goal_sent = True

    def _on_nav_feedback(self, msg) -> None:
        self.action["feedback"] += 1
        self.action["distance_remaining"].append(float(msg.feedback.distance_remaining))

    def _on_nav_result(self, handle, result) -> None:
        if handle is self._nav_handle:
            self.action["status"] = int(result.status)
            self.action["error_code"] = int(result.result.error_code)
            self.action["error_msg"] = result.result.error_msg
        else:
            self.action["replaced"] += 1

    def action_summary(self) -> dict:
        """The navigate_to_pose client's record for metrics.json: goals sent and replaced, the
        acknowledgement times [ms], feedback, the last goal's result."""
        a, ack = self.action, np.array(self.action["ack_ms"])
        d = a["distance_remaining"]
        return {"goals": a["goals"], "replaced": a["replaced"], "rejected": a["rejected"],
                "ack_ms": {"n": int(len(ack)), "median": float(np.median(ack)) if len(ack) else None,
                           "max": float(ack.max()) if len(ack) else None},
                "feedback": a["feedback"], "distance_remaining_first": d[0] if d else None,
                "distance_remaining_last": d[-1] if d else None,
                "status": a["status"], "error_code": a["error_code"], "error_msg": a["error_msg"]}

    def _on_gt(self, m) -> None:
        p = self._xy(m)
        if p is not None:
            self.gt[self._key(self._seconds(m.header.stamp))] = p

    def _on_joints(self, m) -> None:
        names = self.scenario.vehicle.hitch_joints
        if all(n in m.name for n in names):
            self.hitch[self._key(self._seconds(m.header.stamp))] = tuple(m.position[m.name.index(n)] for n in names)

    def _on_ndt(self, m) -> None:
        p = self._xy(m)
        if p is not None:
            t = self._seconds(m.header.stamp)
            if not self.ndt or t > self.ndt[-1][0]:    # a pose re-sent for a repeated first scan counts once
                self.ndt.append((t, *p))

    def _on_status(self, m) -> None:
        if m.status:
            values = {kv.key: kv.value for kv in m.status[0].values}
            values["t"] = self._seconds(m.header.stamp)
            values["message"] = m.status[0].message
            self.status.append(values)

    def _on_diagnostics(self, m) -> None:
        """The simulator's entry on /diagnostics (sim time, real-time factor, lockstep timeouts);
        every node's latest status is kept for the run's log."""
        for st in m.status:
            values = {kv.key: kv.value for kv in st.values}
            self.diagnostics[st.name] = {"level": int.from_bytes(st.level, "little"), "message": st.message, **values}
            if st.name.endswith("sim_bridge: simulation"):
                self.sim_status = values

    def _on_markers(self, m) -> None:
        obs = self._obstacles_from(m)
        if obs is not None:
            self.markers.append(obs)
        moving = self._moving_from(m)
        if moving is not None and len(moving) and m.markers:
            self.moving_markers.append((self._seconds(m.markers[0].header.stamp), moving))

    def withhold(self, topics, stamps) -> None:
        """Announce on lockstep/withheld that no message of ``topics`` stamped ``stamps`` [s] will come."""
        for t in stamps:
            for topic in topics:
                self._withheld.publish(topic, self._stamp_of(float(t)))

    def resume(self, at: float) -> None:
        """Let the simulation go on from its hold at ``at``."""
        self._resume.publish(self._header(stamp=self._stamp_of(at)))

    def spin(self, seconds: float) -> None:
        self.executor.spin_once(timeout_sec=seconds)
        if self._gt_sub is None and (all(sub.get_publisher_count() for sub in self._outputs)
                                     or time.monotonic() - self._made > OUTPUTS_WAIT):
            # the simulator starts now: the first scan's pose and the first command were otherwise
            # heard, or not, with the speed of discovery, and the metrics changed with it
            self._gt_sub = self.node.create_subscription(self._gt_type, "/ground_truth/pose", self._on_gt,
                                                         MONITOR_DEPTH)

    def end_tick(self) -> float:
        """Sim time of the planner's tick that ended the mission (goal reached or failed); inf while running."""
        ended = [s["t"] for s in self.status if s.get("mission") == "goal_reached"
                 or str(s.get("mission", "")).startswith("failed")]
        return min(ended) if ended else math.inf

    def final_mission(self) -> str:
        """The mission's text at the tick that ended it (what the planner says after that depends on how
        long this monitor stayed: a pose gone stale after the goal), else the latest."""
        t = self.end_tick()
        return next((s["mission"] for s in self.status if s.get("t") == t and "mission" in s), self.mission)

    def wait_for_end_state(self, timeout: float = 10.0) -> None:
        """Spin until the ground truth one control period after the ending tick has arrived (the last
        state of the run's log) and, once the localizer has spoken, its pose of the last scan at or
        before that tick (the planner's tick waited for it, but its status may reach this monitor
        first), so the log and the localization error end at the same tick however fast this monitor
        noticed."""
        deadline = time.monotonic() + timeout
        while math.isinf(self.end_tick()) and time.monotonic() < deadline:   # the status of that tick
            self.spin(0.01)
        if math.isinf(self.end_tick()):
            return
        key = self._key(self.end_tick() + self.scenario.settings.period)
        while (not self.gt or max(self.gt) < key) and time.monotonic() < deadline:
            self.spin(0.01)
        scan = self._last_scan_at(self.end_tick())
        while self.ndt and self.ndt[-1][0] < scan - 1e-6 and time.monotonic() < deadline:
            self.spin(0.01)

    @staticmethod
    def _last_scan_at(t: float) -> float:
        """Stamp of the last scan at or before ``t`` (inf while the mission runs)."""
        if not math.isfinite(t):
            return t
        period = 1.0 / _lidar_rate()
        return math.floor(t / period + 1e-6) * period

    # -- metrics ----------------------------------------------------------------------------
    def run_log(self) -> RunLog:
        """Ground truth sampled at the control ticks, in the headless RunLog shape."""
        sc = self.scenario
        log = RunLog()
        # up to the tick that ended the mission: the stop commands after it, until this monitor noticed
        # the end, depend on how fast it noticed, not on the run
        t_end = self.end_tick()
        cmds = [c for c in sorted(self.cmds) if c[0] <= t_end + 1e-6]
        status_by_t = {self._key(s["t"]): s for s in self.status}
        gt_keys = sorted(self.gt)
        if not gt_keys:
            log.state.append(sc.start.copy())
            return log

        def state_at(key: int) -> np.ndarray:
            i = min(np.searchsorted(gt_keys, key), len(gt_keys) - 1)
            k = gt_keys[i]
            x, y, yaw = self.gt[k]
            return np.array([x, y, yaw, *self._hitches_at(k)])

        log.state.append(state_at(gt_keys[0]))
        dt = sc.settings.period
        # every control tick from the first command to the last (a lockstep run has one each period): a
        # command this monitor did not hear (its subscription matched late) leaves a NaN control, not a gap
        by_tick = {int(round(t / dt)): (v, steer) for t, v, steer in cmds}
        first = 0 if self.lockstep else min(by_tick, default=0)     # in lockstep the first command is at t = 0
        ticks = range(first, max(by_tick) + 1) if by_tick else range(0)
        for k in ticks:
            t = k * dt
            key = self._key(t + dt)
            if key > gt_keys[-1]:
                break
            state = state_at(key)
            log.t.append(t + dt)
            log.state.append(state)
            log.control.append(np.array(by_tick.get(k, (math.nan, math.nan)), dtype=float))
            st = status_by_t.get(self._key(t), {})
            log.solve_time_s.append(float(st.get("solve_time_ms", "nan")) / 1e3)
            log.solver_ok.append(st.get("mode") == "track")
            log.status.append(st.get("solver_status", st.get("message", "")))
            log.clearance.append(true_clearance(sc, state, t + dt))
        return log

    def _hitches_at(self, key: int) -> tuple[float, ...]:
        """Every hitch angle at the joint_states nearest ``key`` (straight before the first)."""
        if key in self.hitch:
            return self.hitch[key]
        if not self.hitch:
            return (0.0,) * self.scenario.vehicle.n_trailers
        return self.hitch[min(self.hitch, key=lambda h: abs(h - key))]

    def localization(self) -> tuple[float | None, float | None, int]:
        errs = []
        t_end = self._last_scan_at(self.end_tick())
        for t, x, y, _ in self.ndt:
            if t > t_end + 1e-6:      # after the run's last tick: as many as this monitor stayed for
                continue
            truth = self.gt.get(self._key(t))
            if truth is not None and self.scenario.vehicle.n_trailers > 1:
                # ndt_pose is the first trailer's axle, the ground truth the last one's: the truth moved there
                truth = self.scenario.vehicle.axle_poses([*truth, *self._hitches_at(self._key(t))])[1]
            if truth is not None:
                errs.append(math.hypot(x - truth[0], y - truth[1]))
        if not errs:
            return None, None, 0
        e = np.array(errs)
        return float(np.sqrt(np.mean(e ** 2))), float(e.max()), len(e)

    def moving_tracking(self) -> dict:
        """How perception tracked the scenario's moving obstacles: how many were ever reported moving
        (a moving track within 1 m of the true centre), and the median / max error of the reported
        centre [m] and velocity [m/s] against the truth at the marker's stamp."""
        movers = self.scenario.movers
        if not movers:
            return {}
        seen: set[int] = set()
        pos_err, vel_err = [], []
        for t, rows in self.moving_markers:
            truth = np.array([m.row(t) for m in movers])
            for x, y, _, vx, vy in rows:
                d = np.hypot(truth[:, 0] - x, truth[:, 1] - y)
                j = int(np.argmin(d))
                if d[j] < 1.0:
                    seen.add(j)
                    pos_err.append(float(d[j]))
                    vel_err.append(float(np.hypot(truth[j, 3] - vx, truth[j, 4] - vy)))
        stat = lambda e, f: float(f(e)) if e else None  # noqa: E731
        return {"moving_tracked": len(seen), "moving_total": len(movers),
                "moving_position_error_m": {"median": stat(pos_err, np.median), "max": stat(pos_err, np.max)},
                "moving_velocity_error_m_s": {"median": stat(vel_err, np.median), "max": stat(vel_err, np.max)}}

    def obstacles_detected(self) -> int:
        truth = self.scenario.obstacles
        seen: set[int] = set()
        if len(truth) == 0:
            return 0
        for obs in self.markers:
            for o in obs:
                d = np.hypot(truth[:, 0] - o[0], truth[:, 1] - o[1]) if len(truth) else np.array([np.inf])
                j = int(np.argmin(d))
                if d[j] < truth[j, 2]:
                    seen.add(j)
        return len(seen)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def status_maneuver(status: list[dict]) -> dict:
    """A point-to-point mission's manoeuvre as the planner's status told it: the segments' directions
    (of the last one planned), each segment driven in order, the first planning's time."""
    planned = [s for s in status if "maneuver" in s]
    if not planned:
        return {}
    driven: list[str] = []
    for s in status:
        if "segment" in s and s.get("mode") in ("track", "fallback", "recover", "reapproach"):
            seen = f"{s['segment']} {s['direction']}"
            if not driven or driven[-1] != seen:
                driven.append(seen)
    return {"segment_directions": planned[-1]["maneuver"].split(","), "segments_driven": driven,
            "maneuver_time_s": float(planned[0]["maneuver_time_s"]), "maneuvers": int(planned[-1]["maneuvers"])}


def put_param(tree: dict, name: str, value) -> None:
    """Set the dotted parameter ``name`` in a node's parameter mapping, nested (``planner.horizon``
    as ``planner: {horizon: ...}``), in place of any spelling of it already there: a parameter file
    that holds one parameter both nested and flat gives the node the nested value."""
    parts = name.split(".")

    def drop(t: dict, rest: list[str]) -> None:
        for i in range(1, len(rest) + 1):
            key = ".".join(rest[:i])
            if i == len(rest):
                t.pop(key, None)
            elif isinstance(t.get(key), dict):
                drop(t[key], rest[i:])

    drop(tree, parts)
    for p in parts[:-1]:
        if not isinstance(tree.get(p), dict):
            tree[p] = {}
        tree = tree[p]
    tree[parts[-1]] = value


def _write_params(out: Path, scenario: Scenario, args, faults=(), holds=None) -> dict[str, list[Path]]:
    pdir = out / "params"
    pdir.mkdir(parents=True, exist_ok=True)
    csv = None
    if scenario.path is not None:
        csv = pdir / "waypoints.csv"
        pts = scenario.path.points[::max(1, len(scenario.path.points) // 400)]
        if not np.allclose(pts[-1], scenario.path.points[-1]):
            pts = np.vstack([pts, scenario.path.points[-1]])
        csv.write_text("x,y\n" + "".join(f"{p[0]:.4f},{p[1]:.4f}\n" for p in pts))
    params = stack_parameters(scenario, known_obstacles=args.known_obstacles, realtime=args.realtime, gui=args.gui,
                              waypoints_file=csv, goal_param=not (getattr(args, "goal_pose", False)
                                                                        or getattr(args, "navigate", False)))
    # the simulator starts once this monitor (and the recorder) hear its ground truth: the run's first
    # poses were otherwise lost, or not, with the speed of discovery
    params["sim_bridge"]["startup_subscribers"] = 1 + int(bool(args.record) and "/ground_truth/pose" in DEFAULT_RECORD)
    if args.record and not any(f.kind == "drop_points" for f in faults):   # localizer, perception, recorder
        params["sim_bridge"]["startup_scan_subscribers"] = 3
    params["lifecycle_manager"] = {}
    if holds:       # kill_holds
        params["sim_bridge"]["hold_at"] = sorted(holds)
    for node, name, value in getattr(args, "set", ()):
        put_param(params[node], name, value)
    files = {}
    for node, values in params.items():
        run_file = pdir / f"{node}.yaml"
        run_file.write_text(yaml.safe_dump({f"/**/{node}": {"ros__parameters": values}}, sort_keys=False))
        files[node] = node_param_files(node, run_file) + ([args.overrides] if getattr(args, "overrides", None) else [])
    return files


def check_params_file(path: Path, where: str) -> Path:
    """``path`` resolved, once it reads as a ROS params file: a mapping of node keys, each with a
    ``ros__parameters`` mapping (:class:`ConfigError` naming what is wrong)."""
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{where}: cannot read {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where}: {path} is not YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(data, dict) or not data or not all(
            isinstance(v, dict) and isinstance(v.get("ros__parameters"), dict) for v in data.values()):
        raise ConfigError(f"{where}: {path} is not a ROS params file (node keys such as /** or /**/nmpc_planner, "
                          f"each with a ros__parameters mapping)")
    return path.resolve()


def parse_set(text: str) -> tuple[str, str, object]:
    """``NODE:PARAM=VALUE`` of ``--set``: a parameter of one node of the simulated stack that its
    shipped parameter files declare, the value as YAML (``0.4``, ``true``, ``[1, 2]``)."""
    node, _, rest = text.partition(":")
    name, eq, value = rest.partition("=")
    nodes = [n.executable for n in stack_nodes("sim")]
    if not (node and name and eq):
        raise ConfigError(f"--set: expected NODE:PARAM=VALUE, got {text!r}")
    if node not in nodes:
        close = difflib.get_close_matches(node, nodes, n=1)
        raise ConfigError(f"--set: unknown node {node!r}" + (f" (did you mean '{close[0]}'?)" if close else
                                                             f" (one of {', '.join(nodes)})"))
    from evaluation.docs_tables import param_rows
    known = {name for f in node_param_files(node, None) for name, _, _ in param_rows(f.read_text())}
    if name not in known:
        close = difflib.get_close_matches(name, sorted(known), n=1)
        raise ConfigError(f"--set: {node} has no parameter {name!r} in its parameter files"
                          + (f" (did you mean '{close[0]}'?)" if close else ""))
    try:
        parsed = yaml.safe_load(value)
    except yaml.YAMLError:
        raise ConfigError(f"--set: {node}:{name}: value {value!r} is not YAML") from None
    return node, name, parsed


def _start(name: str, params: Path | Sequence[Path], logs: Path, env: dict, extra: Sequence[str] = (),
           mode: str = "w") -> subprocess.Popen:
    log = open(logs / f"{name}.log", mode)
    files = [params] if isinstance(params, Path) else list(params)
    cmd = [_script(name), "--ros-args", *(a for f in files for a in ("--params-file", str(f))), *extra]
    with open(logs / "commands.txt", "a") as commands:      # what ran, for anyone repeating a node by hand
        if commands.tell() == 0:
            commands.write(f"# the managed nodes start unconfigured for the lifecycle_manager ({' '.join(MANAGED)}); "
                           "without it, a node brings itself up\n")
        commands.write(" ".join(cmd) + "\n")
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)


def _cpu_seconds(procs: dict[str, subprocess.Popen]) -> dict[str, float]:
    """CPU time (user + system) each running process has used so far [s], from /proc (Linux);
    processes that cannot be read are left out."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for name, p in procs.items():
        try:
            fields = Path(f"/proc/{p.pid}/stat").read_text().rsplit(")", 1)[1].split()
            out[name] = (int(fields[11]) + int(fields[12])) / tick    # utime, stime (fields 14, 15)
        except (OSError, IndexError, ValueError):
            pass
    return out


def _stop(procs: dict[str, subprocess.Popen], grace: float = 10.0) -> dict[str, int | None]:
    for p in reversed(list(procs.values())):
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    for p in procs.values():
        while p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
    for p in procs.values():
        if p.poll() is None:
            p.terminate()
            try:
                p.wait(3.0)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    return {name: p.returncode for name, p in procs.items()}


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def bringup_main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-bringup", description=__doc__.splitlines()[0])
    parser.add_argument("scenario", help="scenario YAML")
    parser.add_argument("--out", required=True, help="output folder (metrics.json, plots, logs, bag)")
    parser.add_argument("--record", action="store_true", help="record a rosbag2 (MCAP) into OUT/bag")
    parser.add_argument("--realtime", action="store_true", help="pace the simulation at wall-clock speed")
    parser.add_argument("--gui", action="store_true", help="open the PyBullet GUI")
    parser.add_argument("--known-obstacles", action="store_true",
                        help="give the planner the scenario's obstacles instead of perception's")
    parser.add_argument("--wall-timeout", type=float, default=None, help="abort after this many wall seconds")
    parser.add_argument("--domain-id", type=int, default=None,
                        help="ROS_DOMAIN_ID (default: a free one of 1-199, held by a lock file while the run lasts)")
    parser.add_argument("--no-plots", action="store_true", help="write metrics.json and logs, not the PNG plots")
    parser.add_argument("--goal-pose", action="store_true",
                        help="send the goal on /goal_pose (as RViz's 2D Goal Pose does), not as the planner's goal parameter")
    parser.add_argument("--navigate", action="store_true",
                        help="send the goal as a navigate_to_pose action goal (as a Nav2 client does), again "
                        f"every {NAVIGATE_EVERY:g} s of sim time while the mission runs (as bt_navigator re-sends "
                        "it); metrics.json gets the action's record (acknowledgement times, feedback, result)")
    parser.add_argument("--max-time", type=float, default=None,
                        help="end the mission after this many sim seconds (default: the scenario's max_time)")
    parser.add_argument("--fault", action="append", default=[], help=FAULT_HELP)
    parser.add_argument("--seed", type=int, default=None, help="seed of the faults' random draws (default: the "
                        "scenario's plant.seed); the same seed, the same run")
    parser.add_argument("--set", action="append", default=[], metavar="NODE:PARAM=VALUE",
                        help="a node's parameter for this run, after the shipped files and the scenario's "
                        "(e.g. sim_bridge:lidar.resolution_deg=0.4); repeatable")
    parser.add_argument("--overrides", metavar="FILE", default=None,
                        help="a ROS params file applied last to every node (as the launch files' overrides:=), "
                        "keyed /** or /**/<node>")
    args = parser.parse_args(argv)
    scenario_file = Path(args.scenario).resolve()
    try:
        if args.goal_pose and args.navigate:
            raise ConfigError("--goal-pose, --navigate: the goal goes one way, choose one")
        faults = [parse_fault(f) for f in args.fault]
        for topic in set(RELAYED.values()):
            both = [f.kind for f in faults if RELAYED.get(f.kind) == topic]
            if len(both) > 1:
                raise ConfigError(f"--fault: {', '.join(both)} all disturb {topic}; one fault per topic")
        if args.seed is not None and not 0 <= args.seed < 2**31:
            raise ConfigError(f"--seed: must be within [0, 2**31), got {args.seed}")
        args.set = [parse_set(s) for s in args.set]
        if args.overrides is not None:
            args.overrides = check_params_file(Path(args.overrides), "--overrides")
        scenario = load_scenario(scenario_file)
        if args.max_time is not None:
            if not (math.isfinite(args.max_time) and args.max_time > 0):
                raise ConfigError(f"--max-time: must be a number of seconds > 0, got {args.max_time}")
            scenario = dataclasses.replace(scenario, max_time=args.max_time)
        for name in tuple(n.executable for n in stack_nodes("sim")) + ("tt-record", "tt-fault-relay"):
            _script(name)
    except ConfigError as exc:
        print(f"tt-bringup: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    logs = out / "logs"
    logs.mkdir(exist_ok=True)
    bag = out / "bag"
    if args.record and bag.exists():
        shutil.rmtree(bag)
    scan_period = 1.0 / _lidar_rate()
    # in lockstep the simulation holds where a node is killed and restarted; in real time it is killed
    # once the sim passes the time and restarted RESTART_AFTER wall seconds later
    holds = {} if args.realtime else kill_holds(faults, scan_period, scenario.settings.period)
    params = _write_params(out, scenario, args, faults, holds)
    env = dict(os.environ)
    if args.domain_id is None:
        from evaluation.domains import reserve_domain
        args.domain_id, _domain_lock = reserve_domain()     # held until this process ends
    env["ROS_DOMAIN_ID"] = str(args.domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    # one BLAS thread per node: with several node processes on a few cores, OpenBLAS's own threads
    # only compete with the other nodes (a (28800, 3) x (3, 3) product took twice the CPU time
    # with two threads, and no less wall time)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "AMENT_PREFIX_PATH")})

    import rclpy
    rclpy.init(args=["tt-bringup"])
    # SIGTERM (a CI timeout, `kill`, systemd) shuts the stack down as Ctrl-C does: the nodes run in
    # sessions of their own, so without this they outlived a terminated bringup
    signal.signal(signal.SIGTERM, _interrupt)
    monitor = Monitor(scenario, lockstep=not args.realtime, navigate=args.navigate)
    procs: dict[str, subprocess.Popen] = {}
    outcome = "timeout"
    wall0 = time.monotonic()
    sim_wall0 = None
    cpu0: dict[str, float] = {}
    try:
        if args.record:
            rec = out / "params" / "tt_record.yaml"
            rec.write_text(yaml.safe_dump({"tt_record": {"ros__parameters": {"output": str(bag),
                                                                           "use_sim_time": True}}}))
            procs["tt-record"] = _start("tt-record", rec, logs, env)
        remaps: dict[str, list[str]] = {}
        kills: dict[str, list] = {}       # real time: node -> [sim time to kill, wall time it was killed or None]
        down: set[str] = set()            # killed, not restarted yet
        restarting: list = []             # (node, its scan answers before, wall time) the hold waits for
        resume_at = None
        for i, f in enumerate(faults):
            if f.kind in KILLED:
                if args.realtime:
                    kills[KILLED[f.kind]] = [f.value, None]
                continue
            topic = RELAYED[f.kind]
            producer = "sim_bridge" if topic == "/points_raw" else "ndt_localizer"
            remaps.setdefault(producer, ["-r", f"{topic}:={topic}/raw"])
            relay = {"topic": topic, "start": f.start, "duration": f.duration, "use_sim_time": True,
                     "seed": fault_seed(args.seed if args.seed is not None else scenario.plant.seed, i),
                     "lockstep": not args.realtime,
                     "drop": f.value if f.kind.startswith("drop") else 0.0,
                     "delay": f.value if f.kind == "delay_pose" else 0.0,
                     "noise": f.value if f.kind == "pose_noise" else 0.0,
                     "stall": f.kind == "stall_localizer"}
            pfile = out / "params" / f"fault_{i}.yaml"
            pfile.write_text(yaml.safe_dump({"/**": {"ros__parameters": relay}}))
            procs[f"fault_{i}"] = _start("tt-fault-relay", pfile, logs, env, ["-r", f"__node:=tt_fault_relay_{i}"])
        # the stack's nodes (tt_common/stack.py), the simulator last: it waits for nobody
        managed = managed_names()
        for name in sorted((n.executable for n in stack_nodes("sim")), key=lambda n: n == "sim_bridge"):
            if name in params:
                procs[name] = _start(name, params[name], logs, env,
                                     [*remaps.get(name, []), *(MANAGED if name in managed else ())])
        print(f"tt-bringup: {len(procs)} processes on ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}; logs in {logs}")
        from evaluation.progress import Progress
        progress = Progress(scenario.max_time, scenario.name, unit=" s sim", stream=sys.stdout, every=10.0)

        def restart(name: str) -> None:
            files = list(params[name])
            if name == "ndt_localizer":       # restarted from its last pose
                last = monitor.ndt[-1] if monitor.ndt else (0.0, *scenario.vehicle.axle_poses(list(scenario.start))[1])
                rfile = out / "params" / "ndt_localizer_restart.yaml"
                rfile.write_text(yaml.safe_dump({"/**/ndt_localizer": {"ros__parameters": {
                    "initial_pose": [float(v) for v in last[1:4]]}}}, sort_keys=False))
                files.append(rfile)
            # without MANAGED: back to active by itself (the lifecycle_manager has done its bring-up)
            procs[name] = _start(name, files, logs, env, remaps.get(name, []), mode="a")
            down.discard(name)
            progress.write(f"tt-bringup: fault: {name} restarted at sim {monitor.sim_time:.1f} s")

        def kill(name: str) -> None:
            procs[name].kill()
            procs[name].wait()
            down.add(name)
            progress.write(f"tt-bringup: fault: {name} killed at sim {monitor.sim_time:.1f} s")

        while True:
            monitor.spin(0.05)
            if args.navigate:
                monitor.send_navigate(NAVIGATE_EVERY)
            if args.goal_pose and not monitor.goal_sent and monitor.send_goal_pose():
                progress.write(f"tt-bringup: goal sent on /goal_pose: ({scenario.goal.x:.2f}, {scenario.goal.y:.2f}, "
                               f"{scenario.goal.yaw:.3f})")
            if monitor.held is not None and monitor.held in holds:
                resume_at = monitor.held
                for name, action, back in holds.pop(resume_at):
                    if action == "kill":
                        kill(name)
                        # what it would have published for the scans until its restart's hold: the new
                        # node answers the last of them, re-sent, after the planner's tick has passed it
                        scans = np.arange(round(resume_at / scan_period), round(back / scan_period)) * scan_period
                        monitor.withhold(KILLED_OUTPUTS[name], scans)
                    else:
                        restarting.append((name, monitor.answers.count.get(name, 0), time.monotonic()))
                        restart(name)
            if resume_at is not None:
                # a restarted node has answered the scan the simulation re-sends while it holds
                restarting = [r for r in restarting if monitor.answers.count.get(r[0], 0) <= r[1]
                              and time.monotonic() - r[2] < RESTART_TIMEOUT]
                if not restarting:
                    monitor.resume(resume_at)
                    resume_at = None
            for name, k in kills.items():
                if k[0] is not None and k[1] is None and monitor.sim_time >= k[0]:
                    kill(name)
                    k[1] = time.monotonic()
                if k[1] is not None and k[0] is not None and time.monotonic() - k[1] > RESTART_AFTER:
                    restart(name)
                    k[0] = None
            if sim_wall0 is None and monitor.sim_time > 0.0:
                sim_wall0 = (time.monotonic(), monitor.sim_time)
                cpu0 = {**_cpu_seconds(procs), "tt-bringup": time.process_time()}
            dead = [n for n, p in procs.items() if p.poll() is not None and n not in down]
            if dead:
                outcome = f"node_died: {', '.join(dead)}"
                for name in dead:        # its last line says why (lifecycle_manager: the node that failed)
                    lines = (logs / f"{name}.log").read_text(errors="replace").strip().splitlines() or [""]
                    progress.write(f"tt-bringup: {name} exited with status {procs[name].returncode}: {lines[-1]}")
                break
            if outcome_kind(monitor.mission) in ("goal", "no_route", "stalled", "solver_failure", "missed"):
                outcome = outcome_kind(monitor.mission)      # the planner's own vocabulary (supervisor)
                monitor.wait_for_end_state()
                break
            if monitor.sim_time >= scenario.max_time:
                outcome = "timeout"
                break
            if args.wall_timeout and time.monotonic() - wall0 > args.wall_timeout:
                outcome = "wall_timeout"
                break
            st = monitor.status[-1] if monitor.status else {}
            # the bar runs to max_time, so its ETA is an upper bound: a mission usually ends sooner
            progress.update(min(monitor.sim_time, scenario.max_time),
                            f"rtf {monitor.sim_status.get('real_time_factor', '-')}, to goal "
                            f"{st.get('distance_to_goal', '-')} m, {st.get('mode', '-')}, {monitor.mission or '-'}")
        progress.close()
    except KeyboardInterrupt:
        outcome = "interrupted"
    finally:
        wall = time.monotonic() - (sim_wall0[0] if sim_wall0 else wall0)
        sim_span = monitor.sim_time - (sim_wall0[1] if sim_wall0 else 0.0)
        for _ in range(10):          # drain what is in flight
            monitor.spin(0.01)
        cpu1 = {**_cpu_seconds(procs), "tt-bringup": time.process_time()}
        codes = _stop(procs)
        log = monitor.run_log()
        metrics = compute_metrics(scenario, log, outcome, int(float(
            monitor.status[-1].get("solver_failures", 0)) if monitor.status else 0))
        rmse, lmax, matched = monitor.localization()
        solve = [float(s["solve_time_ms"]) for s in monitor.status if "solve_time_ms" in s]
        metrics["solve_time_ms"] = _stats_ms(np.array(solve) / 1e3)
        metrics.update({
            "localization_rmse_m": rmse, "localization_max_m": lmax, "localization_samples": matched,
            "obstacles_detected": monitor.obstacles_detected(), "obstacles_total": int(len(scenario.obstacles)),
            **monitor.moving_tracking(),
            "real_time_factor": float(sim_span / wall) if wall > 0 else None,
            "sim_contacts": int(monitor.collisions),
            "missed_deadlines": int(sum(1 for s in solve if s > 1e3 * scenario.settings.period)),
            "stale_ticks": int(monitor.status[-1].get("stale_ticks", 0)) if monitor.status else None,
            # the last status (goal reached, stopped) may carry no solve and so no counters: the largest seen
            "replans": max((int(s["replans"]) for s in monitor.status if "replans" in s), default=0),
            **status_maneuver(monitor.status),
            # CPU per sim second of each process while the sim ran (start-up builds excluded)
            "cpu_s_per_sim_s": {n: round((cpu1[n] - cpu0[n]) / sim_span, 4) for n in cpu1
                                if n in cpu0 and cpu1[n] >= cpu0[n] and sim_span > 0},
            "realtime": bool(args.realtime), "recorded": bool(args.record), "exit_codes": codes,
            "mission": monitor.final_mission(),
            "faults": [dataclasses.asdict(f) for f in faults],
            "diagnostics": monitor.diagnostics,
        })
        if args.navigate:
            deadline = time.monotonic() + 10.0      # the last goal's result, after the mission's end
            while monitor.action["status"] is None and time.monotonic() < deadline:
                monitor.spin(0.05)
            metrics["action"] = monitor.action_summary()
        # the planner's "goal reached" is its belief; success is judged on the ground truth
        within = (metrics["final_position_error_m"] <= scenario.goal.tolerance + 1e-6
                  and metrics["final_yaw_error_rad"] <= scenario.goal.yaw_tolerance + 1e-6)
        metrics["goal_within_tolerance"] = bool(within)
        metrics["success"] = bool(metrics["success"] and metrics["sim_contacts"] == 0 and within
                                  and (not args.navigate or metrics["action"]["status"] == 4))   # SUCCEEDED
        monitor.close()
        rclpy.try_shutdown()
        (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
        if len(log.state) > 1 and not args.no_plots:
            from evaluation.plots import save_plots
            save_plots(scenario, log, out)
    print(json.dumps({k: metrics[k] for k in ("success", "outcome", "final_position_error_m", "path_max_error_m",
                                              "collisions", "max_abs_hitch_rad", "localization_rmse_m",
                                              "real_time_factor")}))
    print(f"tt-bringup: metrics {out / 'metrics.json'}; " + ("" if args.no_plots else f"plots {out}/*.png; ")
          + f"logs {logs}"
          + (f"; bag {bag}" if args.record else ""))
    if args.record and bag.is_dir():
        size = sum(f.stat().st_size for f in bag.iterdir() if f.is_file())
        sim = metrics.get("sim_time_s") or 0.0
        per_min = f", {size / 1e6 / sim * 60:.0f} MB per sim minute" if sim > 0 else ""
        print(f"tt-bringup: bag {size / 1e6:.1f} MB (MCAP, zstd chunks){per_min}; replay its sensors into a fresh "
              f"localizer and perception with: tt-play {bag} --wait-for ndt_localizer --wait-for perception")
    return 0 if metrics["success"] else 1
