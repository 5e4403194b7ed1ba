"""Nonlinear MPC local planner for tractor-trailers, forward and in reverse.

The public API, the one the ROS node and the evaluation tools use too::

    from nmpc_planner import Goal, LocalPlanner, Mission, NmpcSettings, VehicleParams

    planner = LocalPlanner(VehicleParams.load(), NmpcSettings(solver="rti"), Mission(Goal(20.0, 0.0, 0.0)), state)
    out = planner.step(state)            # each tick: out.u = (speed [m/s], steering [rad])
    reached, _ = planner.after_move(new_state)

``step(state, speed=v)`` is the steering-only mode (the caller fixes the speed). ``make_solver``
builds the control backend of ``planner.solver`` (a :class:`ControlBackend`) for a planner to share. Nothing here
imports rclpy.
"""

from nmpc_planner.mission import Goal, Mission, resolve_direction
from nmpc_planner.backend import make_solver
from nmpc_planner.ocp import ControlBackend, NmpcSettings
from nmpc_planner.path import ReferencePath
from nmpc_planner.planner import LocalPlanner, StepOutput
from tt_common.vehicle import VehicleParams

__all__ = ["ControlBackend", "Goal", "LocalPlanner", "Mission", "NmpcSettings", "ReferencePath", "StepOutput",
           "VehicleParams", "make_solver", "resolve_direction"]
