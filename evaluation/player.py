"""``tt-play BAG``: publish a recorded bag's sensor topics again, with ``/clock``.

By default the raw sensors and the frame tree (``tt_common.topics.RAW_SENSORS``) go out, so a
fresh ``ndt_localizer`` and ``perception`` rebuild what the recorded ones published; the bag's
``map -> ...`` transforms (the recorded localizer's output) are left out unless
``--keep-map-tf``. Messages go out in the order they were recorded, with each topic's
recorded QoS.

Pacing: ``--rate 0`` (the default) plays as fast as the scan consumers answer: after each
``/points_raw`` it waits until the ``--wait-for`` nodes and every other node that has answered a
scan on ``lockstep/scan_done`` have answered this one (``--timeout`` wall seconds at most; the
first scan is re-sent each second until they have), which is how the simulator's lockstep runs;
a replay is then the same whatever the machine's speed. ``--rate R`` plays at R
times the recorded pace instead. ``--wait-for NODE`` (repeatable) waits until those nodes are
up and subscribed before the first message.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Sequence

from tt_common.topics import BY_NAME, RAW_SENSORS, SCAN_DONE_TOPIC


def _fail(message: str) -> int:
    print(f"tt-play: error: {message}", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tt-play", description=__doc__.splitlines()[0])
    parser.add_argument("bag", help="rosbag2 directory (with metadata.yaml), MCAP or sqlite3")
    parser.add_argument("--topics", nargs="+", help=f"topics to publish (default: those of {', '.join(RAW_SENSORS)} "
                                                    "in the bag)")
    parser.add_argument("--rate", type=float, default=0.0, help="0: as fast as the scan consumers answer "
                        "(default); R > 0: R times the recorded pace")
    parser.add_argument("--timeout", type=float, default=5.0, help="wall seconds to wait for a scan's answers")
    parser.add_argument("--wait-for", action="append", default=[], metavar="NODE",
                        help="node name to wait for before playing (repeatable)")
    parser.add_argument("--startup-timeout", type=float, default=60.0, help="wall seconds to wait for --wait-for")
    parser.add_argument("--keep-map-tf", action="store_true", help="also publish the bag's transforms whose parent "
                        "is the map frame (off: the localizer being replayed publishes them)")
    parser.add_argument("--map-frame", default="map")
    args = parser.parse_args(argv)
    bag = Path(args.bag)
    if not (bag / "metadata.yaml").is_file():
        return _fail(f"{str(bag)!r} is not a rosbag2 directory (no metadata.yaml)")
    if not (args.rate >= 0 and math.isfinite(args.rate)):
        return _fail(f"--rate: must be 0 or a positive factor, got {args.rate}")
    if not (args.timeout > 0 and math.isfinite(args.timeout)):
        return _fail(f"--timeout: must be > 0 s, got {args.timeout}")

    from rosbags.rosbag2 import Reader
    try:
        reader = Reader(bag)
        reader.open()
    except Exception as exc:  # rosbags raises its own error types for unreadable bags
        return _fail(f"{bag}: cannot be read: {exc}")
    in_bag = {c.topic: c for c in reader.connections}
    topics = args.topics or [t for t in RAW_SENSORS if t in in_bag]
    missing = [t for t in topics if t not in in_bag]
    if missing:
        reader.close()
        return _fail(f"--topics: not in the bag: {missing}; the bag has {sorted(in_bag)}")

    import rclpy
    from rclpy.serialization import deserialize_message
    from evaluation.recorder import get_message
    from tt_common.ros.conversions import seconds_of
    from tt_common.ros.lockstep import ScanAnswers
    from tt_common.ros.node import LeanNode, make_executor
    from tt_common.ros.qos import QOS

    rclpy.init(args=["tt-play"])
    node = LeanNode("tt_play")
    executor = make_executor()
    executor.add_node(node)
    pubs, classes = {}, {}
    for t in topics:
        conn = in_bag[t]
        classes[t] = get_message(conn.msgtype)
        qos = QOS[BY_NAME[t].qos] if t in BY_NAME else QOS["reliable"]
        pubs[t] = node.create_publisher(classes[t], t, qos)
    answers = ScanAnswers(node, "/" + SCAN_DONE_TOPIC)

    def spin_until(predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline or not rclpy.ok():
                return False
            executor.spin_once(timeout_sec=0.002)
        return True

    counts = {t: 0 for t in topics}
    timeouts = 0
    try:
        if args.wait_for:
            up = spin_until(lambda: set(args.wait_for) <= set(node.get_node_names()), args.startup_timeout)
            if not up:
                print(f"tt-play: warning: {sorted(set(args.wait_for) - set(node.get_node_names()))} not up after "
                      f"{args.startup_timeout} s; playing anyway", file=sys.stderr)
            if "/points_raw" in pubs:
                spin_until(lambda: pubs["/points_raw"].get_subscription_count() >= len(args.wait_for),
                           args.startup_timeout)
            spin_until(lambda: False, 0.5)       # let discovery settle both ways
        wall0, bag0 = time.monotonic(), None
        first_scan = True
        connections = [in_bag[t] for t in topics]
        for conn, stamp, raw in reader.messages(connections=connections):
            if bag0 is None:
                bag0 = stamp
            if args.rate > 0:
                ahead = (stamp - bag0) * 1e-9 / args.rate - (time.monotonic() - wall0)
                if ahead > 0:
                    spin_until(lambda: False, ahead)
            msg = deserialize_message(raw, classes[conn.topic])
            if conn.topic == "/tf" and not args.keep_map_tf:
                msg.transforms = [tf for tf in msg.transforms if tf.header.frame_id != args.map_frame]
                if not msg.transforms:
                    continue
            pubs[conn.topic].publish(msg)
            counts[conn.topic] += 1
            if conn.topic == "/points_raw" and args.rate == 0:
                t = seconds_of(msg.header.stamp)
                # the --wait-for nodes and every other node that has answered a scan
                expected = set(args.wait_for) | set(answers.newest)
                done = lambda: all(answers.has(w, t) for w in expected)  # noqa: E731
                if first_scan:
                    # the first scan may reach a consumer before its subscription is matched, and its
                    # first match takes longest: re-send it until every expected node has answered
                    deadline = time.monotonic() + args.startup_timeout
                    while not spin_until(done, 1.0) and time.monotonic() < deadline:
                        pubs[conn.topic].publish(msg)
                    first_scan = False
                if not spin_until(done, args.timeout):
                    timeouts += 1
            elif counts[conn.topic] % 20 == 0:
                executor.spin_once(timeout_sec=0.0)
        if "/points_raw" in pubs and args.rate == 0:      # the last scan's answers
            spin_until(lambda: False, 0.2)
    except KeyboardInterrupt:
        pass
    finally:
        reader.close()
        node.destroy_node()
        rclpy.try_shutdown()
    total = sum(counts.values())
    print(f"tt-play: {total} messages on {len(topics)} topics; scan answers timed out {timeouts} times; "
          f"answered by {sorted(answers.newest) or 'nobody'}")
    for t, n in counts.items():
        print(f"  {t}: {n}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
