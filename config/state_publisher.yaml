# state_publisher --ros-args --params-file config/state_publisher.yaml
/**:   # given to state_publisher alone; keyed /** so that a later file (overrides:=, a launch argument),
     # keyed /** or /**/state_publisher, overrides what it sets
  ros__parameters:
    urdf_file: ""          # empty = generated from the vehicle.* parameters (what urdf/tractor_trailer.urdf is for config/vehicle.yaml)
    frame_prefix: ""       # prepended to every link name, e.g. "robot1/" for several vehicles in one tree
