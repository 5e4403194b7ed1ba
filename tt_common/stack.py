"""What each stack starts: executables, parameter files and remappings, in one table.

``launch/sim_stack.launch.py`` and ``launch/vehicle_stack.launch.py`` (for ``ros2 launch`` on a
ROS install) and ``tt-bringup`` (the package's own launcher, which needs no ``launch``) both read
this table, so they cannot start different things. Parameter files are paths relative to the
package's share directory; later files override earlier ones, and a run's own overrides come last.
"""

from __future__ import annotations

import dataclasses

PACKAGE = "tractor_trailer_nmpc"


@dataclasses.dataclass(frozen=True)
class StackNode:
    executable: str
    """The node's executable (``lib/tractor_trailer_nmpc/<executable>``, a console script)."""
    params: tuple[str, ...]
    """Its own parameter files, relative to the share directory."""
    stacks: tuple[str, ...]
    """The stacks that start it: ``sim`` (with the simulator), ``vehicle`` (on the real vehicle)."""
    needs: str = ""
    """A launch argument without which the node is not started (empty: always started)."""
    remappings: tuple[tuple[str, str], ...] = ()
    managed: bool = False
    """A lifecycle node: the stack starts it with ``autostart: false`` and the lifecycle_manager brings
    it to active, in table order."""


COMMON_PARAMS = {
    "sim": ("config/vehicle.yaml", "config/sim_time.yaml"),
    "vehicle": ("config/vehicle.yaml",),     # VEHICLE_FILE
}
"""Parameter files every node of a stack gets before its own (the vehicle, and sim time in simulation)."""

NODES = (
    StackNode("sim_bridge", ("config/sim_bridge.yaml",), ("sim",)),
    StackNode("state_publisher", ("config/state_publisher.yaml",), ("sim", "vehicle")),
    StackNode("ndt_localizer", ("config/ndt_localizer.yaml",), ("sim", "vehicle"), managed=True),
    StackNode("perception", ("config/perception.yaml",), ("sim", "vehicle"), managed=True),
    StackNode("waypoint_loader", ("config/waypoint_loader.yaml",), ("sim", "vehicle"), needs="waypoints_file"),
    StackNode("nmpc_planner", ("config/nmpc_planner.yaml",), ("sim", "vehicle"), managed=True),
    StackNode("lifecycle_manager", ("config/lifecycle_manager.yaml",), ("sim", "vehicle")),
)
STACKS = ("sim", "vehicle")


def stack_nodes(stack: str) -> tuple[StackNode, ...]:
    """The nodes of ``stack`` in start order."""
    if stack not in STACKS:
        raise ValueError(f"stack: must be one of {', '.join(STACKS)}, got {stack!r}")
    return tuple(n for n in NODES if stack in n.stacks)


def managed_names() -> tuple[str, ...]:
    """The managed nodes, in the order the lifecycle_manager brings them up (the table's)."""
    return tuple(n.executable for n in NODES if n.managed)


VEHICLE_FILE = "config/vehicle.yaml"
"""The vehicle's params file (the launch argument ``vehicle_params`` replaces it)."""


def param_files(stack: str, node: StackNode) -> tuple[str, ...]:
    """The parameter files of ``node`` in ``stack``, in the order they are applied: the vehicle's file
    comes first and again after the node's own, so that a vehicle preset's tuning of a node
    (``config/vehicles/*``: ``planner.*`` beside ``vehicle.*``) overrides the package's defaults."""
    return COMMON_PARAMS[stack] + node.params + (VEHICLE_FILE,)
