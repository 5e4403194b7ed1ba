"""The vehicle's frame tree on ROS: the ``state_publisher`` node (robot_state_publisher's job).

Its kinematics (URDF parsing, joint transforms) are in :mod:`tt_common.frames`, shared with the
localizer; this package holds only the node.
"""
