"""What the planner node publishes: the command (``ctrl_raw``, ``twist_raw``), the predicted paths
(``local_path``, ``local_path/tractor``), the mission text (``nmpc/mission``, latched) and its status
(``nmpc/status`` every tick, ``/diagnostics`` once a period)."""

from __future__ import annotations

import math

import numpy as np
from ackermann_msgs.msg import AckermannDriveStamped
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Path
from std_msgs.msg import String

from nmpc_planner.model import tractor_axle
from tt_common.ros.conversions import pose_stamped, stamp_of
from tt_common.ros.diagnostics import Diagnostics
from tt_common.ros.qos import LATCHED


class PlannerOutputs:
    """The publishers of ``node``; ``params``: its :class:`nmpc_planner.ros.planner_params.NodeParams`."""

    def __init__(self, node, params):
        self.node, self.p = node, params
        self.cmd = node.create_publisher(AckermannDriveStamped, "ctrl_raw", 10)
        self.twist = node.create_publisher(TwistStamped, "twist_raw", 10)
        self.local = node.create_publisher(Path, "local_path", 10)
        self.local_tractor = node.create_publisher(Path, "local_path/tractor", 10)
        self.status_pub = node.create_publisher(DiagnosticArray, "nmpc/status", 10)
        self.mission_pub = node.create_publisher(String, "nmpc/mission", LATCHED)
        self.diagnostics = Diagnostics(node, "control", "nmpc")
        self._solve_window: list[float] = []
        self.history: list[tuple[float, float, float]] = []
        """The commands sent, ``(t, speed, steering)`` (the last 100-200)."""

    def mission(self, text: str) -> None:
        self.mission_pub.publish(String(data=text))
        self.node.get_logger().info(f"mission: {text}")

    def send(self, t: float, v: float, steer: float, predicted: np.ndarray | None, settings) -> None:
        """A command, finite and within the limits, and the plan it comes from (if any)."""
        s = settings
        if not (math.isfinite(v) and math.isfinite(steer)):
            v, steer = 0.0, 0.0
        v = max(-s.speed_max, min(s.speed_max, v))
        steer = max(-s.steering_max, min(s.steering_max, steer))
        self.history.append((t, v, steer))
        if len(self.history) > 200:
            del self.history[:100]
        cmd = AckermannDriveStamped()
        cmd.header.stamp = stamp_of(t)
        cmd.header.frame_id = self.p.base_frame
        cmd.drive.speed, cmd.drive.steering_angle = v, steer
        cmd.drive.steering_angle_velocity, cmd.drive.acceleration = s.steer_rate_max, s.accel_max
        self.cmd.publish(cmd)
        tw = TwistStamped()
        tw.header = cmd.header
        tw.twist.linear.x = v
        tw.twist.angular.z = v * math.tan(steer) / self.p.vehicle.tractor_wheelbase
        self.twist.publish(tw)
        if predicted is not None:
            veh, frame = self.p.vehicle, self.p.map_frame
            for pub, pts in ((self.local, predicted[:, :2]),
                             (self.local_tractor, np.array([tractor_axle(x, veh) for x in predicted]))):
                path = Path()
                path.header.frame_id = frame
                path.header.stamp = cmd.header.stamp
                path.poses = [pose_stamped(frame, t + k * s.dt, p[0], p[1], float(predicted[k, 2]))
                              for k, p in enumerate(pts)]
                pub.publish(path)

    def status(self, t: float, mode: str, message: str, values: dict[str, str], out,
               state: np.ndarray | None) -> None:
        """``nmpc/status`` of a tick: ``values`` (the node's counts and the mission's), the step ``out``
        (its solve) and the hitches of ``state``; ``/diagnostics`` summarises them once a period."""
        st = DiagnosticStatus(name="nmpc_planner", hardware_id="nmpc", message=message,
                              level=DiagnosticStatus.OK if mode in ("track", "goal") else DiagnosticStatus.WARN)
        values = {"mode": mode, **values}
        if out is not None:
            values.update({"solver_status": out.result.status, "solve_time_ms": f"{1e3 * out.result.solve_time_s:.2f}",
                           "iterations": str(out.result.iterations), "distance_to_goal": f"{out.pos_err:.3f}",
                           "to_go": f"{out.to_go:.3f}"})
        if state is not None:
            values["hitch"] = f"{state[3]:.4f}"
            for i, value in enumerate(state[4:], start=2):      # the trailers behind the first
                values[f"hitch_{i}"] = f"{value:.4f}"
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray()
        msg.header.stamp = stamp_of(t)
        msg.status = [st]
        self.status_pub.publish(msg)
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
