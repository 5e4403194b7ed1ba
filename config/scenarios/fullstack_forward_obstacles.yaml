name: fullstack_forward_obstacles
description: >
  Full stack, driving forward 32 m down the yard past three
  obstacles that the planner knows only from the lidar (perception clusters them into
  circles on the NDT pose). Point-to-point with a coarse route re-planned as obstacles
  appear; ends parked within 0.1 m.
direction: forward
world: yard
limits: {speed_max: 0.5, steering_max: 0.5, hitch_max: 0.7, x_range: [-5.0, 45.0], y_range: [-5.0, 45.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: rti, hitch_margin: 0.03}
start: {x: 2.0, y: 10.0, yaw: 0.0, hitch: 0.0}
goal: {x: 34.0, y: 10.0, yaw: 0.0, hitch: 0.0, tolerance: 0.1, yaw_tolerance: 0.1}
obstacles:
  - {x: 12.0, y: 10.5, radius: 1.5}
  - {x: 20.0, y: 6.5, radius: 1.5}
  - {x: 26.0, y: 13.0, radius: 1.5}
max_time: 300.0
