# waypoint_loader --ros-args --params-file config/waypoint_loader.yaml -p waypoints_file:=route.csv
/**:   # given to waypoint_loader alone; keyed /** so that a later file (overrides:=, a launch argument),
     # keyed /** or /**/waypoint_loader, overrides what it sets
  ros__parameters:
    waypoints_file: ""       # required: CSV of x, y[, yaw, direction] rows (a header row is allowed)
