"""``tt-fault-relay``: a topic relay that injects faults (issue 7), placed by ``tt-bringup --fault``.

The producer's output is remapped to ``<topic>/raw``; this node republishes it on ``<topic>``
after dropping a fraction of the messages, delaying them (sim time, once it runs), adding position noise
(poses), or stalling entirely during a window. Seeded, so a faulty run repeats.
"""

from __future__ import annotations

import collections
from typing import Sequence

import numpy as np
from rosgraph_msgs.msg import Clock

from evaluation.recorder import get_message
from tt_common.ros.node import LeanNode, ParamError, declare, run_node
from tt_common.ros.qos import QOS
from tt_common.ros.conversions import seconds_of
from tt_common.topics import BY_NAME


class FaultRelay(LeanNode):
    def __init__(self, args: Sequence[str] | None = None):
        super().__init__("tt_fault_relay")
        # read once at start-up: every parameter is read-only, so `ros2 param set` is refused, not ignored
        d = lambda *a, **k: declare(self, *a, **k, read_only=True)  # noqa: E731
        self.topic = d("topic", "", "topic to disturb: its producer publishes on <topic>/raw")
        if self.topic not in BY_NAME:
            raise ParamError(f"parameter 'topic': unknown topic {self.topic!r}")
        self.drop = d("drop", 0.0, "fraction of messages dropped", low=0.0, high=1.0)
        self.delay = d("delay", 0.0, "sim seconds each message is held", low=0.0, high=10.0)
        self.noise = d("noise", 0.0, "std of the position noise added to poses [m]", low=0.0, high=10.0)
        self.start = d("start", 0.0, "sim time the fault starts [s]", low=0.0, high=1e6)
        self.duration = d("duration", 1e6, "how long it lasts [s]", low=0.0, high=1e9)
        self.stall = d("stall", False, "drop everything during the window (a stalled producer)")
        self.rng = np.random.default_rng(d("seed", 0, "seed", low=0, high=2**31 - 1))
        info = BY_NAME[self.topic]
        self.msg_type = get_message(info.type)
        self.is_pose = info.type == "geometry_msgs/msg/PoseStamped"
        self.pub = self.create_publisher(self.msg_type, self.topic, QOS[info.qos])
        self.create_subscription(self.msg_type, self.topic + "/raw", self._on_msg, QOS[info.qos])
        self.create_subscription(Clock, "/clock", self._on_clock, 10)
        self.now = 0.0
        self.held: collections.deque = collections.deque()
        self.counts = {"in": 0, "out": 0, "dropped": 0}

    def _active(self) -> bool:
        return self.start <= self.now < self.start + self.duration

    def _on_msg(self, msg) -> None:
        self.counts["in"] += 1
        if self._active():
            if self.stall or (self.drop > 0 and self.rng.random() < self.drop):
                self.counts["dropped"] += 1
                return
            if self.is_pose and self.noise > 0:
                msg.pose.position.x += float(self.rng.normal(0.0, self.noise))
                msg.pose.position.y += float(self.rng.normal(0.0, self.noise))
            # a lockstep sim stands at t = 0 until the planner's first command, and the planner waits for
            # a pose: a pose held for sim time then is a deadlock (until the sim's startup_timeout)
            if self.delay > 0 and self.now > 0.0:
                self.held.append((self.now + self.delay, msg))
                return
        self._out(msg)

    def _on_clock(self, msg: Clock) -> None:
        self.now = seconds_of(msg.clock)
        while self.held and self.held[0][0] <= self.now + 1e-9:
            self._out(self.held.popleft()[1])

    def _out(self, msg) -> None:
        self.counts["out"] += 1
        self.pub.publish(msg)

    def shutdown(self) -> None:
        self.get_logger().info(f"{self.topic}: {self.counts}")


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("tt-fault-relay", lambda args: FaultRelay(args), argv)


if __name__ == "__main__":
    raise SystemExit(main())
