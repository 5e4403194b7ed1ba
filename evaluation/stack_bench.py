"""``tt-bench-stack``: where the full stack's CPU goes, process by process (``make bench-stack``:
docs/results/stack.md).

Each scenario runs through ``tt-bringup --record`` (lockstep, as fast as possible) ``--repeats`` times
with every node on the Python SingleThreadedExecutor and as often on rclpy's C++ events executor
(``TT_EXECUTOR``), in the order single, events, events, single, ...; the CPU seconds per sim second of
each process come from ``/proc``. The mission's own inputs, read back from the last events run's bag,
then go through each node's algorithm alone, without ROS, timed in CPU seconds (``time.process_time``):

- sim_bridge: the PyBullet world stepped as the node steps it, driven by the bag's commands, its
  lidar cast at the scan rate and the IMU, state and wheel odometry read at their rates;
- ndt_localizer: ``NdtMatcher.match`` on each recorded scan (the node's default settings);
- perception: ``prepare_scan``, ``locate_obstacles`` and the tracker on each recorded scan with the
  lidar pose the localizer published for it;
- nmpc_planner: the control solve times the planner reported on ``nmpc/status`` (its own clock, one
  thread: the rest of a planner step, the reference and the margins, is in the difference);
- state_publisher: the transforms of the moving joints of each ``joint_states`` message;
- tt-record: the zstd compression of every recorded message, as the recorder compresses its chunks.

What a process spends beyond its algorithm is the cost of being a ROS 2 node in Python: messages
built, serialized and sent, taken and converted, the executor's waits and the timers.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

# the replay as the nodes run (tt-bringup starts them so): one BLAS thread, whose idle spinning would
# otherwise count as the algorithms' CPU
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import numpy as np  # noqa: E402

SCENARIOS = ("fullstack_forward_loop", "fullstack_backward_loop", "fullstack_forward_obstacles",
             "fullstack_backward_obstacles")
PROCESSES = ("sim_bridge", "ndt_localizer", "perception", "nmpc_planner", "state_publisher", "tt-record")
"""The processes whose algorithm is replayed; tt-bringup's monitor (the test harness) and the
waypoint loader (one message per mission) are in the totals only."""
CHUNK = 1 << 20
"""Bytes per compressed chunk in the recorder's replay (rosbags' MCAP writer closes a chunk near 1 MiB)."""


def read_bag(bag: Path) -> dict:
    """The inputs each node saw, from a ``tt-bringup --record`` bag (``messages``: every message, serialized)."""
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader

    from evaluation.recorder import get_message
    from tt_common.ros.conversions import cloud_xyz, pose_matrix, seconds_of

    out = {"scans": [], "lidar_poses": {}, "commands": [], "joints": [], "solve_s": [], "messages": []}
    scanned = set()
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            out["messages"].append(raw)
            topic = conn.topic
            if topic not in ("/points_raw", "/ndt/lidar_pose", "/ctrl_raw", "/joint_states", "/nmpc/status"):
                continue
            msg = deserialize_message(raw, get_message(conn.msgtype))
            if topic == "/points_raw":
                t = seconds_of(msg.header.stamp)
                if t not in scanned:       # a scan re-sent while the stack starts up is one scan to the nodes
                    scanned.add(t)
                    out["scans"].append((t, cloud_xyz(msg)))
            elif topic == "/ndt/lidar_pose":
                out["lidar_poses"][seconds_of(msg.header.stamp)] = pose_matrix(msg)
            elif topic == "/ctrl_raw":
                out["commands"].append((seconds_of(msg.header.stamp), msg.drive.speed, msg.drive.steering_angle))
            elif topic == "/joint_states":
                out["joints"].append((list(msg.name), list(msg.position)))
            else:
                for status in msg.status:
                    values = {v.key: v.value for v in status.values}
                    if "solve_time_ms" in values:
                        out["solve_s"].append(float(values["solve_time_ms"]) / 1e3)
    return out


def _cpu(fn) -> float:
    start = time.process_time()
    fn()
    return time.process_time() - start


def sim_cpu(scenario, commands: list, seconds: float) -> float:
    """CPU of the PyBullet world and lidar over ``seconds`` of the mission, stepped as sim_bridge steps it."""
    import yaml

    from sim_bridge.geometry import load_world
    from sim_bridge.odometry import WheelOdometry
    from sim_bridge.world import SimWorld
    from tt_common.resources import package_share

    params = yaml.safe_load(package_share("config", "sim_bridge.yaml").read_text())
    p = next(iter(params.values()))["ros__parameters"]
    step = float(p["step_period"])
    every = lambda rate: max(1, int(round(1.0 / (rate * step))))  # noqa: E731
    imu, state, scan = every(p["imu_rate_hz"]), every(p["state_rate_hz"]), every(p["lidar"]["rate_hz"])
    sim = SimWorld(scenario.vehicle, load_world(scenario.world).with_obstacles(scenario.obstacles))
    sim.reset(np.asarray(scenario.start, dtype=float))
    odometry = WheelOdometry(scenario.vehicle.track_width)
    steps = int(round(seconds / step))

    def run() -> None:
        i = 0
        for k in range(steps):
            while i < len(commands) and commands[i][0] <= sim.time + 1e-6:
                sim.set_command(commands[i][1], commands[i][2])
                i += 1
            sim.step(step)
            odometry.update(*sim.rear_wheel_speeds(), step)
            if (k + 1) % state == 0:
                sim.state(), sim.tractor_pose(), sim.joint_states()
            if (k + 1) % imu == 0:
                sim.imu(step * imu)
            if (k + 1) % scan == 0:
                sim.scan(p["lidar"]["backend"])

    try:
        return _cpu(run)
    finally:
        sim.close()


def ndt_cpu(scans: list, first_pose: np.ndarray) -> float:
    from perception.ndt import NdtConfig, NdtMatcher, load_map, set_threads
    from tt_common.resources import package_share

    set_threads(1)
    matcher = NdtMatcher(load_map(package_share("config", "maps", "yard.pcd")), NdtConfig())
    matcher.initialise(first_pose)

    def run() -> None:
        for t, xyz in scans:
            matcher.match(xyz, t)

    return _cpu(run)


def perception_cpu(scans: list, poses: dict, vehicle) -> float:
    from perception.clustering import ObstacleTracker
    from perception.pipeline import PerceptionConfig, locate_obstacles, prepare_scan

    config = PerceptionConfig(sensor_height=vehicle.lidar_height)
    tracker = ObstacleTracker()
    paired = [(t, xyz, poses[t]) for t, xyz in scans if t in poses]

    def run() -> None:
        for t, xyz, pose in paired:
            detections, _ = locate_obstacles(prepare_scan(xyz, config), pose, config)
            tracker.update(detections, pose[:2, 3], config.max_range, time=t)

    return _cpu(run)


def state_publisher_cpu(joints: list) -> float:
    from tt_common.frames import RobotTree, quaternion_of
    from tt_common.resources import package_share

    moving = {j.name: j for j in RobotTree(package_share("urdf", "tractor_trailer.urdf").read_text()).moving_joints()}

    def run() -> None:
        for names, positions in joints:
            for name, position in zip(names, positions):
                j = moving.get(name)
                if j is not None:
                    quaternion_of(j.transform(position)[:3, :3])

    return _cpu(run)


def recorder_cpu(messages: list) -> float:
    import zstandard

    from evaluation.recorder import ZSTD_LEVEL

    blob = b"".join(messages)
    compress = zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress
    return _cpu(lambda: [compress(blob[i:i + CHUNK]) for i in range(0, len(blob), CHUNK)])


EXECUTORS = ("single", "events")
"""Each scenario runs ``repeats`` times with every node on each executor (``TT_EXECUTOR``, tt_common.ros.node)."""


def bringup(path: Path, run: Path, executor: str) -> dict:
    """metrics.json of one recorded ``tt-bringup`` run with every node on ``executor``."""
    from evaluation.processes import run_stopping_cleanly
    from tt_common.resources import find_executable
    from tt_common.ros.node import EXECUTOR_ENV

    cmd = [find_executable("tt-bringup") or "tt-bringup", str(path), "--out", str(run), "--record", "--no-plots"]
    done = run_stopping_cleanly(cmd, timeout=1800, env={**os.environ, EXECUTOR_ENV: executor})
    if not (run / "metrics.json").is_file():
        raise RuntimeError(f"tt-bringup {path.stem} ({executor}): no metrics.json (exit {done.returncode}): "
                           f"{done.stderr[-500:]}")
    return json.loads((run / "metrics.json").read_text())


OUTCOME = ("success", "final_position_error_m", "path_max_error_m", "min_clearance_m", "max_abs_hitch_rad")
"""What must not depend on the executor: a lockstep run is the same mission on either."""


def measure(name: str, out: Path, repeats: int = 2) -> dict:
    """The scenario ``name`` recorded ``repeats`` times on each executor (in the order single, events,
    events, single, ...: a drift of the machine's speed falls on both alike), and its algorithms
    replayed on the last events run's bag: CPU s per sim s of each process, the median over the runs."""
    from evaluation.scenario import load_scenario
    from tt_common.resources import package_share

    path = package_share("config", "scenarios", f"{name}.yaml")
    runs: dict[str, list[dict]] = {ex: [] for ex in EXECUTORS}
    for i in range(repeats):
        for ex in (EXECUTORS if i % 2 == 0 else EXECUTORS[::-1]):
            runs[ex].append(bringup(path, out / f"{name}_{ex}_{len(runs[ex])}", ex))
    last = runs["events"][-1]
    seconds = float(last["sim_time_s"])
    bag = read_bag(out / f"{name}_events_{repeats - 1}" / "bag")
    scenario = load_scenario(path)
    first = next(iter(bag["lidar_poses"].values()))
    alone = {"sim_bridge": sim_cpu(scenario, bag["commands"], seconds),
             "ndt_localizer": ndt_cpu(bag["scans"], first),
             "perception": perception_cpu(bag["scans"], bag["lidar_poses"], scenario.vehicle),
             "nmpc_planner": float(sum(bag["solve_s"])),
             "state_publisher": state_publisher_cpu(bag["joints"]),
             "tt-record": recorder_cpu(bag["messages"])}
    median = lambda values: float(np.median(values))  # noqa: E731
    every = [m for ms in runs.values() for m in ms]
    return {"scenario": name, "runs": repeats, "success": all(bool(m["success"]) for m in every),
            "same_outcome": all({k: m.get(k) for k in OUTCOME} == {k: last.get(k) for k in OUTCOME} for m in every),
            "sim_seconds": seconds, "final_error_cm": 100 * float(last["final_position_error_m"]),
            "real_time_factor": {ex: median([m["real_time_factor"] for m in ms]) for ex, ms in runs.items()},
            "stack": {ex: {k: median([m["cpu_s_per_sim_s"].get(k, 0.0) for m in ms]) for k in ms[0]["cpu_s_per_sim_s"]}
                      for ex, ms in runs.items()},
            "stack_runs": {ex: [sum(m["cpu_s_per_sim_s"].values()) for m in ms] for ex, ms in runs.items()},
            "alone": {k: v / seconds for k, v in alone.items()},
            "scans": len(bag["scans"]), "bag_mb": sum(len(m) for m in bag["messages"]) / 1e6}


def table(rows: list[dict]) -> str:
    lines = ["| scenario | " + " | ".join(PROCESSES) + " | all processes | algorithms alone | real-time factor | "
             "bound on 2 cores | same mission |", "|" + "---|" * (len(PROCESSES) + 6)]
    for r in rows:
        cells = [" / ".join(f"{r['stack'][ex].get(p, 0.0):.3f}" for ex in EXECUTORS) + f" / {r['alone'][p]:.3f}"
                 for p in PROCESSES]
        total = " / ".join(f"{sum(r['stack'][ex].values()):.3f}" for ex in EXECUTORS)
        rtf = " / ".join(f"{r['real_time_factor'][ex]:.2f}" for ex in EXECUTORS)
        alone = sum(r["alone"].values())
        lines.append(f"| {r['scenario']} | " + " | ".join(cells) + f" | {total} | {alone:.3f} | {rtf} | "
                     f"{2.0 / alone:.1f} | {'yes' if r['same_outcome'] else 'no'} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-bench-stack", description="Each full-stack scenario recorded on "
                                     "each executor, then each node's algorithm alone on its inputs: CPU per "
                                     "sim second of every process.")
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS, metavar="NAME",
                        help=f"default: all of {', '.join(SCENARIOS)}")
    parser.add_argument("--repeats", type=int, default=2, help="runs per scenario and executor (default 2)")
    parser.add_argument("--out", help="keep the runs here (default: a temporary folder)")
    parser.add_argument("--report", metavar="DIR", help="write the report DIR/stack.md (make: docs/results)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats: must be >= 1, got {args.repeats}")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out) if args.out else Path(tmp)
        rows = []
        for name in args.scenarios:
            row = measure(name, out, args.repeats)
            rows.append(row)
            print(json.dumps(row), flush=True)
    text = table(rows)
    print(text)
    if args.report:
        from evaluation.reports import write_report
        total = {ex: [sum(r["stack"][ex].values()) for r in rows] for ex in EXECUTORS}
        alone = [sum(r["alone"].values()) for r in rows]
        rest = [1.0 - a / t for a, t in zip(alone, total["events"])]
        cut = [1.0 - e / s for e, s in zip(total["events"], total["single"])]
        recorder = [1.0 - r["stack"]["events"]["tt-record"] / r["stack"]["single"]["tt-record"] for r in rows]
        span = lambda v, f="{:.2f}": f"{f.format(min(v))}-{f.format(max(v))}"  # noqa: E731
        headline = (f"all processes {span(total['events'])} / {span(total['single'])} CPU s per sim s (events / "
                    f"single-threaded executor), same missions; algorithms alone {span(alone)}: real-time "
                    f"factor at most {span([2.0 / a for a in alone], '{:.1f}')} on 2 cores")
        shares = {p: [r["alone"][p] / r["stack"]["events"][p] for r in rows if r["stack"]["events"].get(p)]
                  for p in PROCESSES}
        repeats = rows[0]["runs"]
        runs = "\n".join(f"| {r['scenario']} | " + " | ".join(", ".join(f"{v:.3f}" for v in r["stack_runs"][ex])
                                                         for ex in EXECUTORS) + " |" for r in rows)
        body = (f"Each scenario ran through `tt-bringup --record` (lockstep, as fast as possible) {repeats} times with "
                "every node on the Python SingleThreadedExecutor (`TT_EXECUTOR=single`) and as often on rclpy's C++ "
                "events executor (the default), in the order single, events, events, single, ... Each cell: the "
                "median over those runs of the process's CPU seconds per sim second (from /proc) with *single* / "
                "with *events* / its algorithm alone on the inputs read back from the last events run's bag, no "
                "ROS (`evaluation/stack_bench.py` says what each covers). *all processes* "
                "includes tt-bringup's monitor and the waypoint loader. *bound on 2 cores*: the real-time "
                "factor no schedule of the algorithms alone could beat on two cores (2 / their CPU per sim "
                "second). *same mission*: success, final and path errors, clearance and hitch identical in "
                "every run.\n\n" + text + "\n\n"
                "All processes, CPU seconds per sim second of each run (single | events):\n\n"
                "| scenario | single | events |\n|---|---|---|\n" + runs + "\n\n"
                f"The events executor takes {span(cut, '{:.0%}')} less CPU than the single-threaded one (*all "
                f"processes*, the sum of the processes' medians); the recorder, which takes every message, "
                f"{span(recorder, '{:.0%}')} less. "
                f"On it, {span(rest, '{:.0%}')} of the stack's CPU is beyond the algorithms: messages built, "
                "serialized, sent, taken and converted, and the executor. The algorithm's share of each "
                "process: " + "; ".join(f"{p} {span(v, '{:.0%}')}" for p, v in shares.items() if v) + ".")
        path = write_report("stack", "Where the stack's CPU goes", "make bench-stack", headline, body,
                            directory=args.report)
        print(f"report written to {path}")
    return 0 if all(r["success"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
