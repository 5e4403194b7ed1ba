"""The two rclpy executors side by side, as the nodes use them (``tt_common.ros.node.make_executor``).

1. CPU per message: one process publishes a std_msgs/Header and spins a subscriber of it on the main
   thread (``spin_once``), 2,000 times, with each executor.
2. A one-second timer on a sim-time clock while ``/clock`` advances 10 ms per spin: when it fires.

Run: ``.venv/bin/python scripts/executor_check.py`` (a few seconds; ROS_DOMAIN_ID as set).
"""

from __future__ import annotations

import time

import rclpy
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from tt_common.ros.node import LeanNode, make_executor

MESSAGES = 2000


def per_message(kind: str) -> float:
    """CPU microseconds per message published and taken."""
    pub_node, sub_node = LeanNode("check_pub"), LeanNode("check_sub")
    got = []
    sub_node.create_subscription(Header, "executor_check", got.append, 10)
    pub = pub_node.create_publisher(Header, "executor_check", 10)
    executor = make_executor(kind)
    executor.add_node(sub_node)
    end = time.monotonic() + 1.0          # discovery
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)
    start = time.process_time()
    for i in range(MESSAGES):
        pub.publish(Header(frame_id=str(i)))
        executor.spin_once(timeout_sec=0.01)
    cpu = time.process_time() - start
    executor.shutdown()
    pub_node.destroy_node()
    sub_node.destroy_node()
    if len(got) < MESSAGES * 0.99:
        raise RuntimeError(f"{kind}: only {len(got)} of {MESSAGES} messages taken")
    return 1e6 * cpu / MESSAGES


def sim_time_timer(kind: str) -> list[float]:
    """The sim times [s] at which a 1 s timer on a sim-time clock fired over 3 s of /clock."""
    clock_node = LeanNode("check_clock")
    node = LeanNode("check_timer", parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)])
    fired = []
    node.create_timer(1.0, lambda: fired.append(node.get_clock().now().nanoseconds * 1e-9))
    pub = clock_node.create_publisher(Clock, "/clock", 10)
    executor = make_executor(kind)
    executor.add_node(node)
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)
    for k in range(1, 301):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(k * 10_000_000, 1_000_000_000)
        pub.publish(msg)
        executor.spin_once(timeout_sec=0.005)
    executor.shutdown()
    node.destroy_node()
    clock_node.destroy_node()
    return [round(t, 2) for t in fired]


def main() -> int:
    rclpy.init()
    try:
        cost = {kind: per_message(kind) for kind in ("single", "events")}
        for kind, us in cost.items():
            print(f"{kind:7s} {us:6.1f} us CPU per message published and taken")
        print(f"events / single: {cost['events'] / cost['single']:.2f}")
        for kind in ("single", "events"):
            print(f"{kind:7s} a 1 s sim-time timer fired at sim t = {sim_time_timer(kind)}")
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
