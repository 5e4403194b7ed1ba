"""The package's structure: pure algorithms without rclpy, docs generated from the code, package data."""

import subprocess
import sys
import xml.etree.ElementTree as ET

from conftest import ROOT
from sim_bridge.topics import TOPICS, readme_tables

PURE = ["nmpc_planner.model", "nmpc_planner.ocp", "nmpc_planner.path", "nmpc_planner.route", "nmpc_planner.planner",
        "nmpc_planner.closed_loop", "nmpc_planner.scenario", "nmpc_planner.vehicle", "sim_bridge.geometry",
        "sim_bridge.lidar", "sim_bridge.world", "sim_bridge.urdf_gen", "perception.filters",
        "perception.clustering", "perception.ndt", "perception.pipeline"]


def test_algorithm_modules_never_import_rclpy():
    # one fresh interpreter; after each import, the first module that pulled rclpy in is named
    code = (f"import sys, importlib; sys.path.insert(0, {str(ROOT)!r})\n"
            f"for m in {PURE!r}:\n"
            "    importlib.import_module(m)\n"
            "    if 'rclpy' in sys.modules: print(m); raise SystemExit(1)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, "imports rclpy: " + res.stdout + res.stderr


def test_readme_topic_and_parameter_tables_are_current():
    readme = (ROOT / "README.md").read_text()
    assert readme_tables(ROOT / "config").rstrip() in readme, "run: python -m sim_bridge.topics, paste in README"


def test_topic_types_exist_and_package_xml_depends_on_their_packages():
    from sim_bridge.recorder import get_message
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

    from nmpc_planner.scenario import read_waypoint_file
    from perception.bench import lane_waypoints
    shipped = read_waypoint_file(ROOT / "config" / "waypoints" / "yard_loop.csv", "yard_loop.csv")
    generated = lane_waypoints()
    assert shipped.shape[0] == generated.shape[0]
    assert np.abs(shipped[:, :2] - generated).max() < 1e-3   # written with 3 decimals
