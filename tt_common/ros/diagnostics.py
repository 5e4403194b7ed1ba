"""``/diagnostics``: each node's health as ``diagnostic_msgs/DiagnosticArray``, as ROS tools expect.

The node calls :meth:`Diagnostics.update` whenever it knows something new (a solve, a match, a
scan); the status goes out at most once per ``period`` of the node's clock (sim time in
simulation) and at once when its level changes. The status name is ``<node>: <task>`` with the
node's namespace, as ``diagnostic_updater`` names it, so ``rqt_robot_monitor``, Foxglove's
diagnostics panel and ``diagnostic_aggregator`` group it per vehicle.
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from tt_common.ros.conversions import stamp_of

TOPIC = "/diagnostics"
OK, WARN, ERROR, STALE = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR, DiagnosticStatus.STALE


class Diagnostics:
    def __init__(self, node, task: str, hardware_id: str, period: float = 1.0):
        self.pub = node.create_publisher(DiagnosticArray, TOPIC, 10)
        self.name = f"{node.get_fully_qualified_name().lstrip('/')}: {task}"
        self.hardware_id = hardware_id
        self.period = period
        self._last = -math.inf
        self._level = None
        self.published = 0

    def update(self, t: float, level: bytes, message: str, values: dict[str, object]) -> bool:
        """Publish the status stamped ``t`` [s] if ``period`` has passed or the level changed."""
        if t - self._last < self.period - 1e-9 and level == self._level and t >= self._last:
            return False
        status = DiagnosticStatus(name=self.name, hardware_id=self.hardware_id, level=level,
                                  message=message)
        status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray()
        msg.header.stamp = stamp_of(t)
        msg.status = [status]
        self.pub.publish(msg)
        self._last, self._level = t, level
        self.published += 1
        return True
