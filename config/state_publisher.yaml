# state_publisher --ros-args --params-file config/state_publisher.yaml
/**/state_publisher:   # any namespace (a plain 'state_publisher:' key would not reach /robot1/state_publisher)
  ros__parameters:
    urdf_file: ""          # empty = the package's urdf/tractor_trailer.urdf (generated from config/vehicle.yaml)
    frame_prefix: ""       # prepended to every link name, e.g. "robot1/" for several vehicles in one tree
