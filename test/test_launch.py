"""Launch files, the stack table and the shipped params files agree with each other and with the code.

``launch`` is not installable here, so the launch files run against small stand-ins for the
``launch`` / ``launch_ros`` modules that record what they would start.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import re
import sys
import types
from pathlib import Path

import pytest
import yaml

from conftest import ROOT
from tt_common.stack import COMMON_PARAMS, NODES, STACKS, param_files, stack_nodes


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _Config(_Recorded):
    """LaunchConfiguration('name')."""


def _stub_launch(monkeypatch) -> None:
    names = {"launch": ["LaunchDescription"], "launch.actions": ["DeclareLaunchArgument", "Shutdown"],
             "launch.conditions": ["IfCondition"], "launch.substitutions": ["LaunchConfiguration", "PythonExpression"],
             "launch_ros": [], "launch_ros.actions": ["Node"]}
    for module, classes in names.items():
        mod = types.ModuleType(module)
        for cls in classes:
            setattr(mod, cls, _Config if cls == "LaunchConfiguration" else type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, module, mod)


def launched(path: Path, monkeypatch) -> tuple[list[_Recorded], dict[str, str]]:
    """The Node actions of a launch file and its launch arguments' defaults."""
    _stub_launch(monkeypatch)
    spec = importlib.util.spec_from_file_location(path.stem.replace(".", "_"), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    actions = description.args[0]
    nodes = [a for a in actions if type(a).__name__ == "Node"]
    arguments = {a.args[0]: a.kwargs.get("default_value", "") for a in actions
                 if type(a).__name__ == "DeclareLaunchArgument"}
    return nodes, arguments


def console_scripts() -> set[str]:
    text = (ROOT / "setup.py").read_text()
    return set(re.findall(r'"([\w-]+) = [\w.]+:\w+"', text))


@pytest.mark.parametrize("stack", STACKS)
def test_each_launch_file_starts_the_table_with_files_that_exist(stack, monkeypatch):
    nodes, arguments = launched(ROOT / "launch" / f"{stack}_stack.launch.py", monkeypatch)
    assert [n.kwargs["executable"] for n in nodes] == [n.executable for n in stack_nodes(stack)]
    scripts = console_scripts()
    for node, spec in zip(nodes, stack_nodes(stack)):
        assert node.kwargs["package"] == "tractor_trailer_nmpc"
        assert node.kwargs["executable"] in scripts, node.kwargs["executable"]
        files = []
        for p in node.kwargs["parameters"]:
            if isinstance(p, _Config):        # a launch argument: its default
                files.append(Path(arguments[p.args[0]]))
            elif isinstance(p, str):
                files.append(Path(p))
        assert len(files) == len(param_files(stack, spec)) + 1       # + the overrides file
        for f in files:
            assert f.is_file(), f
            assert "ros__parameters" in yaml.safe_dump(yaml.safe_load(f.read_text())), f
        assert isinstance(node.kwargs["namespace"], _Config) and node.kwargs["namespace"].args[0] == "namespace"
    assert ("sim_bridge" in [n.kwargs["executable"] for n in nodes]) == (stack == "sim")


@pytest.mark.parametrize("stack", STACKS)
def test_the_lifecycle_manager_moves_the_managed_nodes_and_ends_the_launch_when_it_exits(stack, monkeypatch):
    nodes, arguments = launched(ROOT / "launch" / f"{stack}_stack.launch.py", monkeypatch)
    by_name = {n.kwargs["executable"]: n for n in nodes}
    managed = [n.executable for n in stack_nodes(stack) if n.managed]
    assert managed == ["ndt_localizer", "perception", "nmpc_planner"]
    for name, node in by_name.items():
        given = [p for p in node.kwargs["parameters"] if isinstance(p, dict) and "autostart" in p]
        if name in managed:               # the manager moves them; before the overrides file (the user's)
            assert given == [{"autostart": False}] and isinstance(node.kwargs["parameters"][-1], _Config)
        elif name == "lifecycle_manager":
            assert given[0]["autostart"].args[0] == "autostart" and arguments["autostart"] == "true"
            assert type(node.kwargs["on_exit"]).__name__ == "Shutdown"
        else:
            assert not given and node.kwargs.get("on_exit") is None, name
    shipped = yaml.safe_load((ROOT / "config" / "lifecycle_manager.yaml").read_text())["/**"]["ros__parameters"]
    assert shipped["node_names"] == managed               # the table's order, written out for users


def test_every_table_file_is_installed_by_setup_py():
    text = (ROOT / "setup.py").read_text()
    assert 'glob("launch/*.launch.py")' in text
    for stack in STACKS:
        for node in stack_nodes(stack):
            for f in param_files(stack, node):
                assert (ROOT / f).is_file(), f
                assert f.startswith("config/") and f.count("/") == 1, f      # installed by glob("config/*.yaml")


def test_sim_stack_runs_on_sim_time_and_the_vehicle_stack_does_not():
    sim_time = yaml.safe_load((ROOT / "config" / "sim_time.yaml").read_text())
    assert sim_time["/**"]["ros__parameters"]["use_sim_time"] is True
    assert "config/sim_time.yaml" in COMMON_PARAMS["sim"] and "config/sim_time.yaml" not in COMMON_PARAMS["vehicle"]
    for f in {f for n in NODES for s in n.stacks for f in param_files(s, n)} - {"config/sim_time.yaml"}:
        assert "use_sim_time" not in yaml.safe_dump(yaml.safe_load((ROOT / f).read_text())), f


def test_the_planner_params_file_carries_the_settings_classes_block():
    from evaluation.config_files import planner_block
    text = (ROOT / "config" / "nmpc_planner.yaml").read_text()
    assert planner_block() in text, "run: python -m evaluation.config_files, paste into config/nmpc_planner.yaml"
    from nmpc_planner.ocp import NmpcSettings
    values = yaml.safe_load(text)["/**"]["ros__parameters"]["planner"]
    defaults = dataclasses.asdict(NmpcSettings())
    lists = {k for k, v in defaults.items() if v == ()}     # shown as comments: [] is no ROS parameter value
    assert lists and all(f"# {k}: [...]" in text for k in lists)
    defaults = {k: v for k, v in defaults.items() if k not in lists}
    assert set(values) == set(defaults)
    for key, value in values.items():
        assert value == (list(defaults[key]) if isinstance(defaults[key], tuple) else defaults[key]), key


def test_the_vehicle_file_is_a_params_file_of_every_vehicle_field():
    from tt_common.vehicle import VehicleParams
    data = yaml.safe_load((ROOT / "config" / "vehicle.yaml").read_text())
    dims = data["/**"]["ros__parameters"]["vehicle"]
    from tt_common.vehicle import EXTRA_TRAILER_KEYS       # shown as comments: one trailer by default
    text = (ROOT / "config" / "vehicle.yaml").read_text()
    assert all(f"# {k}: [" in text for k in EXTRA_TRAILER_KEYS)
    assert set(dims) == {f.name for f in dataclasses.fields(VehicleParams)} - set(EXTRA_TRAILER_KEYS)
    assert VehicleParams.load() == VehicleParams.from_mapping(dims)


_PARAMS_PROBE = """
import sys, rclpy
from rclpy.node import Node
name, ns, keys, files = sys.argv[1], sys.argv[2], sys.argv[3].split(","), sys.argv[4:]
context = rclpy.Context()
rclpy.init(args=["--ros-args", *sum((["--params-file", f] for f in files), [])], context=context)
node = Node(name, namespace=ns, context=context, automatically_declare_parameters_from_overrides=True)
print(repr({k: node.get_parameter(k).value for k in keys}))
node.destroy_node()
rclpy.shutdown(context=context)
"""


def _parameters(node: str, namespace: str, keys: list[str], files: list[Path]) -> dict:
    """The values rcl gives ``keys`` of a node named ``node`` in ``namespace`` from ``files``, in that
    order (real rclpy, in a process of its own)."""
    import ast
    import subprocess
    out = subprocess.run([sys.executable, "-c", _PARAMS_PROBE, node, namespace, ",".join(keys), *map(str, files)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return ast.literal_eval(out.stdout.strip().splitlines()[-1])


def _shipped(node: str) -> list[Path]:
    spec = next(n for n in NODES if n.executable == node)
    return [ROOT / f for f in param_files("sim", spec)]


@pytest.mark.parametrize("key", ["/**", "/**/nmpc_planner"])
@pytest.mark.parametrize("namespace", ["/", "/robot1"])
def test_an_overrides_file_beats_a_shipped_per_node_value(tmp_path, key, namespace):
    """planner.speed_max is set by the planner's own shipped file (0.2): an overrides file given after the
    shipped files wins, keyed /** or per node, in any namespace; a key it does not set keeps the shipped
    value. Before the shipped files were keyed /** (they were /**/<node>), a /** override lost."""
    shipped = yaml.safe_load((ROOT / "config" / "nmpc_planner.yaml").read_text())
    assert next(iter(shipped.values()))["ros__parameters"]["planner"]["speed_max"] == 0.2
    overrides = tmp_path / "my_site.yaml"
    overrides.write_text(yaml.safe_dump({key: {"ros__parameters": {"planner": {"speed_max": 0.7}}}}))
    values = _parameters("nmpc_planner", namespace, ["planner.speed_max", "planner.horizon", "vehicle.trailer_length"],
                         _shipped("nmpc_planner") + [overrides])
    assert values == {"planner.speed_max": 0.7, "planner.horizon": 60, "vehicle.trailer_length": 4.0}


def test_a_launch_argument_beats_the_loaders_shipped_empty_waypoints_file(tmp_path):
    """launch_ros writes a launch argument given as a parameter into a file keyed /**, after the shipped
    files (waypoint_loader.yaml sets waypoints_file: ""): the argument must reach the node."""
    argument = tmp_path / "launch_params.yaml"
    argument.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"waypoints_file": "/data/route.csv"}}}))
    values = _parameters("waypoint_loader", "/", ["waypoints_file"], _shipped("waypoint_loader") + [argument])
    assert values == {"waypoints_file": "/data/route.csv"}
