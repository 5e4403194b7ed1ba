"""The package's data and documents: docs generated from the code, package data (imports: test_layering)."""

import xml.etree.ElementTree as ET

from conftest import ROOT
from tt_common.topics import TOPICS
from evaluation.docs_tables import interface_tables

def test_interface_topic_and_parameter_tables_are_current():
    doc = (ROOT / "docs" / "interfaces.md").read_text()
    assert interface_tables(ROOT / "config").rstrip() in doc, "run: python -m evaluation.docs_tables, paste into docs/interfaces.md"


def test_topic_types_exist_and_package_xml_depends_on_their_packages():
    from evaluation.recorder import get_message
    deps = {e.text for e in ET.parse(ROOT / "package.xml").getroot() if e.tag in ("exec_depend", "depend")}
    for t in TOPICS:
        get_message(t.type)
        assert t.type.split("/")[0] in deps, t.type


def test_setup_cfg_puts_scripts_where_ros2_run_looks():
    cfg = (ROOT / "setup.cfg").read_text()
    assert "script_dir=$base/lib/tractor_trailer_nmpc" in cfg.replace(" ", "")
    assert (ROOT / "resource" / "tractor_trailer_nmpc").is_file()


def test_shipped_yard_loop_waypoints_are_the_generated_lane_loop():
    import numpy as np

    from nmpc_planner.path import read_waypoint_file
    from evaluation.perception_eval import lane_waypoints
    shipped = read_waypoint_file(ROOT / "config" / "waypoints" / "yard_loop.csv", "yard_loop.csv")
    generated = lane_waypoints()
    assert shipped.shape[0] == generated.shape[0]
    assert np.abs(shipped[:, :2] - generated).max() < 1e-3   # written with 3 decimals


RVIZ_TYPES = {"rviz_default_plugins/MarkerArray": "visualization_msgs/msg/MarkerArray",
              "rviz_default_plugins/Path": "nav_msgs/msg/Path",
              "rviz_default_plugins/Pose": "geometry_msgs/msg/PoseStamped",
              "rviz_default_plugins/PoseWithCovariance": "geometry_msgs/msg/PoseWithCovarianceStamped",
              "rviz_default_plugins/PointCloud2": "sensor_msgs/msg/PointCloud2",
              "rviz_default_plugins/SetGoal": "geometry_msgs/msg/PoseStamped",
              "rviz_default_plugins/SetInitialPose": "geometry_msgs/msg/PoseWithCovarianceStamped",
              "rviz_default_plugins/Odometry": "nav_msgs/msg/Odometry",
              "rviz_default_plugins/RobotModel": "std_msgs/msg/String"}
"""The message type each RViz2 display or tool of ours subscribes or publishes."""


def test_rviz_config_matches_the_topic_table():
    # no rviz2 here: check what RViz would need, against the one topic table
    import yaml

    from tt_common.topics import BY_NAME
    rviz = yaml.safe_load((ROOT / "config" / "tractor_trailer.rviz").read_text())
    manager = rviz["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "map"
    shown = set()
    for item in manager["Displays"] + manager["Tools"]:
        if item["Class"] == "rviz_default_plugins/TF":      # reads /tf and /tf_static through tf2
            shown |= {"/tf", "/tf_static"}
            continue
        topic = item.get("Topic", item.get("Description Topic"))
        if topic is None:
            continue
        name = topic["Value"]
        assert name in BY_NAME, f"{name} is not a topic of the stack"
        assert RVIZ_TYPES[item["Class"]] == BY_NAME[name].type, (item["Class"], name)
        qos = BY_NAME[name].qos
        # a reliable subscriber gets nothing from a best-effort publisher; a volatile one misses a latched message
        assert topic.get("Reliability Policy", "Reliable") == ("Best Effort" if qos == "sensor" else "Reliable"), name
        assert (topic.get("Durability Policy", "Volatile") == "Transient Local") == (qos == "latched"), name
        shown.add(name)
    wanted = {t.name for t in TOPICS if "RViz" in t.consumers or "RViz" in t.producer}
    assert wanted <= shown, wanted - shown
