"""Every topic of the stack: type, frame, rate, QoS, producer, consumers. Pure data.

The recorder records from this table, the integration tests check against it, and the
README's topic table is printed from it (``python -m evaluation.docs_tables``).
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Topic:
    name: str
    type: str
    frame: str
    rate: str
    qos: str
    """``sensor`` (best effort, keep last 5), ``reliable`` (keep last 10) or ``latched``."""
    producer: str
    consumers: str


TOPICS = (
    Topic("/clock", "rosgraph_msgs/msg/Clock", "-", "10 Hz (sim)", "reliable", "sim_bridge", "all nodes"),
    Topic("/points_raw", "sensor_msgs/msg/PointCloud2", "velodyne", "10 Hz", "sensor", "sim_bridge",
          "perception, ndt_localizer"),
    Topic("/imu_raw", "sensor_msgs/msg/Imu", "imu_link", "100 Hz", "sensor", "sim_bridge", "(recorded)"),
    Topic("/joint_states", "sensor_msgs/msg/JointState", "-", "20 Hz", "reliable", "sim_bridge", "nmpc_planner"),
    Topic("/ground_truth/pose", "geometry_msgs/msg/PoseStamped", "map", "20 Hz", "reliable", "sim_bridge",
          "tt-bringup (metrics)"),
    Topic("/ground_truth/tractor_pose", "geometry_msgs/msg/PoseStamped", "map", "20 Hz", "reliable", "sim_bridge",
          "tt-bringup (metrics)"),
    Topic("/sim/collisions", "std_msgs/msg/UInt32", "-", "on change", "latched", "sim_bridge", "tt-bringup"),
    Topic("/odom", "nav_msgs/msg/Odometry", "odom", "20 Hz", "reliable", "sim_bridge", "ndt_localizer, RViz"),
    Topic("/tf", "tf2_msgs/msg/TFMessage", "-", "20 Hz", "reliable", "sim_bridge (odom), ndt_localizer (map), "
          "state_publisher (joints)", "ndt_localizer (hitch), RViz"),
    Topic("/tf_static", "tf2_msgs/msg/TFMessage", "-", "once", "latched", "state_publisher", "RViz"),
    Topic("/robot_description", "std_msgs/msg/String", "-", "once", "latched", "state_publisher", "RViz"),
    Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "-", "1 Hz per node", "reliable", "every node",
          "tt-bringup, rqt_robot_monitor"),
    Topic("/lockstep/scan_done", "std_msgs/msg/Header", "-", "10 Hz", "reliable", "ndt_localizer, perception",
          "sim_bridge, tt-play (lockstep)"),
    Topic("/lockstep/withheld", "std_msgs/msg/Header", "-", "per fault", "reliable", "tt-fault-relay",
          "nmpc_planner, sim_bridge (lockstep)"),
    Topic("/lockstep/held", "std_msgs/msg/Header", "-", "per hold", "latched", "sim_bridge (hold_at)",
          "tt-bringup (kill faults)"),
    Topic("/lockstep/resume", "std_msgs/msg/Header", "-", "per hold", "latched", "tt-bringup (kill faults)",
          "sim_bridge"),
    Topic("/ctrl_raw", "ackermann_msgs/msg/AckermannDriveStamped", "base_link", "5 Hz (1/dt)", "reliable", "nmpc_planner",
          "sim_bridge"),
    Topic("/twist_raw", "geometry_msgs/msg/TwistStamped", "base_link", "5 Hz (1/dt)", "reliable", "nmpc_planner",
          "(ros2_controllers-style consumers)"),
    Topic("/local_path", "nav_msgs/msg/Path", "map", "5 Hz", "reliable", "nmpc_planner", "RViz"),
    Topic("/local_path/tractor", "nav_msgs/msg/Path", "map", "5 Hz", "reliable", "nmpc_planner", "RViz"),
    Topic("/nmpc/status", "diagnostic_msgs/msg/DiagnosticArray", "-", "5 Hz", "reliable", "nmpc_planner",
          "tt-bringup"),
    Topic("/nmpc/mission", "std_msgs/msg/String", "-", "on change", "latched", "nmpc_planner", "tt-bringup"),
    Topic("/global_path", "nav_msgs/msg/Path", "map", "once", "latched", "waypoint_loader", "nmpc_planner"),
    Topic("/goal_pose", "geometry_msgs/msg/PoseStamped", "map", "on demand", "reliable", "RViz / user",
          "nmpc_planner"),
    Topic("/speed_limit", "nav2_msgs/msg/SpeedLimit", "-", "on demand", "reliable", "Nav2 / user",
          "nmpc_planner"),
    Topic("/ndt_pose", "geometry_msgs/msg/PoseStamped", "map", "10 Hz", "reliable", "ndt_localizer",
          "nmpc_planner"),
    Topic("/ndt/lidar_pose", "geometry_msgs/msg/PoseStamped", "map", "10 Hz", "reliable", "ndt_localizer",
          "perception"),
    Topic("/ndt_pose_with_covariance", "geometry_msgs/msg/PoseWithCovarianceStamped", "map", "10 Hz", "reliable",
          "ndt_localizer", "EKFs (robot_localization, Autoware ekf_localizer)"),
    Topic("/ndt/points_aligned", "sensor_msgs/msg/PointCloud2", "map", "10 Hz, while subscribed", "reliable",
          "ndt_localizer", "RViz"),
    Topic("/initialpose", "geometry_msgs/msg/PoseWithCovarianceStamped", "map", "on demand", "reliable",
          "RViz / user; sim_bridge once (its start pose)", "ndt_localizer"),
    Topic("/filtered_points", "sensor_msgs/msg/PointCloud2", "velodyne", "10 Hz, while subscribed", "reliable",
          "perception", "RViz"),
    Topic("/points_no_ground", "sensor_msgs/msg/PointCloud2", "velodyne", "10 Hz, while subscribed", "reliable",
          "perception", "RViz"),
    Topic("/detection/lidar_detector/objects", "visualization_msgs/msg/MarkerArray", "map", "10 Hz", "reliable",
          "perception", "nmpc_planner, RViz"),
)
OBJECTS_TOPIC = "detection/lidar_detector/objects"
"""Obstacle markers of perception, read by the planner (Autoware.ai's topic name), relative like every
topic of the nodes: under ``namespace:=robot1`` it is ``/robot1/detection/lidar_detector/objects``."""
OBSTACLES_NS = "obstacles"
"""Marker namespace of the static obstacle cylinders on ``OBJECTS_TOPIC``."""
MOVING_NS = "moving_obstacles"
"""Marker namespace of the moving obstacle cylinders (a track seen to move)."""
VELOCITY_NS = "obstacle_velocity"
"""Marker namespace of the velocity ARROWs: same id as the moving cylinder, points = [centre, centre +
velocity x 1 s] in the map frame."""
SCAN_DONE_TOPIC = "lockstep/scan_done"
"""A scan consumer's answer, one per scan: the header has the scan's stamp and, as frame_id, the node's
name. The simulator's lockstep and ``tt-play`` wait on it before sending the next scan."""
WITHHELD_TOPIC = "lockstep/withheld"
"""A fault relay's notice, in lockstep, of a message it dropped or holds back (``std_msgs/Header``: the
message's stamp; ``frame_id`` the topic, followed by `` until <sim s>`` when it is held until then)."""
HELD_TOPIC = "lockstep/held"
"""The simulation's hold (``std_msgs/Header``, latched: the hold's sim time), before a scan, for a
kill fault of tt-bringup; it goes on at ``RESUME_TOPIC`` of that time."""
RESUME_TOPIC = "lockstep/resume"
"""tt-bringup's word that the simulation held at the stamp's sim time may go on."""
BY_NAME = {t.name: t for t in TOPICS}
DERIVED_CLOUDS = ("/filtered_points", "/points_no_ground", "/ndt/points_aligned")
DEFAULT_RECORD = tuple(t.name for t in TOPICS if t.name not in DERIVED_CLOUDS)
"""Recorded by default: the raw sensors (``/points_raw``, ``/imu_raw``, ``/joint_states``, ``/odom``),
``/tf``, ``/tf_static`` and every output, so a bag replays through localization and perception;
not the clouds perception and localization derive from ``/points_raw`` (add them with --topics)."""
RAW_SENSORS = ("/clock", "/points_raw", "/imu_raw", "/joint_states", "/odom", "/tf", "/tf_static",
               "/robot_description")
"""What ``tt-play`` publishes by default: the inputs of the perception stack (a vehicle's drivers)."""
