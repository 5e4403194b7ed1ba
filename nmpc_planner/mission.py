"""What the planner is asked to do: a goal pose, a driving direction, an optional path, known obstacles.

A :class:`Mission` is everything the planner needs that is not the vehicle (``VehicleParams``) or
its settings (``NmpcSettings``). The ROS node builds one from its parameters and topics; the
evaluation tools build one from a scenario file. Pure Python: no rclpy.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from nmpc_planner.path import ReferencePath
from tt_common.errors import ConfigError

DIRECTIONS = ("forward", "backward", "auto")
COORDINATE_MAX = 1.0e5
"""Largest |coordinate| of a pose, goal, path point or obstacle [m]: beyond it a value is taken for a
unit or typing error and refused (by the scenario loader and by the planner node's handlers)."""


@dataclasses.dataclass(frozen=True)
class Goal:
    """The pose the trailer axle must reach, with its tolerances."""

    x: float
    """Trailer axle x in the map frame [m]."""
    y: float
    """Trailer axle y in the map frame [m]."""
    yaw: float
    """Trailer heading [rad]."""
    hitch: float = 0.0
    """Hitch angle wanted at the goal [rad] (a reference only, never a constraint)."""
    tolerance: float = 0.1
    """Position tolerance on the trailer axle [m]."""
    yaw_tolerance: float = 0.1
    """Yaw tolerance [rad]."""

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw", "hitch", "tolerance", "yaw_tolerance"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"goal.{name}: expected a finite number, got {value!r}")
        if self.tolerance <= 0 or self.yaw_tolerance <= 0:
            raise ConfigError(f"goal.tolerance and goal.yaw_tolerance: must be > 0, got "
                              f"{self.tolerance!r}, {self.yaw_tolerance!r}")

    @property
    def state(self) -> np.ndarray:
        """``(x, y, yaw, hitch)``."""
        return np.array([self.x, self.y, self.yaw, self.hitch])


@dataclasses.dataclass(frozen=True)
class Mission:
    """One mission of the planner."""

    goal: Goal
    direction: str = "forward"
    """``forward`` or ``backward`` (resolve ``auto`` with :func:`resolve_direction` first)."""
    path: ReferencePath | None = None
    """A path to follow to the goal; None = point-to-point (around ``obstacles`` on a route)."""
    obstacles: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))
    """(K, 3) known obstacles: x, y, radius [m] in the map frame."""
    cusps: bool = False
    """``direction: auto`` for a point-to-point mission: the planner may try the other direction, and
    a change of direction (a cusp) where one direction alone reaches no trajectory to the goal pose."""

    def __post_init__(self) -> None:
        if self.direction not in ("forward", "backward"):
            raise ConfigError(f"direction: must be forward or backward (resolve auto first), got {self.direction!r}")
        obstacles = np.asarray(self.obstacles, dtype=float).reshape(-1, 3)
        object.__setattr__(self, "obstacles", obstacles)

    def direction_sign(self) -> int:
        """+1 forward, -1 backward."""
        return 1 if self.direction == "forward" else -1


def direction_name(sign: int) -> str:
    """The direction driven with this speed sign: ``forward`` (> 0) or ``backward``."""
    return "forward" if sign > 0 else "backward"


def resolve_direction(direction: str, start: np.ndarray, goal: Goal, path: ReferencePath | None) -> str:
    """Decide ``auto`` per mission, as the paper's planner does; ``forward``/``backward`` pass through.

    With a path: forward when the trailer faces along the path's start tangent.
    Without: forward when the goal lies ahead of the trailer (in its heading half-plane).
    """
    if direction not in DIRECTIONS:
        raise ConfigError(f"direction: must be one of {', '.join(DIRECTIONS)}, got {direction!r}")
    if direction != "auto":
        return direction
    yaw = float(start[2])
    heading = np.array([math.cos(yaw), math.sin(yaw)])
    if path is not None:
        h0 = path.heading[0]
        along = np.array([math.cos(h0), math.sin(h0)])
    else:
        along = goal.state[:2] - np.asarray(start, float)[:2]
    return "forward" if float(heading @ along) >= 0.0 else "backward"
