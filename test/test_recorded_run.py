"""One recorded full-stack run (tt-bringup --record on the short lane), read in every way a ROS
user reads a run: the metrics, the frame tree, /diagnostics, an independent MCAP reader, a
replay of its sensors into a fresh localizer and perception, and one through the whole stack."""

from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pytest
from ackermann_msgs.msg import AckermannDriveStamped
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
from visualization_msgs.msg import MarkerArray

from conftest import ROOT
from evaluation.bringup import MANAGED
from evaluation.processes import run_stopping_cleanly
from evaluation.recorder import get_message
from rostest import BIN, Probe, domain_id, env_for, start, stop
from tt_common.frames import TransformBuffer, matrix_of
from tt_common.ros.conversions import cloud_xyz, obstacles_from_markers, pose_xy_yaw, seconds_of
from tt_common.topics import BY_NAME, DERIVED_CLOUDS, TOPICS

SHORT = ROOT / "test" / "data" / "short_path.yaml"
POST = (5.0, 3.5, 0.8)          # the scenario's one obstacle: x, y, radius


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("recorded") / "run"
    res = subprocess.run([str(BIN / "tt-bringup"), str(SHORT), "--out", str(out), "--record", "--wall-timeout",
                          "300", "--domain-id", str(domain_id())], capture_output=True, text=True, timeout=420,
                         env=env_for(0))
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return out, res.stdout


def messages(bag, topic: str):
    """(bag time [s], message) of ``topic``, in order."""
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        cls = get_message(conns[0].msgtype)
        return [(t * 1e-9, deserialize_message(raw, cls)) for _, t, raw in reader.messages(connections=conns)]


def tf_buffer(bag) -> TransformBuffer:
    buf = TransformBuffer()
    for topic, static in (("/tf", False), ("/tf_static", True)):
        for _, msg in messages(bag, topic):
            for tf in msg.transforms:
                tr, q = tf.transform.translation, tf.transform.rotation
                buf.add(tf.header.frame_id, tf.child_frame_id, seconds_of(tf.header.stamp),
                        matrix_of((tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w)), static=static)
    return buf


def test_bringup_runs_the_stack_and_records_a_bag(run):
    out, stdout = run
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] and metrics["reached_goal"] and metrics["collisions"] == 0
    assert metrics["localization_rmse_m"] < 0.05 and metrics["path_max_error_m"] < 0.15
    assert metrics["obstacles_detected"] == metrics["obstacles_total"] == 1     # perception saw the post
    assert metrics["real_time_factor"] > 0
    failed = {name: code for name, code in metrics["exit_codes"].items() if code != 0}
    assert not failed, f"exited non-zero: {failed}"
    for name in ("xy.png", "controls.png", "hitch.png"):
        assert (out / name).is_file()
    with Reader(out / "bag") as bag:
        conns = {c.topic: c for c in bag.connections}
        # the raw sensors and the frame tree are in the bag, so it can be replayed
        for topic in ("/points_raw", "/imu_raw", "/joint_states", "/odom", "/tf", "/tf_static", "/ctrl_raw",
                      "/ndt_pose", "/ground_truth/pose", "/nmpc/status", "/diagnostics",
                      "/detection/lidar_detector/objects", "/local_path"):
            assert conns[topic].msgtype == BY_NAME[topic].type
            assert conns[topic].msgcount > 0, topic
        assert not set(DERIVED_CLOUDS) & set(conns)
        ticks = conns["/ctrl_raw"].msgcount
        assert abs(ticks - metrics["sim_time_s"] / 0.2) < 15
    cmds = [m for _, m in messages(out / "bag", "/ctrl_raw")]
    assert all(isinstance(m, AckermannDriveStamped) and m.header.frame_id == "base_link" for m in cmds)
    assert max(m.drive.speed for m in cmds) > 0.5 and cmds[-1].drive.speed == 0.0
    assert max(abs(m.drive.steering_angle) for m in cmds) <= 0.5 + 1e-6
    size = sum(f.stat().st_size for f in (out / "bag").iterdir())
    assert f"{size / 1e6:.1f} MB" in stdout            # the bag's size is reported
    # every scan of the run is in the bag (the recorder queues deep: a busy machine dropped one)
    scans = sorted({round(seconds_of(m.header.stamp), 3) for _, m in messages(out / "bag", "/points_raw")})
    assert scans[0] == 0.0 and all(abs(b - a - 0.1) < 1e-6 for a, b in zip(scans, scans[1:])), scans


