"""The planner node's inputs: the trailer-axle pose, the hitch angles and the obstacle markers, each
checked as it arrives (a bad message is rejected and counted, never stored), and the vehicle's state
at a control tick built from them (stale data said, latency compensated, and in input lockstep the
data of the tick's own time waited for)."""

from __future__ import annotations

import bisect
import collections
import math
import threading

import numpy as np
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from nmpc_planner.mission import COORDINATE_MAX
from nmpc_planner.model import rates_numpy
from tt_common.ros.conversions import moving_from_markers, obstacles_from_markers, pose_xy_yaw, seconds_of
from tt_common.ros.lockstep import Withheld
from tt_common.topics import OBJECTS_TOPIC


class PlannerInputs:
    """Subscribes ``ndt_pose``, ``joint_states`` and the obstacle markers on ``node`` (in
    ``callback_group``); ``reject(key, text)`` is told of each message refused. ``params``: the node's
    :class:`nmpc_planner.ros.planner_params.NodeParams`."""

    def __init__(self, node, params, callback_group, reject):
        self.node, self.p, self._reject = node, params, reject
        self.vehicle = params.vehicle
        self.pose: tuple[float, float, float, float] | None = None   # (t, x, y, yaw)
        self.hitch: tuple[float, np.ndarray] | None = None          # (t, every hitch angle, front to back)
        self.obstacles = params.fixed_obstacles
        self.obstacles_dirty = False
        """New obstacles since the supervisor was last told."""
        self.moving: tuple[float, np.ndarray] = (0.0, np.zeros((0, 5)))
        """(stamp, rows x, y, radius, vx, vy) of the moving obstacles perceived last."""
        self.obstacles_received = not params.perceived
        self.input_timeouts = 0
        self.pose_history: collections.deque = collections.deque(maxlen=20)
        self.obstacle_history: collections.deque = collections.deque(maxlen=20)   # (stamp, static, moving)
        self._tick_pose = None
        self._tick_obstacles_stamp = None
        self._cv = threading.Condition()
        """Notified by the input callbacks: a tick in input lockstep sleeps on it until its inputs are in."""
        node.create_subscription(PoseStamped, "ndt_pose", self.on_pose, 10, callback_group=callback_group)
        node.create_subscription(JointState, "joint_states", self.on_joints, 10, callback_group=callback_group)
        node.create_subscription(MarkerArray, OBJECTS_TOPIC, self.on_obstacles, 10, callback_group=callback_group)
        # in input lockstep, what a fault relay dropped or holds is not waited for (tt-bringup --fault)
        self.withheld = (Withheld(node, callback_group=callback_group, on_notice=self.arrived)
                         if params.input_lockstep > 0 else None)

    # -- the messages (store only) --------------------------------------------------------------
    def on_pose(self, msg: PoseStamped) -> None:
        self.node.watch.seen("ndt_pose")
        pose = pose_xy_yaw(msg)
        t = seconds_of(msg.header.stamp)
        frame = self.p.map_frame
        if msg.header.frame_id != frame:
            self._reject("pose", f"ndt_pose rejected: frame {msg.header.frame_id!r}, expected {frame!r}")
            return
        if pose is None or max(abs(pose[0]), abs(pose[1])) > COORDINATE_MAX:
            self._reject("pose", "ndt_pose rejected: NaN/inf or out-of-range position, or degenerate orientation")
            return
        if self.pose is not None and t < self.pose[0]:
            self._reject("pose", f"ndt_pose rejected: stamp {t:.3f} older than {self.pose[0]:.3f}")
            return
        self.pose = (t, *pose)
        self.pose_history.append(self.pose)
        self.arrived()

    def on_joints(self, msg: JointState) -> None:
        if self.p.hitch_joint not in msg.name:
            return
        self.node.watch.seen("joint_states")
        values = []
        for name in self.p.hitch_names:
            i = msg.name.index(name) if name in msg.name else len(msg.position)
            if i >= len(msg.position) or not math.isfinite(msg.position[i]):
                self._reject("joint_states", f"joint_states rejected: {name} position missing or non-finite")
                return
            values.append(float(msg.position[i]))
        self.hitch = (seconds_of(msg.header.stamp), np.array(values))
        self.arrived()

    def on_obstacles(self, msg: MarkerArray) -> None:
        self.node.watch.seen(OBJECTS_TOPIC)
        frame = self.p.map_frame
        obs = obstacles_from_markers(msg, frame)
        moving = moving_from_markers(msg, frame)
        if obs is None or moving is None:
            self._reject("obstacles", f"obstacle markers rejected: non-finite, bad scale or arrow, or not in {frame!r}")
            return
        if not self.p.perceived:
            return
        stamp = seconds_of(msg.markers[0].header.stamp) if msg.markers else self.newest_obstacles()
        if self.p.input_lockstep > 0:      # the tick picks them by stamp
            self.obstacle_history.append((stamp, np.vstack([self.p.fixed_obstacles, obs]), moving))
            self.arrived()
        else:
            self.obstacles = np.vstack([self.p.fixed_obstacles, obs])
            self.moving = (stamp, moving)
            self.obstacles_dirty = True
        self.obstacles_received = True

    def arrived(self) -> None:
        if self.p.input_lockstep > 0:
            with self._cv:
                self._cv.notify_all()

    def newest_obstacles(self) -> float:
        """Stamp of the newest obstacle set received (input lockstep); -inf before the first."""
        return max((stamp for stamp, *_ in list(self.obstacle_history)), default=-math.inf)

    # -- at a tick ----------------------------------------------------------------------------------
    def wait_for(self, t: float) -> None:
        """Lockstep on the inputs: a tick uses the data stamped up to its time, not whichever of it the
        executor happened to take first, so a lockstep run is the same on any machine. An input that
        has never arrived is not waited for; one that does not come within input_wait is counted. What a
        fault relay announced dropped is not waited for, and one it holds is waited for from its release."""
        p = self.p.input_lockstep
        scan = math.floor(t / p + 1e-6) * p       # the newest scan at or before t
        checks = {}
        if self.hitch is not None:
            checks["hitch"] = lambda: self.hitch[0] >= t - 1e-6
        settled = lambda topics, newest: self.withheld.settled(topics, scan, p, t,  # noqa: E731
                                                               lambda s: newest() >= s - 1e-6)
        if self.pose is not None:
            checks["pose"] = lambda: settled(("ndt_pose", "points_raw"), lambda: self.pose[0])
        if self.p.perceived and self.newest_obstacles() > -math.inf:
            checks["obstacles"] = lambda: settled(("points_raw", OBJECTS_TOPIC.rsplit("/", 1)[-1]),
                                                  self.newest_obstacles)
        # an input that does not come (its producer died) is waited for at every tick: which tick it
        # comes back at is then the same in every run (a tick that skipped it would take it, or not)
        with self._cv:
            arrived = self._cv.wait_for(lambda: all(ok() for ok in checks.values()), self.p.input_wait)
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

    def state_at(self, t: float, history: list[tuple[float, float, float]]) -> tuple[np.ndarray | None, str]:
        """The vehicle's state at ``t`` from the pose and the hitch (``history``: the commands sent, (t, v,
        steer), for the latency compensation), or ``(None, why not)``."""
        pose = self._tick_pose if self.p.input_lockstep > 0 else self.pose
        if pose is None or self.hitch is None:
            return None, "waiting for " + ("ndt_pose" if pose is None else "joint_states")
        age = t - pose[0]
        if age > self.p.pose_timeout:
            return None, f"pose stale ({age:.2f} s)"
        if t - self.hitch[0] > self.p.pose_timeout:
            return None, f"hitch stale ({t - self.hitch[0]:.2f} s)"
        if self.vehicle.n_trailers == 1:
            state = np.array([pose[1], pose[2], pose[3], self.hitch[1][0]])
        else:   # ndt_pose is the axle of the first trailer, the one carrying the lidar
            state = self.vehicle.state_from_first_trailer(pose[1], pose[2], pose[3], self.hitch[1])
        if self.p.compensate and age > 1e-6:
            state = self.propagate(state, pose[0], t, history)
            state[3:] = self.hitch[1]    # the joint encoders are fresher than the scan
        return state, "ok"

    def propagate(self, state: np.ndarray, t0: float, t1: float, history) -> np.ndarray:
        """Integrate the model from t0 to t1 with the commands in effect (Euler, 20 ms steps)."""
        times = [h[0] for h in history]
        t = t0
        while t < t1 - 1e-9:
            i = bisect.bisect_right(times, t + 1e-9) - 1
            u = np.array(history[i][1:]) if i >= 0 else np.zeros(2)
            h = min(0.02, t1 - t)
            state = state + h * rates_numpy(state, u, self.vehicle)
            t += h
        return state
