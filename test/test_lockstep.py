"""The lockstep's notices of withheld messages: what a tick in input lockstep waits for."""

from __future__ import annotations

from std_msgs.msg import Header

from rostest import Probe, domain_id
from tt_common.ros.conversions import stamp_of
from tt_common.ros.lockstep import Withheld


def _notice(withheld: Withheld, topic: str, t: float, until: float | None = None) -> None:
    # what WithheldNotice.publish sends, given to the subscription's callback
    withheld._on_msg(Header(stamp=stamp_of(t), frame_id=topic if until is None else f"{topic} until {until:.9f}"))


def test_a_tick_waits_for_what_is_neither_dropped_nor_held_and_for_what_is_released():
    probe = Probe(domain_id())
    try:
        w = Withheld(probe.node)
        got: set[float] = set()
        received = lambda s: any(abs(s - g) < 1e-6 for g in got)  # noqa: E731
        pose = ("ndt_pose", "points_raw")
        # nothing withheld: the scan's own pose is waited for
        assert not w.settled(pose, 1.0, 0.1, 1.0, received)
        got.add(1.0)
        assert w.settled(pose, 1.0, 0.1, 1.0, received)
        # the pose of 1.2 dropped: the tick at 1.2 takes the one of 1.1, once it is in
        _notice(w, "/ndt_pose", 1.2)
        assert not w.settled(pose, 1.2, 0.1, 1.2, received)
        got.add(1.1)
        assert w.settled(pose, 1.2, 0.1, 1.2, received)
        # the scan of 1.4 dropped (no pose, no obstacles from it) and the pose of 1.3 held until 1.6
        _notice(w, "/points_raw", 1.4)
        _notice(w, "/ndt_pose", 1.3, until=1.6)
        assert w.dropped("points_raw", 1.4) and not w.dropped("points_raw", 1.3) and not w.dropped("ndt_pose", 1.3)
        assert w.settled(pose, 1.4, 0.1, 1.4, received)          # 1.2 dropped, 1.1 in
        assert w.settled(("points_raw",), 1.4, 0.1, 1.4, lambda s: s <= 1.3 + 1e-6)
        # from its release on, the held pose is waited for
        assert not w.settled(pose, 1.4, 0.1, 1.6, received)
        got.add(1.3)
        assert w.settled(pose, 1.4, 0.1, 1.6, received)
        # an undecodable notice is ignored
        w._on_msg(Header(stamp=stamp_of(1.5), frame_id="/ndt_pose until soon"))
        assert 1500 not in w.notices["ndt_pose"]
    finally:
        probe.close()
