# waypoint_loader --ros-args --params-file config/waypoint_loader.yaml -p waypoints_file:=route.csv
/**/waypoint_loader:   # any namespace (a plain 'waypoint_loader:' key would not reach /robot1/waypoint_loader)
  ros__parameters:
    waypoints_file: ""       # required: CSV of x, y[, yaw, direction] rows (a header row is allowed)
