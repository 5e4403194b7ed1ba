name: fullstack_moving_overtaking
description: >
  Full stack: a cart (0.4 m radius) overtakes the tractor-trailer at walking pace (1.4 m/s
  against 0.8 m/s) in the next lane, cuts into its lane about 3 m ahead of the tractor, goes on
  there at 0.5 m/s for 16 s, then turns off. The vehicle drives 40 m forward along the yard's
  south lane and must fall back behind the cart. Pose from NDT; the cart and its velocity from
  perception.
direction: forward
world: yard
limits: {speed_max: 0.8, steering_max: 0.5, hitch_max: 0.7, x_range: [-10.0, 50.0], y_range: [-10.0, 50.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: rti, hitch_margin: 0.03}
start: {x: -2.0, y: -2.0, yaw: 0.0, hitch: 0.0}
goal: {x: 38.0, y: -2.0, yaw: 0.0, hitch: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: waypoints, points: [[-2.0, -2.0], [38.0, -2.0]]}
obstacles:
  - {x: -12.0, y: -0.2, radius: 0.4, waypoints: [[33.0, 34.2, -0.2], [35.5, 37.0, -2.0], [51.5, 45.0, -2.0], [57.5, 48.5, 4.0]]}
max_time: 150.0
