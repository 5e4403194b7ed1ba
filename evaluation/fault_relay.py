"""``tt-fault-relay``: a topic relay that injects faults (issue 7), placed by ``tt-bringup --fault``.

The producer's output is remapped to ``<topic>/raw``; this node republishes it on ``<topic>``
after dropping a fraction of the messages, delaying them (sim time, from each message's stamp),
adding position noise (poses), or stalling entirely during a window (of message stamps).

A run repeats: each message's draws come from the seed and the message's stamp (a message sent
twice, as the simulator re-sends its first scan, draws the same), and with ``lockstep`` every
message dropped or held is announced on ``lockstep/withheld`` before, so that the planner's tick
in input lockstep knows what will not come instead of waiting it out for a wall-clock time.
"""

from __future__ import annotations

import collections
from typing import Sequence

import numpy as np
from rosgraph_msgs.msg import Clock

from evaluation.recorder import get_message
from tt_common.ros.lockstep import WithheldNotice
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
        self.seed = d("seed", 0, "seed of the draws (with each message's stamp)", low=0, high=2**31 - 1)
        lockstep = d("lockstep", False, "announce each message dropped or held on lockstep/withheld (a lockstep sim)")
        self.notice = WithheldNotice(self) if lockstep else None
        info = BY_NAME[self.topic]
        self.msg_type = get_message(info.type)
        self.is_pose = info.type == "geometry_msgs/msg/PoseStamped"
        self.pub = self.create_publisher(self.msg_type, self.topic, QOS[info.qos])
        self.create_subscription(self.msg_type, self.topic + "/raw", self._on_msg, QOS[info.qos])
        self.create_subscription(Clock, "/clock", self._on_clock, 10)
        self.now = 0.0
        self.held: collections.deque = collections.deque()
        self.counts = {"in": 0, "out": 0, "dropped": 0}

    def _on_msg(self, msg) -> None:
        self.counts["in"] += 1
        stamp = seconds_of(msg.header.stamp)
        # the first scan's messages (sim time 0) always pass: a lockstep sim stands still, re-sending them,
        # until the planner's first command, and the planner waits for its first pose
        if 0.0 < stamp and self.start <= stamp < self.start + self.duration:
            rng = np.random.default_rng([self.seed, msg.header.stamp.sec, msg.header.stamp.nanosec])
            if self.stall or (self.drop > 0 and rng.random() < self.drop):
                self.counts["dropped"] += 1
                if self.notice is not None:
                    self.notice.publish(self.topic, msg.header.stamp)
                return
            if self.is_pose and self.noise > 0:
                msg.pose.position.x += float(rng.normal(0.0, self.noise))
                msg.pose.position.y += float(rng.normal(0.0, self.noise))
            if self.delay > 0:
                release = stamp + self.delay
                if self.notice is not None:
                    self.notice.publish(self.topic, msg.header.stamp, until=release)
                self.held.append((release, msg))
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
