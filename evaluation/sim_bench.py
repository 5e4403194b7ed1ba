"""``tt-sim-bench``: fidelity against the kinematic model, and the real-time factor of the
PyBullet world with the lidar at 10 Hz, no ROS.

Drives the vehicle on a steady turn in the default yard world for ``--seconds`` of sim
time, stepping physics (5 ms) and casting a VLP-16 scan every 0.1 s, and prints the
real-time factor per lidar backend, plus the per-scan cost.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Sequence

import numpy as np

from evaluation.scenario import load_scenario
from tt_common.resources import package_share
from sim_bridge.geometry import load_world
from sim_bridge.world import SimWorld


def measure(backend: str, seconds: float, scenario_name: str = "fullstack_backward_obstacles") -> dict:
    sc = load_scenario(package_share("config", "scenarios", f"{scenario_name}.yaml"))
    sim = SimWorld(sc.vehicle, load_world(sc.world).with_obstacles(sc.obstacles))
    sim.reset(sc.start)
    sim.set_command(0.5, 0.2)
    scan_s, steps = [], int(round(seconds / 0.1))
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step(0.1)
        s0 = time.perf_counter()
        sim.scan(backend)
        scan_s.append(time.perf_counter() - s0)
    wall = time.perf_counter() - t0
    sim.close()
    return {"backend": backend, "sim_seconds": seconds, "wall_seconds": round(wall, 2),
            "real_time_factor": round(seconds / wall, 1), "scan_ms_median": round(1e3 * float(np.median(scan_s)), 1),
            "scans": steps}


def fidelity() -> list[dict]:
    """PyBullet against the kinematic model, the same control sequence open loop (as test_sim.py)."""
    import math

    from nmpc_planner.model import make_plant, steady_steer
    from tt_common.vehicle import VehicleParams
    from sim_bridge.geometry import World

    veh = VehicleParams.load()
    sim = SimWorld(veh, World("empty"))
    cases = {"forward_turn": ([0, 0, 0, 0], [(0.5, 0.3)] * 300),
             "reverse_turn": ([0, 0, 0, 0.5], [(-0.3, steady_steer(0.5, veh))] * 100),
             "reverse_s": ([0, 0, 0, 0], [(-0.3, 0.1 * math.sin(2 * math.pi * k / 100)) for k in range(100)])}
    rows = []
    for name, (x0, controls) in cases.items():
        sim.reset(np.asarray(x0, float))
        model = sim.state()
        plant = make_plant(veh, 0.2)
        for u in controls:
            sim.set_command(*u)
            sim.step(0.2)
            model = plant(model, np.asarray(u, float))
        final = sim.state()
        travelled = sum(abs(u[0]) * 0.2 for u in controls)
        gap = float(np.hypot(*(final[:2] - model[:2])))
        rows.append({"case": name, "travelled_m": round(travelled, 1), "gap_m": round(gap, 3),
                     "gap_percent": round(100 * gap / travelled, 2)})
    sim.close()
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-sim-bench", description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="sim seconds per backend")
    args = parser.parse_args(argv)
    for row in fidelity():
        print(json.dumps(row))
    for backend in ("analytic", "pybullet"):
        print(json.dumps(measure(backend, args.seconds)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
