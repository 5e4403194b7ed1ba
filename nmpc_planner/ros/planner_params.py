"""The planner node's parameters: declared with their descriptions and ranges (``ros2 param describe``
shows them), checked, and gathered in one :class:`NodeParams`. ``planner.*`` are the fields of
:class:`nmpc_planner.ocp.NmpcSettings`, ``vehicle.*`` those of :class:`tt_common.vehicle.VehicleParams`."""

from __future__ import annotations

import dataclasses

import numpy as np
from rclpy.parameter import Parameter

from nmpc_planner.mission import DIRECTIONS, Goal
from nmpc_planner.ocp import SETTINGS_RANGES, STRUCTURAL, NmpcSettings
from tt_common.errors import ConfigError
from tt_common.ros.node import ParamError, declare
from tt_common.ros.params import declare_fields, declare_vehicle, obstacle_triples
from tt_common.vehicle import VehicleParams


@dataclasses.dataclass(frozen=True)
class NodeParams:
    vehicle: VehicleParams
    settings: NmpcSettings
    perceived: bool
    fixed_obstacles: np.ndarray
    goal: Goal | None
    goal_tolerance: float
    goal_yaw_tolerance: float
    direction: str
    wait_for_path: bool
    map_frame: str
    base_frame: str
    hitch_joint: str
    hitch_names: tuple[str, ...]
    pose_timeout: float
    compensate: bool
    stop_on_goal: bool
    route_lockstep: bool
    input_lockstep: float
    input_wait: float


def declare_params(node) -> NodeParams:
    """Declare the planner node's parameters on ``node`` and read them; :class:`ParamError` names a bad one."""
    d = lambda *a, **k: declare(node, *a, **k)  # noqa: E731
    vehicle = declare_vehicle(node)
    perceived = d("use_perceived_obstacles", True, "obstacles from perception's markers (besides the "
                  "'obstacles' parameter); false = only the parameter's", read_only=True)
    fixed = d("obstacles", Parameter.Type.DOUBLE_ARRAY, "known obstacles in the map frame, flat "
              "[x1, y1, radius1, x2, ...] [m]; unset = none", read_only=True)
    goal = d("goal", Parameter.Type.DOUBLE_ARRAY, "goal of the trailer axle [x, y, yaw] in the map frame "
             "[m, m, rad]; unset = wait for goal_pose (or the end of global_path)", read_only=True)
    goal_tolerance = d("goal_tolerance", 0.1, "position tolerance at the goal [m]", low=0.01, high=10.0)
    goal_yaw_tolerance = d("goal_yaw_tolerance", 0.1, "yaw tolerance at the goal [rad]", low=0.001, high=3.14)
    direction = d("direction", "auto", "forward, backward or auto (from the start pose and the goal or "
                  "path)", read_only=True)
    if direction not in DIRECTIONS:
        raise ParamError(f"parameter 'direction': must be one of {', '.join(DIRECTIONS)}, got {direction!r}")
    wait_for_path = d("wait_for_path", False, "do not start before global_path has arrived", read_only=True)
    map_frame = d("map_frame", "map", "frame of poses, paths, goals and obstacles", read_only=True)
    base_frame = d("base_frame", "base_link", "frame id of the commands", read_only=True)
    hitch_joint = d("hitch_joint", "hitch_joint", "name of the hitch in joint_states (the first trailer's; "
                    "those behind it are hitch_joint_2 .. hitch_joint_N)", read_only=True)
    pose_timeout = d("pose_timeout", 0.5, "brake when the pose or hitch is older [s]", low=0.01, high=10.0)
    compensate = d("latency_compensation", True, "propagate the pose to the control tick")
    stop_on_goal = d("stop_on_goal", True, "hold zero speed once the goal is reached")
    route_lockstep = d("route_lockstep", False, "a tick waits for a running route (re-)plan: true with "
                       "a lockstep sim (tt-bringup sets it)", read_only=True)
    input_lockstep = d("input_lockstep", 0.0, "with a lockstep sim, the scan period p: a tick at t waits "
                       "(at most input_wait) for the hitch at t and the pose and obstacles of the newest scan "
                       "at or before t, and uses those, whatever else has arrived; 0 = off, the newest "
                       "inputs (tt-bringup sets the lidar period)", low=0.0, high=10.0, read_only=True)
    input_wait = d("input_wait", 0.5, "with input_lockstep: the longest a tick waits for its inputs [wall s]",
                   low=0.0, high=10.0, read_only=True)
    values = declare_fields(node, "planner", NmpcSettings, NmpcSettings(), SETTINGS_RANGES, read_only=STRUCTURAL)
    try:
        settings = NmpcSettings(**values).validate()
        if goal is not None and len(goal) != 3:
            raise ConfigError(f"'goal': expected [x, y, yaw], got {list(goal)}")
    except ConfigError as exc:
        raise ParamError(f"parameter {exc}") from None
    default_goal = None if goal is None else Goal(float(goal[0]), float(goal[1]), float(goal[2]), 0.0,
                                                  goal_tolerance, goal_yaw_tolerance)
    return NodeParams(vehicle, settings, perceived, obstacle_triples(fixed), default_goal, goal_tolerance,
                      goal_yaw_tolerance, direction, wait_for_path, map_frame, base_frame, hitch_joint,
                      (hitch_joint, *vehicle.hitch_joints[1:]), pose_timeout, compensate, stop_on_goal,
                      route_lockstep, input_lockstep, input_wait)
