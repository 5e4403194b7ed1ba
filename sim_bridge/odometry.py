"""Wheel odometry of the simulated tractor: the rear wheels' measured spin, integrated.

What a vehicle's drive controller reports as ``/odom``: the pose of ``base_link`` (the rear axle)
in the ``odom`` frame, which starts where the vehicle starts and drifts with wheel slip. The
localizer's ``map -> odom`` takes the drift out (REP 105).
"""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass
class WheelOdometry:
    track_width: float
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    speed: float = 0.0
    yaw_rate: float = 0.0

    def update(self, left: float, right: float, dt: float) -> None:
        """Advance by ``dt`` [s] with the rear wheels' ground speeds ``left``, ``right`` [m/s]."""
        self.speed = 0.5 * (left + right)
        self.yaw_rate = (right - left) / self.track_width
        mid = self.yaw + 0.5 * self.yaw_rate * dt
        self.x += self.speed * math.cos(mid) * dt
        self.y += self.speed * math.sin(mid) * dt
        self.yaw = math.atan2(math.sin(self.yaw + self.yaw_rate * dt), math.cos(self.yaw + self.yaw_rate * dt))
