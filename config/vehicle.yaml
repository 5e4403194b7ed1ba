# The one physical truth about the vehicle. The planner, the localizer, perception, the headless
# plant, the PyBullet world and the URDF generator all read this file; a scenario may override the
# keys in its `vehicle:` block.
#
# It is a ROS params file for every node of the stack (`/**` matches any node name):
#   ros2 run tractor_trailer_nmpc nmpc_planner --ros-args --params-file config/vehicle.yaml ...
# Copy it, put your vehicle's dimensions in, and pass your copy instead.
#
# Lengths in metres. Defaults are the vehicle of Moradi & Mehrandezh.
/**:
  ros__parameters:
    vehicle:
      tractor_wheelbase: 1.9      # L1: front axle to rear axle of the tractor [m]
      trailer_length: 4.0         # L2: hitch (kingpin) to trailer axle [m]
      hitch_offset: 0.0           # M: hitch point behind the tractor rear axle [m] (0 = on-axle)
      width: 1.0                  # body width of tractor and trailer [m]
      tractor_front_overhang: 0.5 # front axle to front bumper [m]
      tractor_rear_overhang: 0.3  # rear axle to rear bumper [m]
      trailer_front_overhang: 0.5 # kingpin to trailer front face [m]
      trailer_rear_overhang: 0.5  # trailer axle to trailer rear face [m]
      track_width: 0.9            # distance between left and right wheel centres [m]
      wheel_radius: 0.25          # [m]
      lidar_height: 1.8           # lidar above ground, mounted over the kingpin [m]
      # More trailers, front to back, one entry each (a two-trailer preset: config/vehicles/two_trailers.yaml).
      # Lists of numbers; leave a key out rather than give it [] (no ROS parameter value).
      # extra_trailer_length: [5.0]          # hitch to axle of each trailer behind the first [m]
      # extra_hitch_offset: [1.0]            # its hitch behind the axle of the trailer ahead [m] (none: 0)
      # extra_trailer_front_overhang: [0.5]  # kingpin to front face [m] (none: trailer_front_overhang)
      # extra_trailer_rear_overhang: [0.5]   # axle to rear face [m] (none: trailer_rear_overhang)
