"""The package installed the way colcon installs an ament_python package, run from that prefix only."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from conftest import ROOT
from rostest import PACKAGE, domain_id, install_like_colcon, prefix_env
NODES = ("sim_bridge", "ndt_localizer", "perception", "waypoint_loader", "nmpc_planner")


def test_colcon_style_install_runs_a_mission_from_its_prefix(tmp_path):
    prefix = install_like_colcon(tmp_path)
    lib, share = prefix / "lib" / PACKAGE, prefix / "share" / PACKAGE
    for name in NODES + ("tt-bringup",):
        assert (lib / name).is_file() and os.access(lib / name, os.X_OK), name
    for rel in ("package.xml", "config/vehicle.yaml", "config/nmpc_planner.yaml", "config/sim_time.yaml",
                "config/maps/yard.pcd", "urdf/tractor_trailer.urdf", "launch/sim_stack.launch.py",
                "launch/vehicle_stack.launch.py"):
        assert (share / rel).is_file(), rel
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE).is_file()

    site = next((prefix / "lib").glob("python3*/site-packages"))
    env = prefix_env(prefix, domain_id())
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
    commands = (out / "logs" / "commands.txt").read_text().splitlines()
    started = {c.split()[0].rsplit("/", 1)[1]: c for c in commands}
    assert set(NODES) <= set(started), commands
    for name, command in started.items():
        assert command.startswith(str(lib / name)), command                       # the prefix's executable
        assert str(ROOT) not in command, command                                  # no file of the checkout
    failed = {name: code for name, code in metrics["exit_codes"].items() if code != 0}
    assert not failed, (failed, res.stdout[-1000:], {name: (out / "logs" / f"{name}.log").read_text()[-3000:]
                                                    for name in failed if (out / "logs" / f"{name}.log").is_file()})
    assert metrics["outcome"] == "timeout" and metrics["sim_time_s"] >= 7.0, res.stdout[-2000:]
    assert metrics["localization_rmse_m"] is not None and metrics["localization_rmse_m"] < 0.05
    assert metrics["path_max_error_m"] < 0.5, metrics                        # on the lane loop
    assert metrics["final_position_error_m"] > 6.0 + 2.0, metrics            # 2 m on from the start, 6 m ahead of the goal
