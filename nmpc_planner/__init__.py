"""Nonlinear MPC local planner for tractor-trailers, forward and in reverse.

The public API, the one the ROS node and the evaluation tools use too::

    from nmpc_planner import Goal, LocalPlanner, Mission, NmpcSettings, VehicleParams

    planner = LocalPlanner(VehicleParams.load(), NmpcSettings(solver="rti"), Mission(Goal(20.0, 0.0, 0.0)), state)
    out = planner.step(state)            # each tick: out.u = (speed [m/s], steering [rad])
    reached, _ = planner.after_move(new_state)

``step(state, speed=v)`` is the steering-only mode (the caller fixes the speed). Nothing here
imports rclpy.
"""

from nmpc_planner.mission import Goal, Mission, resolve_direction
from nmpc_planner.ocp import NmpcSettings, NmpcSolver
from nmpc_planner.path import ReferencePath
from nmpc_planner.planner import LocalPlanner, StepOutput
from tt_common.vehicle import VehicleParams

__all__ = ["Goal", "LocalPlanner", "Mission", "NmpcSettings", "NmpcSolver", "ReferencePath", "StepOutput",
           "VehicleParams", "resolve_direction"]
