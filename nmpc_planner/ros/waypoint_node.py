"""The ``waypoint_loader`` node: a waypoint CSV (x, y[, yaw, direction]) -> latched ``/global_path``.

Our stand-in for Autoware's vector map. The path is published once with transient-local
QoS (late subscribers get it) in the ``map_frame`` (default ``map``); its health goes to
``/diagnostics`` once per second (node clock).
"""

from __future__ import annotations

import math
from pathlib import Path as FsPath
from typing import Sequence

import numpy as np
from nav_msgs.msg import Path

from nmpc_planner.path import polyline_lengths, read_waypoint_file
from tt_common.ros.node import LeanNode, ParamError, declare, run_node
from tt_common.ros.diagnostics import OK, Diagnostics
from tt_common.ros.qos import LATCHED
from tt_common.ros.conversions import pose_stamped


class WaypointLoader(LeanNode):
    def __init__(self, args: Sequence[str] | None = None):
        super().__init__("waypoint_loader")
        file = declare(self, "waypoints_file", "", "CSV of x, y[, yaw, direction] rows", read_only=True)
        if not file:
            raise ParamError("parameter 'waypoints_file': required (a CSV path)")
        frame = declare(self, "map_frame", "map", "frame id of the path", read_only=True)
        points = read_waypoint_file(FsPath(file), "parameter 'waypoints_file'")
        self.pub = self.create_publisher(Path, "global_path", LATCHED)
        msg = Path()
        msg.header.frame_id = frame
        d = np.diff(points, axis=0)
        yaw = np.append(np.arctan2(d[:, 1], d[:, 0]), math.atan2(d[-1, 1], d[-1, 0]))
        msg.poses = [pose_stamped(frame, 0.0, p[0], p[1], float(a)) for p, a in zip(points, yaw)]
        self.pub.publish(msg)
        self.get_logger().info(f"{self.pub.topic_name}: {len(points)} waypoints from {file}")
        self.diagnostics = Diagnostics(self, "global path", "waypoints")
        values = {"waypoints": len(points), "file": file, "length_m": f"{polyline_lengths(points)[-1]:.2f}"}
        self.create_timer(1.0, lambda: self.diagnostics.update(
            self.get_clock().now().nanoseconds * 1e-9, OK, "path published",
            dict(values, subscribers=self.pub.get_subscription_count())))


def main(argv: Sequence[str] | None = None) -> int:
    # its diagnostics timer runs on the node's (sim-time) clock: not under the events executor
    return run_node("waypoint_loader", lambda args: WaypointLoader(args), argv, executor="single")


if __name__ == "__main__":
    raise SystemExit(main())
