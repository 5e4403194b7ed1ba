"""NumPy <-> ROS 2 message conversions shared by every node (poses, clouds, obstacle markers, stamps)."""

from __future__ import annotations

import array
import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, TransformStamped
from sensor_msgs.msg import PointCloud2, PointField
from visualization_msgs.msg import Marker, MarkerArray

from tt_common.frames import matrix_of, quaternion_of
from tt_common.points import POINT_DTYPE
from tt_common.topics import MOVING_NS, VELOCITY_NS


_NP_TO_FIELD = {np.dtype("<f4"): PointField.FLOAT32, np.dtype("<f8"): PointField.FLOAT64,
                np.dtype("<u2"): PointField.UINT16, np.dtype("<u1"): PointField.UINT8,
                np.dtype("<i4"): PointField.INT32, np.dtype("<u4"): PointField.UINT32}
_FIELD_TO_NP = {v: k for k, v in _NP_TO_FIELD.items()}


def stamp_of(seconds: float) -> Time:
    ns = int(round(seconds * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def seconds_of(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def quat_from_yaw(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def yaw_from_quat(q: Quaternion) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def pose_stamped(frame: str, t: float, x: float, y: float, yaw: float, z: float = 0.0) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.header.stamp = stamp_of(t)
    msg.pose = Pose()
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(x), float(y), float(z)
    msg.pose.orientation = quat_from_yaw(yaw)
    return msg


def pose_xy_yaw(msg: PoseStamped) -> tuple[float, float, float] | None:
    """(x, y, yaw) of a pose, or None when any value is NaN/inf or the quaternion is degenerate."""
    p, q = msg.pose.position, msg.pose.orientation
    values = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        return None
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)     # inf when a component is huge
    if not math.isfinite(norm) or norm < 1e-3:
        return None
    unit = Quaternion(x=q.x / norm, y=q.y / norm, z=q.z / norm, w=q.w / norm)
    yaw = yaw_from_quat(unit)
    return (p.x, p.y, yaw) if math.isfinite(yaw) else None


def cloud_msg(points: np.ndarray, frame: str, t: float) -> PointCloud2:
    """Structured array -> PointCloud2 (dense, little endian), like a Velodyne driver's."""
    msg = PointCloud2()
    msg.header.frame_id = frame
    msg.header.stamp = stamp_of(t)
    msg.height = 1
    msg.width = len(points)
    dtype = points.dtype
    msg.fields = [PointField(name=name, offset=dtype.fields[name][1], datatype=_NP_TO_FIELD[dtype.fields[name][0]],
                             count=1) for name in dtype.names if name != "pad"]
    msg.is_bigendian = False
    msg.point_step = dtype.itemsize
    msg.row_step = dtype.itemsize * len(points)
    msg.is_dense = True
    buf = array.array("B")
    buf.frombytes(np.ascontiguousarray(points).tobytes())
    msg.data = buf
    return msg


def cloud_xyz(msg: PointCloud2, max_points: int | None = None) -> np.ndarray:
    """(n, 3) float64 x, y, z of a PointCloud2 with float32 x/y/z fields; non-finite rows dropped.

    Raises ValueError on a cloud without x/y/z float fields, with fields outside its points, with an
    inconsistent size, big-endian, or with more than ``max_points`` points (which bounds the work a
    message can cost).
    """
    fields = {f.name: f for f in msg.fields}
    for name in ("x", "y", "z"):
        if name not in fields or fields[name].datatype != PointField.FLOAT32:
            raise ValueError(f"point cloud has no float32 field {name!r}")
        if fields[name].offset + 4 > msg.point_step:
            raise ValueError(f"point cloud field {name!r} at offset {fields[name].offset} lies outside its "
                             f"{msg.point_step}-byte points")
    if msg.is_bigendian:
        raise ValueError("point cloud is big-endian")
    n = msg.width * msg.height
    if max_points is not None and n > max_points:
        raise ValueError(f"point cloud has {n} points, more than max_points {max_points}")
    if msg.point_step <= 0 or len(msg.data) < n * msg.point_step:
        raise ValueError(f"point cloud data holds {len(msg.data)} bytes, fewer than {n} x {msg.point_step}")
    dtype = np.dtype({"names": ["x", "y", "z"], "formats": ["<f4"] * 3,
                      "offsets": [fields[k].offset for k in ("x", "y", "z")], "itemsize": msg.point_step})
    try:   # rclpy hands uint8[] over as array.array: read it in place
        data = np.frombuffer(msg.data, dtype=np.uint8, count=n * msg.point_step)
    except TypeError:
        data = np.asarray(msg.data[:n * msg.point_step], dtype=np.uint8)
    raw = data.view(dtype) if n else np.zeros(0, dtype=dtype)
    finite = np.isfinite(raw["x"]) & np.isfinite(raw["y"]) & np.isfinite(raw["z"])
    return np.stack([raw["x"][finite], raw["y"][finite], raw["z"][finite]], axis=1).astype(float)


def xyz_cloud_msg(xyz: np.ndarray, frame: str, stamp: Time) -> PointCloud2:
    pts = np.zeros(len(xyz), dtype=POINT_DTYPE)
    pts["x"], pts["y"], pts["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    msg = cloud_msg(pts, frame, 0.0)
    msg.header.stamp = stamp
    return msg


def obstacles_from_markers(msg: MarkerArray, frame: str = "map") -> np.ndarray | None:
    """(K, 3) x, y, radius of the static CYLINDER markers in ``frame`` (every namespace but
    ``moving_obstacles``); None when the array is malformed."""
    rows = []
    for m in msg.markers:
        if m.action != Marker.ADD or m.type != Marker.CYLINDER or m.ns == MOVING_NS:
            continue
        row = _cylinder_row(m, frame)
        if row is None:
            return None
        rows.append(row)
    return np.array(rows, dtype=float).reshape(-1, 3)


def _cylinder_row(m: Marker, frame: str) -> list[float] | None:
    if m.header.frame_id != frame:
        return None
    vals = (m.pose.position.x, m.pose.position.y, m.scale.x, m.scale.y)
    if not all(math.isfinite(v) for v in vals) or m.scale.x <= 0:
        return None
    return [m.pose.position.x, m.pose.position.y, 0.5 * max(m.scale.x, m.scale.y)]


def moving_from_markers(msg: MarkerArray, frame: str = "map") -> np.ndarray | None:
    """(K, 5) x, y, radius, vx, vy of the ``moving_obstacles`` CYLINDERs, each with the velocity of the
    ``obstacle_velocity`` ARROW of the same id (zero without one); None when the array is malformed
    (a bad cylinder, or an arrow that is not finite or not two points in ``frame``)."""
    arrows: dict[int, tuple[float, float]] = {}
    for m in msg.markers:
        if m.action == Marker.ADD and m.type == Marker.ARROW and m.ns == VELOCITY_NS:
            if m.header.frame_id != frame or len(m.points) != 2:
                return None
            a, b = m.points
            v = (b.x - a.x, b.y - a.y)
            if not all(math.isfinite(c) for c in (a.x, a.y, b.x, b.y)):
                return None
            arrows[m.id] = v
    rows = []
    for m in msg.markers:
        if m.action != Marker.ADD or m.type != Marker.CYLINDER or m.ns != MOVING_NS:
            continue
        row = _cylinder_row(m, frame)
        if row is None:
            return None
        rows.append(row + list(arrows.get(m.id, (0.0, 0.0))))
    return np.array(rows, dtype=float).reshape(-1, 5)


def velocity_arrow(cylinder: Marker, vx: float, vy: float) -> Marker:
    """The ``obstacle_velocity`` ARROW of a moving obstacle's ``cylinder``: from its centre to where it
    will be in 1 s."""
    a = Marker()
    a.header = cylinder.header
    a.ns, a.id, a.type, a.action = VELOCITY_NS, cylinder.id, Marker.ARROW, Marker.ADD
    p = cylinder.pose.position
    a.points = [Point(x=float(p.x), y=float(p.y), z=float(p.z)),
                Point(x=float(p.x + vx), y=float(p.y + vy), z=float(p.z))]
    a.pose.orientation.w = 1.0
    a.scale.x, a.scale.y, a.scale.z = 0.1, 0.2, 0.2      # shaft and head diameter, head length
    a.color.r, a.color.g, a.color.b, a.color.a = 0.2, 0.5, 0.9, 1.0
    return a


def transform_msg(stamp, parent: str, child: str, m: np.ndarray):
    """A geometry_msgs/TransformStamped of the 4x4 transform ``m`` (child's frame in parent's)."""
    tf = TransformStamped(child_frame_id=child)
    tf.header.stamp = stamp
    tf.header.frame_id = parent
    tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z = (float(v) for v in m[:3, 3])
    q = tf.transform.rotation
    q.x, q.y, q.z, q.w = quaternion_of(m[:3, :3])
    return tf


def pose_of(m: np.ndarray) -> Pose:
    """The geometry_msgs/Pose of the 4x4 transform ``m`` (the inverse of :func:`pose_matrix`)."""
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in m[:3, 3])
    q = pose.orientation
    q.x, q.y, q.z, q.w = quaternion_of(m[:3, :3])
    return pose


def pose_matrix(msg: PoseStamped) -> np.ndarray | None:
    """The 4x4 transform of a pose (quaternion normalised), or None when it is not finite or zero."""
    p, q = msg.pose.position, msg.pose.orientation
    try:
        m = matrix_of((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
    except ValueError:
        return None
    return m if np.all(np.isfinite(m)) else None
