name: moving_overtaking_forward
description: >
  A cart (0.4 m radius) overtakes a tractor-trailer at walking pace (1.4 m/s against the
  vehicle's 0.8 m/s) in the next lane, cuts into the vehicle's lane 3 m ahead of the tractor,
  goes on there at 0.5 m/s for 16 s, then turns off. The vehicle drives 60 m forward along a
  straight lane and must fall back behind the cart.
direction: forward
limits: {speed_max: 0.8, steering_max: 0.5, hitch_max: 0.7, x_range: [-5.0, 70.0], y_range: [-10.0, 10.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: rti}
start: {x: 0.0, y: 0.0, yaw: 0.0, hitch: 0.0}
goal: {x: 60.0, y: 0.0, yaw: 0.0, hitch: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: waypoints, points: [[0.0, 0.0], [60.0, 0.0]]}
obstacles:
  - {x: -12.0, y: 1.8, radius: 0.4, waypoints: [[35.5, 37.7, 1.8], [38.0, 40.5, 0.0], [54.0, 48.5, 0.0], [60.0, 52.0, 6.0]]}
max_time: 150.0
