name: fullstack_forward_loop
description: >
  Full stack, forward path following around the yard's lane loop (the vector map of the
  paper's Gazebo figure): 44 m x 44 m with 8 m corner radius, 157 m, published by the
  waypoint_loader on /global_path. Pose from NDT matching of the simulated VLP-16 against
  config/maps/yard.pcd; no obstacles on the lane.
direction: forward
world: yard
limits: {speed_max: 1.0, steering_max: 0.5, hitch_max: 0.7, x_range: [-10.0, 50.0], y_range: [-10.0, 50.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: rti, hitch_margin: 0.03}
start: {x: 20.243, y: -2.0, yaw: 0.0, hitch: 0.0}
goal: {x: 14.243, y: -2.0, yaw: 0.0, hitch: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: waypoints, file: ../waypoints/yard_loop.csv}
max_time: 240.0