def test_every_frame_id_is_in_the_tf_tree_and_lidar_points_land_on_the_post(run):
    out, _ = run
    bag = out / "bag"
    buf = tf_buffer(bag)
    frames = buf.frames()
    assert {"map", "odom", "base_link", "trailer_link", "velodyne", "imu_link", "rear_left_wheel",
            "front_left_wheel", "trailer_left_wheel"} <= frames
    assert buf.parent["odom"] == "map" and buf.parent["base_link"] == "odom"      # REP 105
    used = {}
    for topic in TOPICS:
        if topic.frame == "-" or topic.name in DERIVED_CLOUDS:
            continue
        msgs = messages(bag, topic.name)[:50] if topic.name in _bag_topics(bag) else []
        for _, m in msgs:
            header = m.header if hasattr(m, "header") else m.markers[0].header if getattr(m, "markers", None) else None
            if header is not None:
                used.setdefault(header.frame_id, set()).add(topic.name)
                assert header.frame_id == topic.frame, (topic.name, header.frame_id)
            if hasattr(m, "child_frame_id"):
                used.setdefault(m.child_frame_id, set()).add(topic.name)
    assert {"map", "odom", "base_link", "velodyne", "imu_link"} <= set(used)
    assert set(used) <= frames, {f: used[f] for f in set(used) - frames}
    # map -> base_link through TF is where the simulator had the tractor (within localization error)
    checked = 0
    for _, gt in messages(bag, "/ground_truth/tractor_pose")[20::10]:
        t = seconds_of(gt.header.stamp)
        try:
            m = buf.lookup("map", "base_link", t)
        except LookupError:
            continue
        x, y, yaw = pose_xy_yaw(gt)
        assert math.hypot(m[0, 3] - x, m[1, 3] - y) < 0.05, t
        assert abs(math.remainder(math.atan2(m[1, 0], m[0, 0]) - yaw, 2 * math.pi)) < 0.02, t
        checked += 1
    assert checked >= 5
    # lidar points near the post, put on the map through map -> odom -> base_link -> trailer_link ->
    # velodyne, lie on the post's surface
    residuals = []
    for _, cloud in messages(bag, "/points_raw")[20::5]:
        t = seconds_of(cloud.header.stamp)
        try:
            m = buf.lookup("map", cloud.header.frame_id, t)
        except LookupError:
            continue
        pts = cloud_xyz(cloud, 10**6) @ m[:3, :3].T + m[:3, 3]
        r = np.hypot(pts[:, 0] - POST[0], pts[:, 1] - POST[1])
        near = r[(r < POST[2] + 0.5) & (pts[:, 2] > 0.2)]
        if len(near) > 20:
            residuals.append(np.median(np.abs(near - POST[2])))
    assert len(residuals) >= 5
    assert max(residuals) < 0.05, residuals


def _bag_topics(bag) -> set[str]:
    with Reader(bag) as reader:
        return {c.topic for c in reader.connections if c.msgcount > 0}


