name: fullstack_moving_crossing
description: >
  Full stack: a cart (0.4 m radius) crosses the lane of a reversing trailer at 0.8 m/s in the
  yard, timed to reach the lane when the trailer does. The trailer reverses 30 m along the lane's
  south side, trailer first. Pose from NDT matching; the cart is found by perception, which
  estimates its velocity; the planner lets it pass.
direction: backward
world: yard
limits: {speed_max: 1.0, steering_max: 0.5, hitch_max: 0.7, x_range: [-10.0, 50.0], y_range: [-10.0, 50.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: rti, hitch_margin: 0.03}
start: {x: 36.0, y: -2.0, yaw: 0.0, hitch: 0.0}
goal: {x: 6.0, y: -2.0, yaw: 0.0, hitch: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: waypoints, points: [[36.0, -2.0], [6.0, -2.0]]}
obstacles:
  - {x: 24.0, y: -11.0, radius: 0.4, velocity: [0.0, 0.8]}
max_time: 90.0
