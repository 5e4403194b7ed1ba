name: fullstack_two_trailers_backward_obstacles
description: >
  Full stack with two trailers (config/vehicles/two_trailers.yaml): reversing, the last trailer first,
  32 m down the yard past two obstacles that the planner knows only from the lidar (perception
  clusters them on the NDT pose), on the optimised route re-planned as they appear, with a 12 m horizon.
vehicle_params: two_trailers
direction: backward
world: yard
limits: {x_range: [-5.0, 45.0], y_range: [-5.0, 45.0]}
planner: {horizon_distance: 12.0, hitch_margin: 0.03}
start: {x: 10.0, y: 20.0, yaw: 3.141592653589793, hitch: [0.0, 0.0]}
goal: {x: 42.0, y: 20.0, yaw: 3.141592653589793, tolerance: 0.3, yaw_tolerance: 0.1}
obstacles:
  - {x: 20.0, y: 22.8, radius: 1.5}
  - {x: 31.0, y: 17.2, radius: 1.5}
max_time: 300.0
