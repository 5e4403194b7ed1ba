name: transient_backward_scurve_offset
description: >
  Reversing along an S-curve (2 m straight, 90 degrees left and 90 degrees right at radius 6 m, 6 m
  straight; scripts/make_test_paths.py) from 0.5 m beside its start, hitch straight.
direction: backward
limits: {speed_max: 0.2, steering_max: 0.5, hitch_max: 0.89, x_range: [-5.0, 26.0], y_range: [-5.0, 17.0]}
planner: {dt: 0.2, horizon: 60, shooting: multiple, solver: ipopt}
start: {x: 0.0, y: 0.5, yaw: 3.141592653589793, hitch: 0.0}
goal: {x: 20.0, y: 12.0, yaw: 3.141592653589793, hitch: 0.0, tolerance: 0.1, yaw_tolerance: 0.1}
path: {type: waypoints, file: ../waypoints/s_curve.csv}
max_time: 180.0
