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

``--stack``: the whole stack replayed as a regression test. tt-play starts a fresh localizer,
perception and planner with the commands of the tt-bringup run that recorded the bag (``--run``,
default the bag's parent: its ``logs/commands.txt``), plays the sensors and the planner's inputs
(``/global_path``, ``/goal_pose``, ``/speed_limit``, ``/initialpose``) in the order of their own
stamps, and, as the simulator's lockstep does, sends nothing stamped after a recorded command's
tick until the fresh planner has answered that tick. It then compares the fresh ``/ctrl_raw`` with
the recorded one: the largest speed and steering difference and the first tick where they part
by more than ``--tolerance``. Exit status 1 when they part or a command is missing.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

from tt_common.topics import BY_NAME, RAW_SENSORS, SCAN_DONE_TOPIC

STACK_NODES = ("ndt_localizer", "perception", "nmpc_planner")
"""What ``--stack`` replays: the nodes between the sensors and the commands."""
SCAN_CONSUMERS = STACK_NODES[:2]
"""The replayed nodes that answer each scan (lockstep/scan_done)."""
STACK_INPUTS = ("/global_path", "/goal_pose", "/speed_limit", "/initialpose")
"""The planner's and localizer's inputs besides the sensors, played with ``--stack`` when in the bag."""


def _fail(message: str) -> int:
    print(f"tt-play: error: {message}", file=sys.stderr)
    return 2


class _ReplayError(Exception):
    """A stack replay that cannot go on (the planner not up, a tick without a command)."""


def stack_commands(run: Path) -> dict[str, list[str]]:
    """The command of each of :data:`STACK_NODES` in the tt-bringup run ``run`` (its
    ``logs/commands.txt``), as a replay starts it: by itself (without the run's lifecycle_manager)
    and without the run's fault relays (the node publishes on its topic itself). ValueError if absent."""
    path = run / "logs" / "commands.txt"
    if not path.is_file():
        raise ValueError(f"no {path} (the commands of the tt-bringup run that recorded the bag); give the run's "
                         "directory with --run")
    lines = [ln.split() for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    commands = {}
    for node in STACK_NODES:
        cmd = next((c for c in lines if Path(c[0]).name == node), None)     # the first: restarts come later
        if cmd is None:
            raise ValueError(f"{path} has no command of {node}")
        out, i = [], 0
        while i < len(cmd):
            if (cmd[i] == "-r" and i + 1 < len(cmd) and cmd[i + 1].endswith("/raw")
                    or cmd[i:i + 2] == ["-p", "autostart:=false"]):
                i += 2
                continue
            out.append(cmd[i])
            i += 1
        commands[node] = out
    return commands


def _ns(stamp) -> int:
    """A builtin_interfaces Time in nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _without_map_tf(msg, args):
    """A /tf message without the transforms from the map frame (the replayed localizer publishes its
    own) unless ``--keep-map-tf``; None when nothing is left."""
    if not args.keep_map_tf:
        msg.transforms = [tf for tf in msg.transforms if tf.header.frame_id != args.map_frame]
    return msg if msg.transforms else None


def _order_key(topic: str, msg, bag_ns: int) -> int:
    """When a message goes out in a stack replay [ns]: a sensor's own stamp (the clock's time, the newest
    transform's), latched topics first, the other inputs at the time they were recorded."""
    if topic == "/clock":
        return _ns(msg.clock)
    if topic in BY_NAME and BY_NAME[topic].qos == "latched":
        return -1
    if topic == "/tf":
        return max((_ns(tf.header.stamp) for tf in msg.transforms), default=bag_ns)
    if topic in RAW_SENSORS and hasattr(msg, "header"):
        return _ns(msg.header.stamp)
    return bag_ns


def compare_commands(recorded: dict[int, tuple[float, float]], replayed: dict[int, tuple[float, float]],
                     tolerance: float) -> dict:
    """Recorded against replayed commands, both {tick stamp [ms]: (speed, steering)}."""
    common = sorted(set(recorded) & set(replayed))
    dv = [abs(recorded[k][0] - replayed[k][0]) for k in common]
    ds = [abs(recorded[k][1] - replayed[k][1]) for k in common]
    parted = next((k for k, a, b in zip(common, dv, ds) if max(a, b) > tolerance), None)
    return {"recorded": len(recorded), "replayed": len(common), "missing": sorted(set(recorded) - set(replayed)),
            "speed_max_diff": max(dv, default=0.0), "steering_max_diff": max(ds, default=0.0),
            "first_parted_s": None if parted is None else parted / 1000.0,
            "at_parting": None if parted is None else {"recorded": recorded[parted], "replayed": replayed[parted]}}


class _Player:
    """The publishing side of a replay: a node with a publisher per topic (its recorded QoS), the
    scan consumers' answers, and spinning until something holds."""

    def __init__(self, in_bag: dict, topics: Sequence[str]):
        import rclpy
        from evaluation.recorder import get_message
        from tt_common.ros.lockstep import ScanAnswers
        from tt_common.ros.node import GuardedExecutor, LeanNode, make_executor
        from tt_common.ros.qos import QOS

        rclpy.init(args=["tt-play"])
        self.rclpy = rclpy
        self.node = LeanNode("tt_play")
        self.executor = GuardedExecutor(make_executor(), self.node.get_logger().warn)
        self.executor.add_node(self.node)
        self.pubs, self.classes = {}, {}
        for t in topics:
            self.classes[t] = get_message(in_bag[t].msgtype)
            self.pubs[t] = self.node.create_publisher(self.classes[t], t, QOS[BY_NAME[t].qos] if t in BY_NAME
                                                      else QOS["reliable"])
        self.answers = ScanAnswers(self.node, "/" + SCAN_DONE_TOPIC)
        self.first_scan = True
        self.timeouts = 0

    def spin_until(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline or not self.rclpy.ok():
                return False
            self.executor.spin_once(timeout_sec=0.002)
        return True

    def wait_for_nodes(self, names: Sequence[str], timeout: float) -> None:
        if not self.spin_until(lambda: set(names) <= set(self.node.get_node_names()), timeout):
            print(f"tt-play: warning: {sorted(set(names) - set(self.node.get_node_names()))} not up after "
                  f"{timeout} s; playing anyway", file=sys.stderr)
        if "/points_raw" in self.pubs:
            self.spin_until(lambda: self.pubs["/points_raw"].get_subscription_count() >= len(names), timeout)
        self.spin_until(lambda: False, 0.5)       # let discovery settle both ways

    def scan_answered(self, msg, wait_for: Sequence[str], timeout: float, startup_timeout: float) -> None:
        """After a scan: wait for the answers of ``wait_for`` and every other node that has answered one."""
        from tt_common.ros.conversions import seconds_of

        t = seconds_of(msg.header.stamp)
        expected = set(wait_for) | set(self.answers.newest)
        done = lambda: all(self.answers.has(w, t) for w in expected)  # noqa: E731
        if self.first_scan:
            # the first scan may reach a consumer before its subscription is matched, and its first
            # match takes longest: re-send it until every expected node has answered
            deadline = time.monotonic() + startup_timeout
            while not self.spin_until(done, 1.0) and time.monotonic() < deadline:
                self.pubs["/points_raw"].publish(msg)
            self.first_scan = False
        if not self.spin_until(done, timeout):
            self.timeouts += 1

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def _play(args, reader, in_bag: dict, topics: Sequence[str]) -> int:
    from rclpy.serialization import deserialize_message

    player = _Player(in_bag, topics)
    counts = {t: 0 for t in topics}
    try:
        if args.wait_for:
            player.wait_for_nodes(args.wait_for, args.startup_timeout)
        wall0, bag0 = time.monotonic(), None
        for conn, stamp, raw in reader.messages(connections=[in_bag[t] for t in topics]):
            if bag0 is None:
                bag0 = stamp
            if args.rate > 0:
                ahead = (stamp - bag0) * 1e-9 / args.rate - (time.monotonic() - wall0)
                if ahead > 0:
                    player.spin_until(lambda: False, ahead)
            msg = deserialize_message(raw, player.classes[conn.topic])
            if conn.topic == "/tf" and _without_map_tf(msg, args) is None:
                continue
            player.pubs[conn.topic].publish(msg)
            counts[conn.topic] += 1
            if conn.topic == "/points_raw" and args.rate == 0:
                player.scan_answered(msg, args.wait_for, args.timeout, args.startup_timeout)
            elif counts[conn.topic] % 20 == 0:
                player.executor.spin_once(timeout_sec=0.0)
        if "/points_raw" in player.pubs and args.rate == 0:      # the last scan's answers
            player.spin_until(lambda: False, 0.2)
    except KeyboardInterrupt:
        pass
    finally:
        reader.close()
        player.close()
    print(f"tt-play: {sum(counts.values())} messages on {len(topics)} topics; scan answers timed out "
          f"{player.timeouts} times; answered by {sorted(player.answers.newest) or 'nobody'}")
    for t, n in counts.items():
        print(f"  {t}: {n}")
    return 0


def _play_stack(args, reader, in_bag: dict, commands: dict[str, list[str]], logs: Path) -> int:
    from ackermann_msgs.msg import AckermannDriveStamped
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String
    from tt_common.ros.qos import LATCHED, QOS

    topics = [t for t in (*RAW_SENSORS, *STACK_INPUTS) if t in in_bag]
    ms = lambda stamp: int(round(_ns(stamp) / 1e6))  # noqa: E731   tick stamps as ms keys
    recorded: dict[int, tuple[float, float]] = {}
    messages = []
    for conn, stamp, raw in reader.messages(connections=[in_bag[t] for t in (*topics, "/ctrl_raw")]):
        if conn.topic == "/ctrl_raw":
            cmd = deserialize_message(raw, AckermannDriveStamped)
            recorded[ms(cmd.header.stamp)] = (
                cmd.drive.speed, cmd.drive.steering_angle)
        else:
            messages.append((conn.topic, stamp, raw))
    reader.close()
    player = _Player(in_bag, topics)
    decoded = []
    for topic, stamp, raw in messages:
        msg = deserialize_message(raw, player.classes[topic])
        if topic == "/tf" and _without_map_tf(msg, args) is None:
            continue
        decoded.append((_order_key(topic, msg, stamp), topic, msg))
    decoded.sort(key=lambda m: m[0])      # stable: messages of one stamp keep the order they were recorded in
    replayed: dict[int, tuple[float, float]] = {}
    player.node.create_subscription(AckermannDriveStamped, "/ctrl_raw", lambda m: replayed.__setitem__(
        ms(m.header.stamp), (m.drive.speed, m.drive.steering_angle)),
        QOS["reliable"])
    mission = {"text": ""}
    player.node.create_subscription(String, "/nmpc/mission", lambda m: mission.__setitem__("text", m.data), LATCHED)
    logs.mkdir(parents=True, exist_ok=True)
    procs = {}
    signal.signal(signal.SIGTERM, signal.default_int_handler)     # stopped like a Ctrl-C: the nodes with it
    ticks = sorted(recorded)
    ended = ""
    # the messages of the first stamp: re-sent until the planner's first command, as the simulator does
    first = min((key for key, _, _ in decoded if key >= 0), default=0)
    first_group = [(topic, msg) for key, topic, msg in decoded if key == first]
    try:
        for node, cmd in commands.items():
            # in this process group: a Ctrl-C or a SIGTERM to the group reaches them too
            with open(logs / f"{node}.log", "w") as log:
                procs[node] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        player.wait_for_nodes(SCAN_CONSUMERS, args.startup_timeout)
        if not player.spin_until(lambda: mission["text"] not in ("", "inactive"), args.startup_timeout):
            dead = {n: p.returncode for n, p in procs.items() if p.poll() is not None}
            raise _ReplayError(f"the planner is not active after {args.startup_timeout} s"
                               + (f" (exited: {dead})" if dead else ""))
        next_tick = 0

        def answered(k: int) -> bool:
            if not replayed and time.monotonic() - answered.sent > 0.5:
                for topic, msg in first_group:
                    player.pubs[topic].publish(msg)
                answered.sent = time.monotonic()
            return k in replayed
        answered.sent = time.monotonic()

        for key, topic, msg in decoded:
            # like the simulator's lockstep: nothing later than a recorded tick before the planner's command of it
            while next_tick < len(ticks) and ticks[next_tick] < key / 1e6 - 0.5:
                if not player.spin_until(lambda: answered(ticks[next_tick]), args.command_timeout):
                    raise _ReplayError(f"no command of the tick at {ticks[next_tick] / 1000:.3f} s within "
                                       f"{args.command_timeout} s")
                next_tick += 1
            player.pubs[topic].publish(msg)
            if topic == "/points_raw":
                player.scan_answered(msg, SCAN_CONSUMERS, args.timeout, args.startup_timeout)
            else:
                player.executor.spin_once(timeout_sec=0.0)
        for k in ticks[next_tick:]:
            if not player.spin_until(lambda: answered(k), args.command_timeout):
                raise _ReplayError(f"no command of the tick at {k / 1000:.3f} s within {args.command_timeout} s")
        player.spin_until(lambda: False, 0.2)
    except KeyboardInterrupt:
        pass
    except _ReplayError as exc:
        ended = str(exc)
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in procs.values():
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
        player.close()
    result = compare_commands(recorded, replayed, args.tolerance)
    result["ended"] = ended or "played"
    result["scan_timeouts"] = player.timeouts
    result["exit_codes"] = {n: p.returncode for n, p in procs.items()}
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))
    same = not result["missing"] and result["first_parted_s"] is None
    if ended:
        print(f"tt-play: the replay ended early: {ended}; node logs in {logs}", file=sys.stderr)
    print(f"tt-play: /ctrl_raw: {result['replayed']} of {result['recorded']} recorded ticks replayed; speed max "
          f"difference {result['speed_max_diff']:.3g} m/s, steering {result['steering_max_diff']:.3g} rad; "
          + ("the same commands" if same else
             f"{len(result['missing'])} missing" if result["first_parted_s"] is None else
             f"parted first at {result['first_parted_s']:.3f} s (recorded speed, steering "
             f"{result['at_parting']['recorded']}, replayed {result['at_parting']['replayed']})")
          + f"; node logs in {logs}")
    return 0 if same else 1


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
    parser.add_argument("--stack", action="store_true", help="replay into a fresh localizer, perception and "
                        "planner and compare their commands with the recorded ones")
    parser.add_argument("--run", metavar="DIR", help="with --stack: the tt-bringup run that recorded the bag "
                        "(default: the bag's parent)")
    parser.add_argument("--logs", metavar="DIR", help="with --stack: where the nodes' logs go (default: RUN/replay)")
    parser.add_argument("--tolerance", type=float, default=1e-9, help="with --stack: the largest speed [m/s] or "
                        "steering [rad] difference counted as the same command")
    parser.add_argument("--command-timeout", type=float, default=30.0, help="with --stack: wall seconds to wait "
                        "for the planner's command of a tick")
    parser.add_argument("--json", metavar="FILE", help="with --stack: write the comparison there")
    args = parser.parse_args(argv)
    bag = Path(args.bag)
    if not (bag / "metadata.yaml").is_file():
        return _fail(f"{str(bag)!r} is not a rosbag2 directory (no metadata.yaml)")
    if not (args.rate >= 0 and math.isfinite(args.rate)):
        return _fail(f"--rate: must be 0 or a positive factor, got {args.rate}")
    for name in ("timeout", "command_timeout"):
        if not (getattr(args, name) > 0 and math.isfinite(getattr(args, name))):
            return _fail(f"--{name.replace('_', '-')}: must be > 0 s, got {getattr(args, name)}")
    if not (args.tolerance >= 0 and math.isfinite(args.tolerance)):
        return _fail(f"--tolerance: must be >= 0, got {args.tolerance}")
    if args.stack and (args.topics or args.rate or args.wait_for):
        return _fail("--stack: plays its own topics in lockstep with the nodes it starts; --topics, --rate and "
                     "--wait-for do not apply")
    commands = None
    if args.stack:
        run = Path(args.run) if args.run else bag.resolve().parent
        try:
            commands = stack_commands(run)
        except ValueError as exc:
            return _fail(f"--stack: {exc}")

    from rosbags.rosbag2 import Reader
    try:
        reader = Reader(bag)
        reader.open()
    except Exception as exc:  # rosbags raises its own error types for unreadable bags
        return _fail(f"{bag}: cannot be read: {exc}")
    in_bag = {c.topic: c for c in reader.connections}
    if args.stack:
        if "/ctrl_raw" not in in_bag or "/points_raw" not in in_bag:
            reader.close()
            return _fail(f"--stack: the bag has no {'/ctrl_raw' if '/ctrl_raw' not in in_bag else '/points_raw'} "
                         "to replay against")
        return _play_stack(args, reader, in_bag, commands, Path(args.logs) if args.logs else run / "replay")
    topics = args.topics or [t for t in RAW_SENSORS if t in in_bag]
    missing = [t for t in topics if t not in in_bag]
    if missing:
        reader.close()
        return _fail(f"--topics: not in the bag: {missing}; the bag has {sorted(in_bag)}")
    return _play(args, reader, in_bag, topics)


if __name__ == "__main__":
    raise SystemExit(main())
