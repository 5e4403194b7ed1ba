"""The vehicle stack, without the simulator: NDT localization, perception, the NMPC planner (and the waypoint loader with waypoints_file:=...), on the vehicle's clock.

    ros2 launch tractor_trailer_nmpc vehicle_stack.launch.py [namespace:=...] [vehicle_params:=my_truck.yaml]
        [overrides:=my_tuning.yaml] [waypoints_file:=route.csv]

What starts, with which parameter files, is the table in tt_common/stack.py (tt-bringup reads it too).
"""

from tt_common.ros.launch_stack import generate_stack_description


def generate_launch_description():
    return generate_stack_description("vehicle")
