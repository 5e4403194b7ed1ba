"""The ``perception`` node: ``/points_raw`` -> filtered clouds and tracked obstacles.

Publishes ``/filtered_points`` and ``/points_no_ground`` (PointCloud2, ``velodyne``) and
``/detection/lidar_detector/objects`` (MarkerArray in ``map``: a DELETEALL, then one
CYLINDER per confirmed obstacle track, pose = centre, scale.x = scale.y = diameter,
id = track id, namespace ``obstacles``; a track seen to move is in namespace
``moving_obstacles`` instead, with an ARROW of the same id in ``obstacle_velocity`` whose points
are the centre and the centre plus the velocity times 1 s). Obstacles go on the map with the
lidar pose of ``/ndt/lidar_pose`` matched to the scan by stamp.

Everything that needs no pose (filters, ground removal, clustering) runs when the scan
arrives, while the localizer matches the same scan; the filtered clouds go out then. Only
the circle fits, the tracker and the markers wait for the scan's pose.
"""

from __future__ import annotations

import collections
import math
from typing import Sequence

import numpy as np
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import Marker, MarkerArray

from perception.clustering import ClusterConfig, ObstacleTracker
from tt_common.ros.qos import SCAN_QOS
from perception.ndt import THREADS_DOC, set_threads
from perception.pipeline import PerceptionConfig, PreparedScan, locate_obstacles, prepare_scan
from tt_common.ros.lifecycle import ManagedNode
from tt_common.ros.node import declare, run_node
from tt_common.ros.params import declare_vehicle
from tt_common.ros.diagnostics import OK, WARN, Diagnostics
from tt_common.ros.lockstep import ScanDone
from tt_common.ros.watch import InputWatch
from tt_common.topics import MOVING_NS, OBJECTS_TOPIC, OBSTACLES_NS
from tt_common.ros.conversions import cloud_xyz, pose_matrix, seconds_of, velocity_arrow, xyz_cloud_msg



