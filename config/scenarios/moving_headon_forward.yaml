name: moving_headon_forward
description: >
  A vehicle (1.0 m radius) comes head-on along a lane too narrow to pass (the trailer axle is kept
  within 1 m of the lane's centre line), stops in it for 25 s, then turns off. The tractor-trailer,
  driving 40 m forward, must stop short of it, wait, and go on once the lane is free.
direction: forward
limits: {speed_max: 1.0, steering_max: 0.5, hitch_max: 0.7, x_range: [-5.0, 45.0], y_range: [-1.0, 1.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: rti}
start: {x: 0.0, y: 0.0, yaw: 0.0, hitch: 0.0}
goal: {x: 40.0, y: 0.0, yaw: 0.0, hitch: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: waypoints, points: [[0.0, 0.0], [40.0, 0.0]]}
obstacles:
  - {x: 45.0, y: 0.0, radius: 1.0, waypoints: [[17.0, 28.0, 0.0], [42.0, 28.0, 0.0], [52.0, 28.0, 10.0]]}
max_time: 150.0
