name: moving_crossing_backward
description: >
  A cart (0.4 m radius) crosses the lane of a reversing trailer at 0.8 m/s, timed to reach the
  lane when the trailer does: the trailer reverses 30 m along a straight lane, trailer first, and
  must let the cart pass (or pass ahead of it) with the safety margin kept to the moving cart.
direction: backward
limits: {speed_max: 1.0, steering_max: 0.5, hitch_max: 0.7, x_range: [-40.0, 5.0], y_range: [-10.0, 10.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: rti}
start: {x: 0.0, y: 0.0, yaw: 0.0, hitch: 0.0}
goal: {x: -30.0, y: 0.0, yaw: 0.0, hitch: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: waypoints, points: [[0.0, 0.0], [-30.0, 0.0]]}
obstacles:
  - {x: -12.0, y: -9.0, radius: 0.4, velocity: [0.0, 0.8]}
max_time: 120.0
