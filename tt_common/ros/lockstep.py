"""The lockstep handshake on ``lockstep/scan_done``, both sides in one place.

A scan consumer (localization, perception) answers every scan it receives, processed, rejected
or dropped, with a ``std_msgs/Header``: the scan's stamp and, as ``frame_id``, the node's name
(not a frame). The simulator's lockstep and ``tt-play`` wait on these answers before the next scan.
"""

from __future__ import annotations

import math

from std_msgs.msg import Header

from tt_common.ros.conversions import seconds_of
from tt_common.topics import SCAN_DONE_TOPIC, WITHHELD_TOPIC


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
        self.count: dict[str, int] = {}
        """Answers heard from each consumer."""
        node.create_subscription(Header, topic, self._on_answer, 50)

    def _on_answer(self, msg: Header) -> None:
        self.newest[msg.frame_id] = max(self.newest.get(msg.frame_id, -math.inf), seconds_of(msg.stamp))
        self.count[msg.frame_id] = self.count.get(msg.frame_id, 0) + 1

    def has(self, who: str, t: float) -> bool:
        """Whether ``who`` has answered the scan stamped ``t`` [s] (or a later one)."""
        return self.newest.get(who, -math.inf) >= t - 1e-6

    def forget(self, who: str) -> None:
        """Stop counting ``who`` as a consumer until it answers again."""
        self.newest.pop(who, None)


class WithheldNotice:
    """A fault relay's side: ``publish(topic, stamp, until=None)`` before the message is dropped or held."""

    def __init__(self, node):
        self._pub = node.create_publisher(Header, "/" + WITHHELD_TOPIC, 100)

    def publish(self, topic: str, stamp, until: float | None = None) -> None:
        self._pub.publish(Header(stamp=stamp, frame_id=topic if until is None else f"{topic} until {until:.9f}"))


class Withheld:
    """A consumer's side: what the fault relays dropped or hold, by topic, so that a tick in input
    lockstep knows which of its inputs will not come (or come late) instead of waiting them out.

    ``settled(topics, scan, period, t, received)``: the newest input of ``topics`` stamped at or
    before ``scan`` is in: walking back from ``scan`` in steps of ``period``, the first stamp that
    was neither dropped nor held past ``t`` has been ``received``."""

    def __init__(self, node, callback_group=None, on_notice=None):
        self.notices: dict[str, dict[int, float]] = {}
        """topic's last name -> {stamp [ms]: sim time it is released (inf: dropped)}."""
        self._on_notice = on_notice
        node.create_subscription(Header, "/" + WITHHELD_TOPIC, self._on_msg, 100, callback_group=callback_group)

    def _on_msg(self, msg: Header) -> None:
        topic, _, until = msg.frame_id.partition(" until ")
        try:
            release = float(until) if until else math.inf
        except ValueError:
            return
        notes = self.notices.setdefault(topic.rsplit("/", 1)[-1], {})
        notes[round(seconds_of(msg.stamp) * 1000)] = release
        while len(notes) > 1000:          # the oldest go first (dicts keep their order of insertion)
            del notes[next(iter(notes))]
        if self._on_notice is not None:
            self._on_notice()

    def dropped(self, topic: str, stamp: float) -> bool:
        """Whether a relay dropped the message of ``topic`` (its last name) stamped ``stamp`` [s]."""
        return self.notices.get(topic, {}).get(round(stamp * 1000)) == math.inf

    def settled(self, topics, scan: float, period: float, t: float, received) -> bool:
        stamp, step = round(scan * 1000), round(period * 1000)
        while stamp >= 0:
            if received(stamp / 1000):
                return True
            releases = [self.notices[name][stamp] for name in topics if stamp in self.notices.get(name, {})]
            if not releases or max(releases) <= t + 1e-6:
                return False          # neither dropped nor held past this tick: still to come
            stamp -= step
        return True
