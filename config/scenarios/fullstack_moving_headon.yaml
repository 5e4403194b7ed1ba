name: fullstack_moving_headon
description: >
  Full stack: a vehicle (1.0 m radius) comes head-on down the yard's south lane, too narrow to
  pass (the trailer axle is kept within 1 m of the lane's centre line), stops in it for 25 s,
  then turns off. The tractor-trailer drives 36 m forward and must stop short of it, wait, and
  go on once the lane is free. Pose from NDT; the oncoming vehicle and its velocity from
  perception.
direction: forward
world: yard
limits: {speed_max: 1.0, steering_max: 0.5, hitch_max: 0.7, x_range: [-10.0, 50.0], y_range: [-3.0, -1.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: rti, hitch_margin: 0.03}
start: {x: 0.0, y: -2.0, yaw: 0.0, hitch: 0.0}
goal: {x: 36.0, y: -2.0, yaw: 0.0, hitch: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: waypoints, points: [[0.0, -2.0], [36.0, -2.0]]}
obstacles:
  - {x: 45.0, y: -2.0, radius: 1.0, waypoints: [[17.0, 28.0, -2.0], [42.0, 28.0, -2.0], [52.0, 28.0, 8.0]]}
max_time: 150.0
