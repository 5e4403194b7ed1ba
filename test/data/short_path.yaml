name: short_path
description: >
  A 10 m straight lane in the yard for the integration tests (about 10 s of sim time), with
  one post beside the lane that perception must report (it does not block the lane).
direction: forward
world: yard
limits: {speed_max: 1.0, steering_max: 0.5, hitch_max: 0.7, x_range: [-10.0, 50.0], y_range: [-10.0, 50.0]}
planner: {dt: 0.2, horizon: 30, shooting: multiple, solver: ipopt, hitch_margin: 0.03}
start: {x: 0.0, y: 0.0, yaw: 0.0, hitch: 0.0}
goal: {x: 10.0, y: 0.0, yaw: 0.0, hitch: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: waypoints, points: [[0.0, 0.0], [10.0, 0.0]]}
obstacles:
  - {x: 5.0, y: 3.5, radius: 0.8}
max_time: 40.0