class Perception(ManagedNode):
    def __init__(self, args: Sequence[str] | None = None, context=None):
        super().__init__("perception", context=context)

    def configure(self) -> None:
        # read once at start-up: every parameter is read-only, so `ros2 param set` is refused, not ignored
        d = lambda *a, **k: declare(self, *a, **k, read_only=True)  # noqa: E731
        vehicle = declare_vehicle(self)
        self.map_frame = d("map_frame", "map", "frame of the lidar pose and of the obstacle markers")
        self.max_points = d("max_points", 500000, "a scan with more points is rejected (bounds the work per "
                            "message; a VLP-16 gives 28,800)", low=1000, high=10000000)
        set_threads(d("threads", 1, THREADS_DOC, low=0, high=256))
        self.config = PerceptionConfig(
            voxel=d("voxel", 0.15, "voxel filter [m]", low=0.0, high=2.0),
            min_range=d("min_range", 1.0, "[m]", low=0.0, high=10.0),
            max_range=d("max_range", 25.0, "obstacles are clustered within this range [m]", low=2.0, high=100.0),
            z_max=d("z_max", 1.0, "ignore points this far above the lidar [m]", low=-1.0, high=10.0),
            ground_method=d("ground.method", "plane", "plane (RANSAC) or height"),
            ground_threshold=d("ground.threshold", 0.25, "[m]", low=0.01, high=2.0),
            sensor_height=vehicle.lidar_height,
            cluster=ClusterConfig(tolerance=d("cluster.tolerance", 0.6, "[m]", low=0.05, high=5.0),
                                  min_points=d("cluster.min_points", 8, "", low=1, high=100000),
                                  max_points=d("cluster.max_points", 20000, "", low=1, high=10000000),
                                  max_diameter=d("cluster.max_diameter", 8.0, "bigger clusters are structures [m]",
                                                 low=0.1, high=100.0)))
        self.tracker = ObstacleTracker(gate=d("track.gate", 1.5, "association gate [m]", low=0.1, high=10.0),
                                       confirm=d("track.confirm", 2, "hits to confirm", low=1, high=100),
                                       max_misses=d("track.max_misses", 5, "misses in range to drop", low=1,
                                                    high=1000),
                                       moving_speed=d("track.moving_speed", 0.3, "a track whose filtered speed "
                                                      "exceeds this is moving [m/s]", low=0.01, high=20.0),
                                       moving_distance=d("track.moving_distance", 1.0, "... once it is this far "
                                                         "from where it was first seen [m]", low=0.0, high=100.0),
                                       accel=d("track.accel", 1.0, "std of a moving obstacle's acceleration in "
                                               "the constant-velocity filter [m/s^2]", low=0.01, high=50.0))
        self.pose_tolerance = d("pose_tolerance", 0.15, "max stamp gap between a scan and its pose [s]", low=0.0,
                                high=1.0)
        self.pub_filtered = self.create_publisher(PointCloud2, "filtered_points", 5)
        self.pub_no_ground = self.create_publisher(PointCloud2, "points_no_ground", 5)
        self.pub_objects = self.create_publisher(MarkerArray, OBJECTS_TOPIC, 10)
        self.scans: collections.deque = collections.deque(maxlen=5)
        self.poses: collections.deque = collections.deque(maxlen=20)
        self.create_subscription(PointCloud2, "points_raw", self._on_scan, SCAN_QOS)
        self.create_subscription(PoseStamped, "ndt/lidar_pose", self._on_pose, 10)
        self.watch = InputWatch(self, timeout=5.0)
        self.watch.expect("points_raw", "is the lidar driver (or sim_bridge) running on this ROS domain?")
        self.watch.expect("ndt/lidar_pose", "is ndt_localizer running and initialised?")
        self.processed = 0
        self.dropped = 0
        self.last_processed = -math.inf
        self.last_markers: MarkerArray | None = None
        self.pub_done = ScanDone(self)
        self.diagnostics = Diagnostics(self, "obstacle detection", "lidar")

    def deactivate(self) -> None:
        self.scans.clear()       # scans waiting for their pose are not processed after a pause

    def _on_scan(self, msg: PointCloud2) -> None:
        self.watch.seen("points_raw")
        t = seconds_of(msg.header.stamp)
        newest = max([self.last_processed] + [s[0] for s in self.scans])
        if t <= newest:
            # the same scan again (a simulator re-sending its first scan while the stack starts up) or an
            # older one: no new information, so the tracks are not updated twice by one measurement
            if t == self.last_processed and self.last_markers is not None:
                self.pub_objects.publish(self.last_markers)
            self._answer(msg.header.stamp, OK, "repeated or out-of-order scan: tracks unchanged", {})
            return
        try:
            xyz = cloud_xyz(msg, self.max_points)
        except ValueError as exc:
            self.get_logger().warn(f"/points_raw rejected: {exc}", throttle_duration_sec=5.0)
            self._answer(msg.header.stamp, WARN, f"scan rejected: {exc}", {})
            return
        prepared = prepare_scan(xyz, self.config)
        # the derived clouds (for RViz, or a bag with --topics) only when something listens: each is
        # a PointCloud2 of some ten thousand points to build and send on every scan
        for pub, cloud in ((self.pub_filtered, prepared.filtered), (self.pub_no_ground, prepared.no_ground)):
            if pub.get_subscription_count() > 0:
                pub.publish(xyz_cloud_msg(cloud, msg.header.frame_id, msg.header.stamp))
        self.scans.append((seconds_of(msg.header.stamp), msg.header.stamp, prepared))
        self._drain()

    def _on_pose(self, msg: PoseStamped) -> None:
        self.watch.seen("ndt/lidar_pose")
        pose = pose_matrix(msg)
        if pose is None or msg.header.frame_id != self.map_frame:
            self.get_logger().warn("lidar pose rejected: non-finite or not in map", throttle_duration_sec=5.0)
            return
        self.poses.append((seconds_of(msg.header.stamp), pose))
        self._drain()

    def _drain(self) -> None:
        """Process each buffered scan once the pose of its stamp (or a close one) has arrived."""
        while self.scans and self.poses:
            t, stamp, prepared = self.scans[0]
            gaps = [abs(pt - t) for pt, _ in self.poses]
            best = int(np.argmin(gaps))
            if gaps[best] > self.pose_tolerance:
                if self.poses[-1][0] > t + self.pose_tolerance:   # its pose will never come
                    self.scans.popleft()
                    self.dropped += 1
                    self._answer(stamp, WARN, "scan dropped: no lidar pose within pose_tolerance", {})
                    continue
                return
            if gaps[best] > 1e-3 and self.poses[-1][0] < t:       # an exact pose may still come
                return
            self.scans.popleft()
            self._process(stamp, prepared, self.poses[best][1])

    def _process(self, stamp, prepared: PreparedScan, pose: np.ndarray) -> None:
        detections, _ = locate_obstacles(prepared, pose, self.config)
        tracks = self.tracker.update(detections, pose[:2, 3], self.config.max_range, time=seconds_of(stamp))
        markers = MarkerArray()
        clear = Marker()
        clear.header.frame_id = self.map_frame
        clear.header.stamp = stamp
        clear.action = Marker.DELETEALL
        markers.markers.append(clear)
        for tr in tracks:
            m = Marker()
            m.header.frame_id = self.map_frame
            m.header.stamp = stamp
            m.ns = MOVING_NS if tr.moving else OBSTACLES_NS
            m.id = int(tr.id)
            m.type = Marker.CYLINDER
            m.action = Marker.ADD
            m.pose.position.x, m.pose.position.y, m.pose.position.z = float(tr.x), float(tr.y), 1.0
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = float(2 * tr.radius)
            m.scale.z = 2.0
            m.color.r, m.color.g, m.color.b, m.color.a = (0.2, 0.5, 0.9, 0.8) if tr.moving else (1.0, 0.5, 0.0, 0.8)
            markers.markers.append(m)
            if tr.moving:
                markers.markers.append(velocity_arrow(m, tr.vx, tr.vy))
        self.pub_objects.publish(markers)
        self.processed += 1
        self.last_processed, self.last_markers = seconds_of(stamp), markers
        self._answer(stamp, OK, "tracking", {"clusters": len(detections), "tracks": len(tracks)})

    def _answer(self, stamp, level, message: str, values: dict) -> None:
        """Answer a scan on lockstep/scan_done (processed, rejected or dropped); health on /diagnostics."""
        self.pub_done.publish(stamp)
        self.diagnostics.update(seconds_of(stamp), level, message,
                                dict(values, processed=self.processed, dropped=self.dropped))


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("perception", lambda args: Perception(args), argv)


if __name__ == "__main__":
    raise SystemExit(main())
