"""A launch description of a stack, built from the stack table (:mod:`tt_common.stack`).

The launch files in ``launch/`` call :func:`generate_stack_description`; ``tt-bringup`` reads the
same table without ``launch``. Launch arguments:

* ``namespace``: the namespace of every node (topic names are relative), default none;
* ``vehicle_params``: the vehicle's params file, default the package's ``config/vehicle.yaml`` (a
  preset: ``config/vehicles/*.yaml``, whose ``planner.*`` tuning overrides ``config/nmpc_planner.yaml``);
* ``overrides``: a params file applied last to every node (your tuning), default none;
* ``waypoints_file``: a waypoint CSV; the waypoint loader starts only when it is given;
* ``autostart``: the lifecycle_manager brings the managed nodes (localizer, perception, planner) to
  active, in that order, default true; false leaves them unconfigured.

The managed nodes get ``autostart: false`` (the manager moves them); the launch ends when the
manager exits (a node failed to configure or activate: the manager's last line says which, and why).
"""

from __future__ import annotations

from tt_common.resources import share_directory
from tt_common.stack import PACKAGE, VEHICLE_FILE, param_files, stack_nodes


def generate_stack_description(stack: str):
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, Shutdown
    from launch.conditions import IfCondition
    from launch.substitutions import LaunchConfiguration, PythonExpression
    from launch_ros.actions import Node

    share = share_directory()
    nodes = stack_nodes(stack)
    arguments = [
        DeclareLaunchArgument("namespace", default_value="", description="namespace of every node"),
        DeclareLaunchArgument("vehicle_params", default_value=str(share / "config" / "vehicle.yaml"),
                              description="the vehicle's params file (dimensions; a preset's planner tuning)"),
        DeclareLaunchArgument("overrides", default_value=str(share / "config" / "overrides.yaml"),
                              description="a params file applied last to every node"),
        DeclareLaunchArgument("autostart", default_value="true",
                              description="bring the managed nodes to active (false: leave them unconfigured)"),
    ]
    for need in sorted({n.needs for n in nodes if n.needs}):
        arguments.append(DeclareLaunchArgument(need, default_value="", description=f"{need}; empty = not started"))
    actions = []
    for spec in nodes:
        files = [LaunchConfiguration("vehicle_params") if f == VEHICLE_FILE else str(share / f)
                 for f in param_files(stack, spec)]
        parameters = files + [LaunchConfiguration("overrides")]
        condition = None
        on_exit = None
        if spec.managed:
            parameters.insert(-1, {"autostart": False})      # before overrides: the manager moves it
        if spec.executable == "lifecycle_manager":
            parameters.insert(-1, {"autostart": LaunchConfiguration("autostart")})
            on_exit = Shutdown(reason="lifecycle_manager exited")
        if spec.needs:
            parameters.append({spec.needs: LaunchConfiguration(spec.needs)})
            condition = IfCondition(PythonExpression(["'", LaunchConfiguration(spec.needs), "' != ''"]))
        actions.append(Node(package=PACKAGE, executable=spec.executable, namespace=LaunchConfiguration("namespace"),
                            parameters=parameters, remappings=list(spec.remappings), condition=condition,
                            output="screen", on_exit=on_exit))
    return LaunchDescription(arguments + actions)
