"""The ``ndt_localizer`` node: ``/points_raw`` + a map -> ``/ndt_pose``.

``/ndt_pose`` (PoseStamped, ``map``) is the trailer axle midpoint, the planner's state pose;
``/ndt/lidar_pose`` is the matched 6-DoF lidar (kingpin) pose that perception uses to put
obstacles on the map; ``/diagnostics`` carries fitness, RMSE, latency and the reason of a
rejected match; ``lockstep/scan_done`` answers every scan received (matched or not). A rejected match publishes no pose, so consumers
see the pose go stale rather than a wrong one. ``ndt_pose_with_covariance``
(PoseWithCovarianceStamped, ``map``) is ``base_link`` (the tractor's rear axle) where the match puts
the lidar, with the hitch angle at the scan's stamp and the fixed variances of ``pose_covariance``:
the input an EKF (robot_localization, Autoware's ekf_localizer) fuses with the wheel odometry.
``/ndt/points_aligned`` (PointCloud2, ``map``)
is the matched, filtered scan put on the map by the match, published only while someone
listens.

Frames (REP 105): the localizer owns ``map -> odom``. For each matched scan it publishes on
``/tf``, at the scan's stamp, the transform that puts the wheel odometry's ``base_link``
(``odom``, nav_msgs/Odometry) where the match puts the lidar: ``map_T_odom = map_T_lidar *
lidar_T_base(hitch) * odom_T_base^-1``, with the hitch from ``joint_states`` and ``lidar_T_base``
from the URDF. Without odometry or a hitch angle near the scan's stamp, no transform is sent.
"""

from __future__ import annotations

import collections
import math
from typing import Sequence

import numpy as np
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage
from sensor_msgs.msg import PointCloud2

from tt_common.frames import RobotTree, inverse, planar
from tt_common.resources import package_share
from tt_common.ros.qos import SCAN_QOS
from perception.ndt import THREADS_DOC, NdtConfig, NdtMatcher, load_map, se2, set_threads, trailer_axle_pose
from tt_common.ros.lifecycle import ManagedNode
from tt_common.ros.node import ParamError, declare, run_node
from tt_common.ros.params import declare_vehicle
from tt_common.urdf_gen import vehicle_urdf
from tt_common.ros.diagnostics import OK, WARN, Diagnostics
from tt_common.ros.lockstep import ScanDone
from tt_common.ros.watch import InputWatch
from tt_common.ros.conversions import (cloud_xyz, pose_matrix, pose_of, pose_stamped, pose_xy_yaw, seconds_of,
                                       transform_msg, xyz_cloud_msg)


POSE_COVARIANCE = (0.0225, 0.0225, 0.0225, 0.000625, 0.000625, 0.000625)
"""The default variances of ``ndt_pose_with_covariance`` (x, y, z, roll, pitch, yaw): Autoware
ndt_scan_matcher's fixed output covariance, a setting to tune to the vehicle, not a measurement."""


