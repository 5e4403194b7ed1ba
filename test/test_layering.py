"""The import directions of the layered tree, read from every import statement of every module.

    tt_common            imports nothing of the package but itself (no ROS outside tt_common.ros)
    nmpc_planner, perception
                         the algorithms import tt_common only (never its ros/ part, never rclpy);
                         their nodes (ros/) may add tt_common.ros and ROS messages
    sim_bridge           the same: the simulator imports tt_common; its node (ros/) adds ROS
    robot_state          only a node (ros/): the URDF's frames on /tf, kinematics from tt_common
    evaluation           may import everything; nothing else imports it

nmpc_planner, perception, sim_bridge and robot_state never import each other, so the planner installs and runs
without the simulator, and a node never imports the simulator or the evaluation tools.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

PACKAGES = ("tt_common", "nmpc_planner", "perception", "sim_bridge", "robot_state", "evaluation")
ROS = {"rclpy", "rcl_interfaces", "builtin_interfaces", "std_msgs", "geometry_msgs", "sensor_msgs", "nav_msgs",
       "visualization_msgs", "diagnostic_msgs", "rosgraph_msgs", "tf2_msgs", "ackermann_msgs", "launch",
       "launch_ros", "rosbags", "mcap", "mcap_ros2"}
"""ROS client libraries, message packages and bag tools: only nodes (``*.ros``) and evaluation use them."""


def allowed(importer: str, imported: str) -> bool:
    """Whether module ``importer`` may import ``imported`` (both dotted names)."""
    top = imported.split(".")[0]
    layer = importer.split(".")[0]
    is_node = ".ros" in importer or importer.endswith(".ros")
    if layer == "evaluation":
        return True
    if top == "evaluation":
        return False
    if top in ROS:
        return is_node
    if top not in PACKAGES:
        return True                       # the standard library and third-party algorithms (casadi, numpy)
    if imported.startswith("tt_common.ros"):
        return is_node
    if top == "tt_common":
        return True
    return top == layer                   # nmpc_planner, perception, sim_bridge: only themselves


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path) -> list[tuple[int, str]]:
    """``(line, module)`` of every import in a file, function-local ones included."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
    return out


def violations(root: Path) -> list[str]:
    found = []
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            importer = module_name(path, root)
            for line, imported in imports_of(path):
                if not allowed(importer, imported):
                    found.append(f"{path.relative_to(root)}:{line}: {importer} imports {imported}")
    return found


def test_every_import_follows_the_layering():
    assert violations(ROOT) == []


def test_the_layering_check_catches_a_forbidden_import(tmp_path):
    # the same check on a copy of the tree with one planted import of each forbidden kind
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            dest = tmp_path / path.relative_to(ROOT)
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_text(path.read_text())
    planted = {"nmpc_planner/planner.py": "import rclpy", "nmpc_planner/ros/planner_node.py": "from sim_bridge import world",
               "perception/ndt.py": "from nmpc_planner import model", "sim_bridge/ros/sim_node.py": "import evaluation.bringup",
               "tt_common/vehicle.py": "from tt_common.ros import node"}
    for rel, line in planted.items():
        path = tmp_path / rel
        path.write_text(path.read_text() + f"\n{line}\n")
    found = violations(tmp_path)
    assert len(found) == len(planted), found
    for rel in planted:
        assert any(f.startswith(rel + ":") for f in found), (rel, found)


@pytest.mark.parametrize("package", ["tt_common", "nmpc_planner", "perception", "sim_bridge"])
def test_algorithm_modules_import_without_rclpy(package):
    # the static check above, confirmed at run time in a fresh interpreter: importing every
    # non-node module of the package loads no rclpy
    modules = [module_name(p, ROOT) for p in sorted((ROOT / package).rglob("*.py"))
               if "ros" not in p.relative_to(ROOT).parts]
    code = (f"import sys, importlib; sys.path.insert(0, {str(ROOT)!r})\n"
            f"for m in {modules!r}:\n"
            "    importlib.import_module(m)\n"
            "    if 'rclpy' in sys.modules: print(m); raise SystemExit(1)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, "imports rclpy: " + res.stdout + res.stderr