def test_every_node_reports_on_diagnostics(run):
    out, _ = run
    names, levels = set(), {}
    for _, msg in messages(out / "bag", "/diagnostics"):
        for st in msg.status:
            names.add(st.name)
            levels.setdefault(st.name, set()).add(int.from_bytes(st.level, "little"))
            keys = {kv.key for kv in st.values}
            if st.name.endswith("nmpc_planner: control") and "solve_time_ms_median" in keys:
                assert {"missed_deadlines", "solves", "solve_time_ms_max"} <= keys
            if st.name.endswith("ndt_localizer: localization") and "fitness" in keys:
                assert {"rmse", "latency_ms", "matched", "rejected"} <= keys
            if st.name.endswith("perception: obstacle detection") and "clusters" in keys:
                assert {"tracks", "processed", "dropped"} <= keys
    for node in ("sim_bridge", "ndt_localizer", "perception", "nmpc_planner", "waypoint_loader", "state_publisher"):
        assert any(n.split(":")[0] == node for n in names), (node, names)
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["diagnostics"]) == names


def test_an_independent_mcap_reader_decodes_the_bag(run):
    """The mcap project's own reader (not rosbags) reads the file: zstd chunks, embedded schemas
    (ackermann_msgs included) that decode every message."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out, _ = run
    (path,) = (out / "bag").glob("*.mcap")
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary.chunk_indexes and {c.compression for c in summary.chunk_indexes} == {"zstd"}
        schemas = {s.name for s in summary.schemas.values()}
        assert {"ackermann_msgs/msg/AckermannDriveStamped", "tf2_msgs/msg/TFMessage",
                "nav_msgs/msg/Odometry"} <= schemas
        counts: dict[str, int] = {}
        speeds, frames = [], set()
        for _, channel, _, decoded in reader.iter_decoded_messages(topics=["/ctrl_raw", "/tf", "/odom"]):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/ctrl_raw":
                speeds.append(decoded.drive.speed)
            elif channel.topic == "/tf":
                frames.update(tf.child_frame_id for tf in decoded.transforms)
    rosbags_counts = {t: len(messages(out / "bag", t)) for t in counts}
    assert counts == rosbags_counts and all(counts.values())
    assert max(speeds) > 0.5 and {"odom", "base_link", "trailer_link"} <= frames


def test_the_bag_replays_into_a_fresh_localizer_and_perception(run, tmp_path):
    """tt-play publishes the recorded sensors into a new ndt_localizer and perception (the run's own
    parameter files); their poses and obstacles are the recorded ones."""
    out, _ = run
    commands = (out / "logs" / "commands.txt").read_text().splitlines()
    dom = domain_id()
    probe = Probe(dom)
    poses, markers = {}, {}
    probe.node.create_subscription(PoseStamped, "/ndt_pose", lambda m: poses.__setitem__(
        round(seconds_of(m.header.stamp), 3), pose_xy_yaw(m)), 100)
    probe.node.create_subscription(MarkerArray, "/detection/lidar_detector/objects", lambda m: markers.__setitem__(
        round(seconds_of(m.markers[0].header.stamp), 3), obstacles_from_markers(m)) if m.markers else None, 100)
    procs = {}
    try:
        for node in ("ndt_localizer", "perception"):
            (cmd,) = [c for c in commands if c.split()[0].endswith("/" + node)]
            # (the run started them unconfigured for its lifecycle_manager; alone, they bring themselves up)
            args = cmd.split()[2:]
            assert args[-2:] == list(MANAGED)
            procs[node] = start(node, dom, *args[:-2], log=tmp_path / f"{node}.log")
        # the probe hears both nodes before the first message goes out
        assert probe.spin_until(lambda: probe.node.count_publishers("/ndt_pose") >= 1 and probe.node.count_publishers(
            "/detection/lidar_detector/objects") >= 1, 120.0), "the nodes did not come up"
        probe.spin_for(1.0)
        log = tmp_path / "tt-play.log"
        with open(log, "w") as f:
            play = subprocess.Popen([str(BIN / "tt-play"), str(out / "bag"), "--wait-for", "ndt_localizer",
                                     "--wait-for", "perception"], env=env_for(dom), stdout=f, stderr=subprocess.STDOUT)
            assert probe.spin_until(lambda: play.poll() is not None, 300.0), "tt-play did not finish"
        probe.spin_for(1.0)
        text = log.read_text()
        assert play.returncode == 0, text
        assert "answered by ['ndt_localizer', 'perception']" in text, text
    finally:
        for p in procs.values():
            stop(p)
        probe.close()
    recorded_poses = {round(seconds_of(m.header.stamp), 3): pose_xy_yaw(m) for _, m in messages(out / "bag", "/ndt_pose")}
    common = set(recorded_poses) & set(poses)
    assert len(common) >= 0.95 * len(recorded_poses) > 50
    worst = max(math.hypot(poses[k][0] - recorded_poses[k][0], poses[k][1] - recorded_poses[k][1]) for k in common)
    print(f"replay: {len(common)} of {len(recorded_poses)} recorded poses, worst position difference {worst:.2e} m")
    assert worst < 0.01, worst
    recorded = {round(seconds_of(m.markers[0].header.stamp), 3): obstacles_from_markers(m)
                for _, m in messages(out / "bag", "/detection/lidar_detector/objects") if m.markers}
    common = [k for k in set(recorded) & set(markers) if recorded[k] is not None and markers[k] is not None]
    assert len(common) >= 0.95 * len(recorded) > 50, (sorted(set(recorded) - set(markers)), text[-2000:])
    worst = 0.0
    for k in common:
        a, b = np.asarray(recorded[k]), np.asarray(markers[k])
        assert a.shape == b.shape, k
        if len(a):
            worst = max(worst, float(np.abs(a - b).max()))
    print(f"replay: {len(common)} of {len(recorded)} recorded obstacle sets, worst x/y/radius difference {worst:.2e} m")
    assert worst < 0.01, worst


def _replay_stack(out, tmp_path, name: str, *args) -> tuple[subprocess.CompletedProcess, dict]:
    report = tmp_path / f"{name}.json"
    # on a timeout, SIGTERM to its process group: tt-play and the nodes it started stop
    res = run_stopping_cleanly([str(BIN / "tt-play"), str(out / "bag"), "--stack", "--logs", str(tmp_path / name),
                                "--json", str(report), *args], timeout=600, env=env_for(domain_id()))
    assert report.exists(), res.stdout[-3000:] + res.stderr[-3000:]
    return res, json.loads(report.read_text())


def test_the_bag_replayed_through_the_whole_stack_gives_the_recorded_commands(run, tmp_path):
    """tt-play --stack: a fresh localizer, perception and planner (the run's own commands) fed the
    recorded sensors and path in lockstep command the same speed and steering at every tick, to the
    bit; and the comparison can fail: the same replay with the planner's speed_max halved parts from
    the recorded commands."""
    out, _ = run
    res, same = _replay_stack(out, tmp_path, "same")
    print(res.stdout.strip().splitlines()[-1])
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert same["recorded"] == same["replayed"] > 40 and not same["missing"]
    assert same["speed_max_diff"] == 0.0 and same["steering_max_diff"] == 0.0 and same["first_parted_s"] is None
    assert same["exit_codes"] == {"ndt_localizer": 0, "perception": 0, "nmpc_planner": 0}
    # a run copied with a planner whose speed_max is 0.5 m/s instead of 1
    other = tmp_path / "capped"
    (other / "logs").mkdir(parents=True)
    (other / "capped.yaml").write_text("/**/nmpc_planner:\n  ros__parameters:\n    planner:\n      speed_max: 0.5\n")
    lines = [ln + (f" --params-file {other / 'capped.yaml'}" if ln.split()[0].endswith("/nmpc_planner") else "")
             for ln in (out / "logs" / "commands.txt").read_text().splitlines()]
    assert sum("capped.yaml" in ln for ln in lines) == 1
    (other / "logs" / "commands.txt").write_text("\n".join(lines) + "\n")
    res, parted = _replay_stack(out, tmp_path, "capped", "--run", str(other))
    print(res.stdout.strip().splitlines()[-1])
    assert res.returncode == 1 and "parted first at" in res.stdout, res.stdout[-3000:]
    # the recorded mission reaches 1 m/s: half of it is missing where the cap holds
    assert parted["speed_max_diff"] > 0.4 and parted["first_parted_s"] is not None and not parted["missing"]
    assert parted["at_parting"]["replayed"] != parted["at_parting"]["recorded"]


def test_a_stack_replay_refuses_a_bag_without_its_run(tmp_path):
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    res = subprocess.run([str(BIN / "tt-play"), str(tmp_path / "bag"), "--stack"], capture_output=True, text=True,
                         timeout=60, env=env_for(domain_id()))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines() == [f"tt-play: error: --stack: no {tmp_path / 'logs' / 'commands.txt'} "
                                               "(the commands of the tt-bringup run that recorded the bag); give "
                                               "the run's directory with --run"], res.stderr


def test_a_lockstep_run_repeats_to_the_millimetre(run, tmp_path):
    """The same scenario again, without recording: in lockstep every node sees the same data (the
    simulator re-sends its first messages unchanged, the planner takes the inputs of its tick's time,
    the metrics end at the tick that ended the mission, open3d runs on one thread, the simulator
    starts once the monitor hears the stack's outputs), so the metrics repeat to the last bits, not
    only to the millimetre, the localization figures included."""
    out, _ = run
    again = tmp_path / "again"
    res = subprocess.run([str(BIN / "tt-bringup"), str(SHORT), "--out", str(again), "--wall-timeout", "300",
                          "--domain-id", str(domain_id())], capture_output=True, text=True, timeout=420,
                         env=env_for(0))
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    first = json.loads((out / "metrics.json").read_text())
    second = json.loads((again / "metrics.json").read_text())
    assert first["steps"] == second["steps"] and first["outcome"] == second["outcome"] == "goal"
    for key in ("path_max_error_m", "path_rmse_m", "final_position_error_m", "max_abs_hitch_rad",
                "min_clearance_m", "localization_rmse_m", "localization_max_m", "localization_samples"):
        assert first.get(key) == second.get(key), (key, first.get(key), second.get(key))


def test_the_stack_bench_reads_back_each_nodes_inputs(run):
    """tt-bench-stack replays each node's algorithm on what the run's bag recorded: every scan once (the
    start-up re-sends dropped), the lidar pose the localizer published for it, the commands and the
    planner's solve times."""
    from evaluation import stack_bench

    out, _ = run
    bag = stack_bench.read_bag(out / "bag")
    stamps = [t for t, _ in bag["scans"]]
    recorded = {round(seconds_of(m.header.stamp), 6) for _, m in messages(out / "bag", "/points_raw")}
    assert stamps == sorted(set(stamps)) and len(stamps) == len(recorded)
    assert all(xyz.ndim == 2 and xyz.shape[1] == 3 and len(xyz) > 1000 for _, xyz in bag["scans"])
    # every lidar pose the localizer published, under its scan's stamp (a loaded localizer may skip a
    # scan between control ticks: the lockstep waits only for the ticks' poses)
    published = {round(seconds_of(m.header.stamp), 6) for _, m in messages(out / "bag", "/ndt/lidar_pose")}
    assert {round(t, 6) for t in bag["lidar_poses"]} == published, sorted(published ^ set(bag["lidar_poses"]))
    assert len(published & recorded) >= 0.5 * len(stamps), (len(published), len(recorded))
    assert len(bag["commands"]) == len(messages(out / "bag", "/ctrl_raw"))
    assert len(bag["solve_s"]) > 0.5 * len(bag["commands"]) and min(bag["solve_s"]) > 0.0
    with Reader(out / "bag") as reader:
        assert len(bag["messages"]) == reader.message_count                        # the recorder compresses all
