"""Say what a node is waiting for: a throttled WARN per expected input that has not arrived yet.

The check runs on a steady (wall-clock) timer, so it also fires when ``use_sim_time`` is true and
no ``/clock`` comes, the case in which a sim-time timer would never run.
"""

from __future__ import annotations

import time
from typing import Callable

from rclpy.clock import Clock, ClockType


class InputWatch:
    """Expected inputs of a node and when each was last seen."""

    def __init__(self, node, timeout: float = 5.0, period: float = 5.0):
        self.node = node
        self.timeout = timeout
        """Wall seconds from start-up before a missing input is reported [s]."""
        self._expected: dict[str, tuple[str, Callable[[], bool] | None]] = {}
        self._seen: set[str] = set()
        self._t0 = time.monotonic()
        node.create_timer(period, self.check, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def expect(self, topic: str, cause: str, until: Callable[[], bool] | None = None) -> None:
        """Warn while ``topic`` has not delivered a message, with ``cause`` as the likely reason;
        ``until``: stop warning once it returns True (the input is no longer needed)."""
        self._expected[topic] = (cause, until)

    def seen(self, topic: str) -> None:
        self._seen.add(topic)

    def missing(self) -> list[str]:
        """The expected topics with no message yet (and still needed)."""
        return [t for t, (_, until) in self._expected.items()
                if t not in self._seen and not (until is not None and until())]

    def check(self) -> None:
        waited = time.monotonic() - self._t0
        if waited < self.timeout:
            return
        for topic in self.missing():
            cause = self._expected[topic][0]
            try:
                name = self.node.resolve_topic_name(topic)
            except Exception:  # an older rclpy without name resolution
                name = topic
            self.node.get_logger().warn(f"no message on {name} after {waited:.0f} s: {cause}")
