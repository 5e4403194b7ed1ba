"""Every topic of the stack: type, frame, rate, QoS, producer, consumers. Pure data.

The recorder records from this table, the integration tests check against it, and the
README's topic table is printed from it (``python -m sim_bridge.topics``).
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
    Topic("/sim/status", "diagnostic_msgs/msg/DiagnosticArray", "-", "1 Hz (sim)", "reliable", "sim_bridge",
          "tt-bringup"),
    Topic("/ctrl_raw", "geometry_msgs/msg/TwistStamped", "base_link", "5 Hz (1/dt)", "reliable", "nmpc_planner",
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
    Topic("/ndt_pose", "geometry_msgs/msg/PoseStamped", "map", "10 Hz", "reliable", "ndt_localizer",
          "nmpc_planner"),
    Topic("/ndt/lidar_pose", "geometry_msgs/msg/PoseStamped", "map", "10 Hz", "reliable", "ndt_localizer",
          "perception"),
    Topic("/ndt/status", "diagnostic_msgs/msg/DiagnosticArray", "-", "10 Hz", "reliable", "ndt_localizer",
          "tt-bringup"),
    Topic("/ndt/points_aligned", "sensor_msgs/msg/PointCloud2", "map", "10 Hz, while subscribed", "reliable",
          "ndt_localizer", "RViz"),
    Topic("/initialpose", "geometry_msgs/msg/PoseWithCovarianceStamped", "map", "on demand", "reliable",
          "RViz / user", "ndt_localizer"),
    Topic("/filtered_points", "sensor_msgs/msg/PointCloud2", "velodyne", "10 Hz", "reliable", "perception", "RViz"),
    Topic("/points_no_ground", "sensor_msgs/msg/PointCloud2", "velodyne", "10 Hz", "reliable", "perception",
          "RViz"),
    Topic("/detection/lidar_detector/objects", "visualization_msgs/msg/MarkerArray", "map", "10 Hz", "reliable",
          "perception", "nmpc_planner, RViz"),
)
BY_NAME = {t.name: t for t in TOPICS}
DEFAULT_RECORD = tuple(t.name for t in TOPICS if t.name not in ("/points_raw", "/filtered_points",
                                                                "/points_no_ground", "/ndt/points_aligned"))
"""Recorded by default: everything but the point clouds (about 0.3 MB each); add them with --topics."""


def markdown_table() -> str:
    rows = ["| topic | type | frame | rate | QoS | producer | consumers |", "|---|---|---|---|---|---|---|"]
    rows += [f"| `{t.name}` | `{t.type}` | {t.frame} | {t.rate} | {t.qos} | {t.producer} | {t.consumers} |"
             for t in TOPICS]
    return "\n".join(rows)


def param_rows(yaml_text: str) -> list[tuple[str, str, str]]:
    """(dotted name, default, comment) of a ROS params file, nested keys joined with dots."""
    rows, stack = [], []
    for line in yaml_text.splitlines():
        body, _, comment = line.partition("#")
        if not body.strip() or ":" not in body:
            continue
        indent = len(body) - len(body.lstrip())
        key, _, value = body.strip().partition(":")
        while stack and stack[-1][0] >= indent:
            stack.pop()
        if value.strip() == "":
            stack.append((indent, key))
            continue
        names = [k for _, k in stack if k not in ("ros__parameters",)][1:]   # drop the node name
        rows.append((".".join(names + [key]), value.strip(), comment.strip()))
    return rows


def param_table(yaml_text: str) -> str:
    lines = ["| parameter | default | meaning |", "|---|---|---|"]
    bar = "\\|"
    lines += [f"| `{n}` | `{v}` | {c.replace('|', bar)} |" for n, v, c in param_rows(yaml_text)]
    return "\n".join(lines)


def readme_tables(config_dir) -> str:
    """The topic table and one parameter table per node, as the README shows them."""
    from pathlib import Path
    parts = ["### Topics", "", markdown_table(), ""]
    for node in ("sim_bridge", "ndt_localizer", "perception", "nmpc_planner", "waypoint_loader"):
        text = (Path(config_dir) / f"{node}.yaml").read_text()
        parts += [f"### `{node}` parameters (`config/{node}.yaml`)", "", param_table(text), ""]
    return "\n".join(parts).rstrip() + "\n"


if __name__ == "__main__":
    from nmpc_planner.vehicle import package_share
    print(readme_tables(package_share("config")), end="")
