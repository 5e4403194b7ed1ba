name: fullstack_two_trailers_forward_loop
description: >
  Full stack with two trailers (config/vehicles/two_trailers.yaml): forward path following around the
  yard's lane loop (44 m x 44 m, 8 m corner radius, 157 m, from the waypoint_loader on /global_path),
  the pose from NDT matching of the simulated lidar on the first trailer and both hitch angles from
  joint_states; no obstacles on the lane.
vehicle_params: two_trailers
direction: forward
world: yard
limits: {x_range: [-10.0, 50.0], y_range: [-10.0, 50.0]}
planner: {hitch_margin: 0.03}
start: {x: 20.243, y: -2.0, yaw: 0.0, hitch: [0.0, 0.0]}
goal: {x: 14.243, y: -2.0, yaw: 0.0, tolerance: 0.3, yaw_tolerance: 0.1}
path: {type: waypoints, file: ../waypoints/yard_loop.csv}
max_time: 300.0
