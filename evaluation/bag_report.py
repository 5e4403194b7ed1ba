"""``tt-bag-report BAG``: read a recorded run back, print a summary and plot it.

Reads the rosbag2 with ``rosbags`` (no ROS install needed), deserializes with rclpy,
prints per-topic counts, types and rates, and writes ``BAG/../report_xy.png`` (ground
truth and NDT trailer paths, obstacles) and ``report_controls.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

import numpy as np


def read_bag(path: Path) -> dict:
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader

    from evaluation.recorder import get_message
    from tt_common.ros.conversions import obstacles_from_markers, pose_xy_yaw

    out: dict = {"topics": {}, "gt": [], "ndt": [], "cmd": [], "obstacles": None, "mission": []}
    with Reader(path) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn in reader.connections:
            out["topics"][conn.topic] = {"type": conn.msgtype, "count": conn.msgcount}
        wanted = {"/ground_truth/pose", "/ndt_pose", "/ctrl_raw", "/detection/lidar_detector/objects",
                  "/nmpc/mission"}
        classes = {t: get_message(types[t]) for t in wanted if t in types}
        stamps: dict[str, list[int]] = {}
        for conn, t, raw in reader.messages():
            stamps.setdefault(conn.topic, []).append(t)
            if conn.topic not in classes:
                continue
            msg = deserialize_message(raw, classes[conn.topic])
            if conn.topic in ("/ground_truth/pose", "/ndt_pose"):
                p = pose_xy_yaw(msg)
                if p is not None:
                    out["gt" if conn.topic == "/ground_truth/pose" else "ndt"].append((t * 1e-9, *p))
            elif conn.topic == "/ctrl_raw":
                out["cmd"].append((t * 1e-9, msg.drive.speed, msg.drive.steering_angle))
            elif conn.topic == "/nmpc/mission":
                out["mission"].append(msg.data)
            else:
                obs = obstacles_from_markers(msg)
                if obs is not None:
                    out["obstacles"] = obs
        for topic, ts in stamps.items():
            if len(ts) > 1 and ts[-1] > ts[0]:      # a latched message re-sent at one instant has no rate
                out["topics"][topic]["rate_hz"] = round((len(ts) - 1) / ((ts[-1] - ts[0]) * 1e-9), 2)
    return out


def report_main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-bag-report", description=__doc__.splitlines()[0])
    parser.add_argument("bag", help="rosbag2 directory (with metadata.yaml)")
    parser.add_argument("--out", help="folder for the plots (default: next to the bag)")
    args = parser.parse_args(argv)
    bag = Path(args.bag)
    if not (bag / "metadata.yaml").is_file():
        print(f"tt-bag-report: error: {str(bag)!r} is not a rosbag2 directory (no metadata.yaml)", file=sys.stderr)
        return 2
    data = read_bag(bag)
    out = Path(args.out) if args.out else bag.parent
    out.mkdir(parents=True, exist_ok=True)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7))
    if data["obstacles"] is not None:
        for ob in data["obstacles"]:
            ax.add_patch(plt.Circle(ob[:2], ob[2], color="orange", alpha=0.6))
    if data["gt"]:
        gt = np.array(data["gt"])
        ax.plot(gt[:, 1], gt[:, 2], "b-", label="trailer axle, ground truth")
    if data["ndt"]:
        nd = np.array(data["ndt"])
        ax.plot(nd[:, 1], nd[:, 2], "c.", ms=2, label="trailer axle, /ndt_pose")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{bag.name}: paths and perceived obstacles")
    fig.savefig(out / "report_xy.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    if data["cmd"]:
        cmd = np.array(data["cmd"])
        fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        axes[0].plot(cmd[:, 0], cmd[:, 1])
        axes[0].set_ylabel("speed [m/s]")
        axes[1].plot(cmd[:, 0], cmd[:, 2])
        axes[1].set_ylabel("steering [rad]")
        axes[1].set_xlabel("t [s]")
        fig.savefig(out / "report_controls.png", dpi=120, bbox_inches="tight")
        plt.close(fig)
    summary = {"bag": str(bag), "topics": data["topics"], "mission": data["mission"][-1] if data["mission"] else None,
               "plots": [str(out / "report_xy.png"), str(out / "report_controls.png")]}
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(report_main())