class NdtLocalizer(ManagedNode):
    def __init__(self, args: Sequence[str] | None = None, context=None):
        super().__init__("ndt_localizer", context=context)

    def configure(self) -> None:
        # read once at start-up: every parameter is read-only, so `ros2 param set` is refused, not ignored
        d = lambda *a, **k: declare(self, *a, **k, read_only=True)  # noqa: E731
        map_file = d("map_file", "", "map .pcd; empty = the package's config/maps/yard.pcd")
        self.vehicle = declare_vehicle(self)
        self.map_frame = d("map_frame", "map", "frame of the map and of the published poses")
        self.max_points = d("max_points", 500000, "a scan with more points is rejected (bounds the work per "
                            "message; a VLP-16 gives 28,800)", low=1000, high=10000000)
        set_threads(d("threads", 1, THREADS_DOC, low=0, high=256))
        initial = d("initial_pose", [0.0], "trailer axle [x, y, yaw] in map; [0.0] = wait for /initialpose")
        cells = d("ndt.cells", [2.0, 1.0], "NDT cell sizes, coarse to fine [m]")
        self.config = NdtConfig(
            scan_voxel=d("ndt.scan_voxel", 0.4, "scan voxel filter [m]", low=0.05, high=5.0),
            cells=tuple(float(c) for c in cells),
            max_iterations=d("ndt.max_iterations", 30, "iterations per pass", low=1, high=500),
            tracking_gap=d("ndt.tracking_gap", 0.15, "while scans match this close in time, only the finest "
                           "cell is used; 0 = always all [s]", low=0.0, high=10.0),
            min_fitness=d("ndt.min_fitness", 0.6, "reject matches below this fitness", low=0.0, high=1.0),
            max_correction=d("ndt.max_correction", 1.0, "reject matches moving the prediction more [m]", low=0.01,
                             high=100.0),
            max_range=d("ndt.max_range", 30.0, "ignore points beyond [m]", low=1.0, high=300.0),
            map_voxel=d("ndt.map_voxel", 0.35, "the map is thinned to one point per voxel for matching; "
                        "0 = as loaded [m]", low=0.0, high=2.0),
            search_xy=d("ndt.search_xy", 2.0, "after an initial pose, the first match searches positions within "
                        "+- this of it; 0 with search_yaw 0 = no search [m]", low=0.0, high=10.0),
            search_yaw=d("ndt.search_yaw", 0.35, "... and headings within +- this [rad]", low=0.0, high=math.pi),
            search_after=d("ndt.search_after", 1.0, "with no match accepted for this long, the next match "
                           "searches around the prediction; 0 = never [s]", low=0.0, high=60.0),
            search_min_fitness=d("ndt.search_min_fitness", 0.8, "a searched pose must fit at least this well",
                                 low=0.0, high=1.0))
        self.odom_frame = d("odom_frame", "odom", "frame of the wheel odometry; map -> odom is published on /tf")
        self.base_frame = d("base_frame", "base_link", "the odometry's child frame (tractor rear axle)")
        self.lidar_frame = d("lidar_frame", "velodyne", "the URDF link the matched pose is of")
        self.hitch_joint = d("hitch_joint", "hitch_joint", "joint_states name of the hitch angle")
        self.publish_tf = d("publish_tf", True, "publish map -> odom on /tf")
        covariance = d("pose_covariance", list(POSE_COVARIANCE), "variances on the diagonal of "
                       "ndt_pose_with_covariance: x, y, z [m^2], roll, pitch, yaw [rad^2]")
        if len(covariance) != 6 or not all(math.isfinite(v) and v > 0 for v in covariance):
            raise ParamError(f"parameter 'pose_covariance': expected 6 positive variances, got {list(covariance)}")
        self.covariance = np.diag(np.asarray(covariance, dtype=float)).ravel()   # row-major 6 x 6
        urdf_file = d("urdf_file", "", "the vehicle's URDF (frames); empty = generated from the vehicle.* parameters")
        try:
            self.tree = RobotTree(open(urdf_file).read() if urdf_file else vehicle_urdf(self.vehicle))
            self.tree.between(self.base_frame, self.lidar_frame, {})
        except (OSError, ValueError, KeyError) as exc:
            raise ParamError(f"parameter 'urdf_file': {urdf_file or 'the URDF of vehicle.*'}: {exc}") from None
        self.lidar_height = d("lidar_height", -1.0, "lidar height for the initial pose; < 0 = vehicle config",
                              low=-1.0, high=10.0)
        if self.lidar_height < 0:
            self.lidar_height = self.vehicle.lidar_height
        path = map_file or str(package_share("config", "maps", "yard.pcd"))
        try:
            the_map = load_map(path)
        except ValueError as exc:
            raise ParamError(f"parameter 'map_file': {exc}") from None
        self.matcher = NdtMatcher(the_map, self.config)
        self.initialised = False
        self._searching_initial = False   # the next search is the initial pose's (for its log line)
        if len(initial) == 3:
            self._initialise(*initial)
        elif len(initial) != 1:
            raise ParamError(f"parameter 'initial_pose': expected [x, y, yaw] or [0.0], got {list(initial)}")
        self.pub_pose = self.create_publisher(PoseStamped, "ndt_pose", 10)
        self.pub_lidar = self.create_publisher(PoseStamped, "ndt/lidar_pose", 10)
        self.pub_base = self.create_publisher(PoseWithCovarianceStamped, "ndt_pose_with_covariance", 10)
        self.base_skipped = 0
        self.pub_done = ScanDone(self)
        self.diagnostics = Diagnostics(self, "localization", "ndt")
        self.pub_aligned = self.create_publisher(PointCloud2, "ndt/points_aligned", 5)
        self.create_subscription(PointCloud2, "points_raw", self._on_scan, SCAN_QOS)
        # taken while inactive too: a start pose sent once (the simulator's, RViz's) is not lost to the bring-up
        self.create_subscription(PoseWithCovarianceStamped, "initialpose", self._on_initialpose, 10, always=True)
        self.pub_tf = self.create_publisher(TFMessage, "/tf", 20)
        self.odom: collections.deque = collections.deque(maxlen=200)     # (t, odom_T_base)
        self.hitch: collections.deque = collections.deque(maxlen=200)    # (t, hitch angle)
        self.create_subscription(Odometry, "odom", self._on_odom, 50)
        self.create_subscription(JointState, "joint_states", self._on_joints, 50)
        self.tf_sent = self.tf_skipped = 0
        self._pending_tf: collections.deque = collections.deque(maxlen=20)   # matched scans awaiting odometry
        self.last_stamp = -math.inf
        self._last_published: tuple | None = None
        self.watch = InputWatch(self, timeout=5.0)
        self.watch.expect("points_raw", "is the lidar driver (or sim_bridge) running on this ROS domain?")
        self.watch.expect("initialpose", "no initial_pose parameter: set one, or send a pose (RViz 2D Pose "
                          "Estimate)", until=lambda: self.initialised)
        self.matched = 0
        self.rejected = 0
        self.get_logger().info(f"map {path}: {len(self.matcher.map.points)} points; "
                               f"{'initialised' if self.initialised else 'waiting for /initialpose'}")

    def release(self) -> None:
        self.matcher = None      # the map, the largest thing the node holds: configure loads it again

    def _initialise(self, x: float, y: float, yaw: float, t: float | None = None) -> None:
        kx, ky = x + self.vehicle.trailer_length * math.cos(yaw), y + self.vehicle.trailer_length * math.sin(yaw)
        self.matcher.initialise(se2(kx, ky, yaw, self.lidar_height), t, search=True)
        self.initialised = True
        self._searching_initial = True

    def _on_initialpose(self, msg: PoseWithCovarianceStamped) -> None:
        self.watch.seen("initialpose")
        ps = PoseStamped(header=msg.header, pose=msg.pose.pose)
        pose = pose_xy_yaw(ps)
        if pose is None or msg.header.frame_id not in (self.map_frame, ""):
            self.get_logger().warn(f"/initialpose rejected: non-finite or frame {msg.header.frame_id!r} != {self.map_frame!r}")
            return
        self._initialise(*pose)
        self.get_logger().info(f"initialised at trailer axle ({pose[0]:.2f}, {pose[1]:.2f}, {pose[2]:.3f})")

    def _on_odom(self, msg: Odometry) -> None:
        m = pose_matrix(msg.pose)
        t = seconds_of(msg.header.stamp)
        if m is not None and (not self.odom or t > self.odom[-1][0]):
            self.odom.append((t, m))
            self._flush_tf()

    def _on_joints(self, msg: JointState) -> None:
        if self.hitch_joint in msg.name and len(msg.position) == len(msg.name):
            value = msg.position[msg.name.index(self.hitch_joint)]
            t = seconds_of(msg.header.stamp)
            if math.isfinite(value) and (not self.hitch or t > self.hitch[-1][0]):
                self.hitch.append((t, float(value)))
                self._flush_tf()

    @staticmethod
    def _bracket(buffer, t: float):
        """(a, b, w): the samples around ``t`` and the weight of b; None when t is outside them."""
        for k in range(len(buffer) - 1, -1, -1):
            if abs(buffer[k][0] - t) < 1e-6:
                return buffer[k][1], buffer[k][1], 0.0
            if buffer[k][0] < t:
                if k + 1 == len(buffer):
                    return None
                (ta, a), (tb, b) = buffer[k], buffer[k + 1]
                return a, b, (t - ta) / (tb - ta)
        return None

    def _hitch_at(self, t: float) -> float | None:
        """The hitch angle interpolated to ``t`` between its samples; None outside them."""
        got = self._bracket(self.hitch, t)
        return None if got is None else (1 - got[2]) * got[0] + got[2] * got[1]

    def _hitch_near(self, t: float, gap: float = 0.1) -> float | None:
        """:meth:`_hitch_at`, else the newest sample if it is at most ``gap`` s older (joint states may
        come just after the scan); None otherwise."""
        h = self._hitch_at(t)
        if h is None and self.hitch and 0.0 <= t - self.hitch[-1][0] <= gap:
            h = self.hitch[-1][1]
        return h

    def _odom_at(self, t: float):
        got = self._bracket(self.odom, t)
        if got is None:
            return None
        a, b, w = got
        if w == 0.0:
            return a
        yaw = lambda m: math.atan2(m[1, 0], m[0, 0])  # noqa: E731   wheel odometry is planar
        dyaw = math.remainder(yaw(b) - yaw(a), 2 * math.pi)
        p = (1 - w) * a[:3, 3] + w * b[:3, 3]
        return planar(p[0], p[1], yaw(a) + w * dyaw, p[2])

    def _flush_tf(self) -> None:
        """Publish map -> odom for matched scans whose odometry and hitch have arrived (interpolated to the
        scan's stamp); a scan whose odometry has not come within 0.5 s of newer scans is skipped."""
        while self._pending_tf:
            stamp, t, map_t_lidar = self._pending_tf[0]
            odom_t_base = self._odom_at(t)
            h = self._hitch_at(t)
            if odom_t_base is None or h is None:
                if self.last_stamp - t > 0.5 or len(self._pending_tf) == self._pending_tf.maxlen:
                    self._pending_tf.popleft()
                    self.tf_skipped += 1
                    continue
                return
            self._pending_tf.popleft()
            base_t_lidar = self.tree.between(self.base_frame, self.lidar_frame, {self.hitch_joint: h})
            map_t_odom = map_t_lidar @ inverse(base_t_lidar) @ inverse(odom_t_base)
            self.pub_tf.publish(TFMessage(transforms=[transform_msg(stamp, self.map_frame, self.odom_frame,
                                                                    map_t_odom)]))
            self.tf_sent += 1

    def _on_scan(self, msg: PointCloud2) -> None:
        self.watch.seen("points_raw")
        t = seconds_of(msg.header.stamp)
        if not self.initialised:
            self._status(msg.header.stamp, WARN, "not initialised: waiting for /initialpose", {})
            return
        if t == self.last_stamp and self._last_published is not None:
            # the same scan again (a sim re-sending its first scan while the stack starts up):
            # answer it again, so a subscriber that missed the first answer gets it
            for pub, msg_out in zip((self.pub_pose, self.pub_lidar), self._last_published):
                pub.publish(msg_out)
            self._status(msg.header.stamp, OK, "repeated scan: last pose re-sent", {})
            return
        if t <= self.last_stamp:
            self.get_logger().warn(f"scan at {t:.3f} s is not newer than {self.last_stamp:.3f} s: skipped",
                                   throttle_duration_sec=5.0)
            self._status(msg.header.stamp, WARN, "scan out of order: skipped", {})
            return
        try:
            scan = cloud_xyz(msg, self.max_points)
        except ValueError as exc:
            self.get_logger().warn(f"/points_raw rejected: {exc}", throttle_duration_sec=5.0)
            self._status(msg.header.stamp, WARN, f"scan rejected: {exc}", {})
            return
        result = self.matcher.match(scan, t)     # the first after initialise: no prediction from t yet
        if not result.ok:
            self.rejected += 1
            self.get_logger().warn(f"match rejected at {t:.2f} s: {result.reason}", throttle_duration_sec=2.0)
        else:
            if result.searched:
                x, y, yaw = trailer_axle_pose(result.transform, self.vehicle.trailer_length)
                gx, gy, gyaw = trailer_axle_pose(result.guess, self.vehicle.trailer_length)
                what = "initial pose" if self._searching_initial else "pose (lost: no match for a while)"
                self.get_logger().info(
                    f"{what} searched: trailer axle at ({x:.2f}, {y:.2f}, {yaw:.3f}), "
                    f"{math.hypot(x - gx, y - gy):.2f} m and {math.remainder(yaw - gyaw, 2 * math.pi):+.3f} rad "
                    f"from the {'given pose' if self._searching_initial else 'prediction'}; "
                    f"fitness {result.fitness:.2f}{result.reason[2:]}")
            self._searching_initial = False
            self.matched += 1
            self.last_stamp = t          # a rejected scan may come again (sim start-up) and be retried
            self._publish_pose(msg.header.stamp, result)
            if self.publish_tf:
                self._pending_tf.append((msg.header.stamp, t, result.transform))
                self._flush_tf()
        self._status(msg.header.stamp, OK if result.ok else WARN, result.reason,
                     {"fitness": f"{result.fitness:.3f}", "rmse": f"{result.rmse:.4f}",
                      "latency_ms": f"{1000 * result.seconds:.1f}", "points": str(result.points),
                      "passes": str(result.passes), "searched": str(result.searched), "tf_sent": str(self.tf_sent),
                      "tf_skipped_no_odometry": str(self.tf_skipped),
                      "pose_with_covariance_skipped_no_hitch": str(self.base_skipped)})

    def _status(self, stamp, level, message: str, values: dict) -> None:
        """Answer a scan on lockstep/scan_done (every scan received, matched or not: the sim's lockstep
        and tt-play wait on it); the health on /diagnostics."""
        self.pub_done.publish(stamp)
        values = dict(values, matched=str(self.matched), rejected=str(self.rejected))
        self.diagnostics.update(seconds_of(stamp), level, message, values)

    def _publish_pose(self, stamp, result) -> None:
        x, y, yaw = trailer_axle_pose(result.transform, self.vehicle.trailer_length)
        pose = pose_stamped(self.map_frame, 0.0, x, y, yaw)
        pose.header.stamp = stamp
        self.pub_pose.publish(pose)
        tr = result.transform
        lidar = PoseStamped(pose=pose_of(tr))
        lidar.header.frame_id = self.map_frame
        lidar.header.stamp = stamp
        self.pub_lidar.publish(lidar)
        self._last_published = (pose, lidar)
        hitch = self._hitch_near(seconds_of(stamp))
        if hitch is None:
            self.base_skipped += 1
        else:   # base_link (the tractor's rear axle) where the match puts the lidar, for EKFs
            base = tr @ inverse(self.tree.between(self.base_frame, self.lidar_frame, {self.hitch_joint: hitch}))
            out = PoseWithCovarianceStamped()
            out.header.frame_id = self.map_frame
            out.header.stamp = stamp
            out.pose.pose = pose_of(base)
            out.pose.covariance = self.covariance
            self.pub_base.publish(out)
        if result.source is not None and self.pub_aligned.get_subscription_count() > 0:
            # the matched scan in map: RViz shows it without a map -> velodyne transform
            aligned = result.source @ tr[:3, :3].T + tr[:3, 3]
            self.pub_aligned.publish(xyz_cloud_msg(aligned, self.map_frame, stamp))


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("ndt_localizer", lambda args: NdtLocalizer(args), argv)


if __name__ == "__main__":
    raise SystemExit(main())
