"""The lockstep handshake on ``lockstep/scan_done``, both sides in one place.

A scan consumer (localization, perception) answers every scan it receives, processed, rejected
or dropped, with a ``std_msgs/Header``: the scan's stamp and, as ``frame_id``, the node's name
(not a frame). The simulator's lockstep and ``tt-play`` wait on these answers before the next scan.
"""

from __future__ import annotations

import math

from std_msgs.msg import Header

from tt_common.ros.conversions import seconds_of
from tt_common.topics import SCAN_DONE_TOPIC


class ScanDone:
    """A consumer's side: ``publish(stamp)`` answers the scan of that stamp."""

    def __init__(self, node):
        self._pub = node.create_publisher(Header, SCAN_DONE_TOPIC, 20)
        self._name = node.get_name()

    def publish(self, stamp) -> None:
        self._pub.publish(Header(stamp=stamp, frame_id=self._name))


class ScanAnswers:
    """The waiting side: the newest scan stamp each consumer (by node name) has answered."""

    def __init__(self, node, topic: str = SCAN_DONE_TOPIC):
        self.newest: dict[str, float] = {}
        node.create_subscription(Header, topic, self._on_answer, 50)

    def _on_answer(self, msg: Header) -> None:
        self.newest[msg.frame_id] = max(self.newest.get(msg.frame_id, -math.inf), seconds_of(msg.stamp))

    def has(self, who: str, t: float) -> bool:
        """Whether ``who`` has answered the scan stamped ``t`` [s] (or a later one)."""
        return self.newest.get(who, -math.inf) >= t - 1e-6

    def forget(self, who: str) -> None:
        """Stop counting ``who`` as a consumer until it answers again."""
        self.newest.pop(who, None)
