"""The package built by the real colcon (PyPI's colcon-core / colcon-ros / colcon-python-setup-py /
colcon-bash, pinned in test/colcon-requirements.txt) in a temporary workspace, plain and
``--symlink-install``, and run from ``install/`` after ``source install/local_setup.bash`` alone."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from conftest import ROOT
from rostest import PACKAGE, Probe, colcon_build, domain_id, sourced_env
NODES = ("sim_bridge", "ndt_localizer", "perception", "waypoint_loader", "nmpc_planner")


def test_colcon_build_installs_the_package_and_a_mission_runs_from_install(tmp_path):
    install = colcon_build(tmp_path / "ws")
    prefix = install / PACKAGE
    lib, share = prefix / "lib" / PACKAGE, prefix / "share" / PACKAGE
    for name in NODES + ("tt-bringup", "state_publisher", "tt-record", "tt-play"):
        assert (lib / name).is_file() and os.access(lib / name, os.X_OK), name
        assert (lib / name).read_text().splitlines()[0] == f"#!{sys.executable}", name     # the venv's rclpy
    for rel in ("package.xml", "config/vehicle.yaml", "config/nmpc_planner.yaml", "config/sim_time.yaml",
                "config/vehicles/semi_trailer.yaml", "config/maps/yard.pcd", "urdf/tractor_trailer.urdf", "launch/sim_stack.launch.py",
                "launch/vehicle_stack.launch.py"):
        assert (share / rel).is_file(), rel
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE).is_file()

    env = sourced_env(install, domain_id())
    assert env["AMENT_PREFIX_PATH"].split(os.pathsep)[0] == str(prefix), env["AMENT_PREFIX_PATH"]
    site = next((prefix / "lib").glob("python3*/site-packages"))
    where = subprocess.run([sys.executable, "-c", "import nmpc_planner, tt_common.resources as r; "
                            "print(nmpc_planner.__file__); print(r.package_share('config', 'vehicle.yaml'))"],
                           env=env, capture_output=True, text=True, timeout=60, cwd=tmp_path)
    module, vehicle = where.stdout.split()
    assert module.startswith(str(site)) and vehicle == str(share / "config" / "vehicle.yaml"), where.stdout

    out = tmp_path / "run"
    res = subprocess.run([str(lib / "tt-bringup"), str(share / "config" / "scenarios" / "fullstack_forward_loop.yaml"),
                          "--out", str(out), "--wall-timeout", "240", "--domain-id", str(domain_id()),
                          "--max-time", "8"], env=env, capture_output=True, text=True, timeout=360, cwd=tmp_path)
    metrics = json.loads((out / "metrics.json").read_text())
    commands = [c for c in (out / "logs" / "commands.txt").read_text().splitlines() if not c.startswith("#")]
    started = {c.split()[0].rsplit("/", 1)[1]: c for c in commands}
    assert set(NODES) <= set(started), commands
    for name, command in started.items():
        assert command.startswith(str(lib / name)), command                       # the install's executable
        assert str(ROOT) not in command, command                                  # no file of the checkout
    failed = {name: code for name, code in metrics["exit_codes"].items() if code != 0}
    assert not failed, (failed, res.stdout[-1000:], {name: (out / "logs" / f"{name}.log").read_text()[-3000:]
                                                    for name in failed if (out / "logs" / f"{name}.log").is_file()})
    assert metrics["outcome"] == "timeout" and metrics["sim_time_s"] >= 7.0, res.stdout[-2000:]
    assert metrics["localization_rmse_m"] is not None and metrics["localization_rmse_m"] < 0.05
    assert metrics["path_max_error_m"] < 0.5, metrics                        # on the lane loop
    assert metrics["final_position_error_m"] > 6.0 + 2.0, metrics            # 2 m on from the start, 6 m ahead of the goal


def test_a_symlink_install_runs_the_source_so_an_edit_needs_no_rebuild(tmp_path):
    """``colcon build --symlink-install`` (setuptools < 80): the installed share files and Python modules
    are the source's; a waypoints file edited in src/ after the build is what the installed
    waypoint_loader publishes."""
    from nav_msgs.msg import Path as PathMsg

    from tt_common.ros.qos import LATCHED
    install = colcon_build(tmp_path / "ws", symlink=True)
    src, prefix = tmp_path / "ws" / "src" / PACKAGE, install / PACKAGE
    share = prefix / "share" / PACKAGE
    assert (share / "config" / "vehicle.yaml").resolve() == (src / "config" / "vehicle.yaml").resolve()
    domain = domain_id()
    env = sourced_env(install, domain)
    where = subprocess.run([sys.executable, "-c", "import os, nmpc_planner; print(os.path.realpath(nmpc_planner.__file__))"],
                           env=env, capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert where.stdout.strip() == str((src / "nmpc_planner" / "__init__.py").resolve()), where.stdout + where.stderr

    waypoints = src / "config" / "waypoints" / "yard_loop.csv"
    rows = waypoints.read_text().splitlines()
    assert rows[0] == "x,y" and len(rows) > 100, rows[:2]
    waypoints.write_text("\n".join(rows[:13]) + "\n")                    # edited after the build: 12 points
    probe = Probe(domain)
    got: list[int] = []
    probe.node.create_subscription(PathMsg, "/global_path", lambda m: got.append(len(m.poses)), LATCHED)
    proc = subprocess.Popen([str(prefix / "lib" / PACKAGE / "waypoint_loader"), "--ros-args", "-p",
                             f"waypoints_file:={share / 'config' / 'waypoints' / 'yard_loop.csv'}"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert probe.spin_until(lambda: got, 60), "no /global_path from the symlink-installed waypoint_loader"
    finally:
        proc.terminate()
        out = proc.communicate(timeout=30)[0]
        probe.close()
    assert got[0] == 12, (got, out[-2000:])
