name: transient_backward_figure8_offset
description: >
  Reversing along a figure eight (two circles of radius 5 m touching at the origin, the first in full,
  the second for three quarters; scripts/make_test_paths.py) from 0.4 m beside its start with the
  steady hitch of the first circle.
direction: backward
limits: {speed_max: 0.2, steering_max: 0.5, hitch_max: 0.89, x_range: [-12.0, 12.0], y_range: [-13.0, 13.0]}
planner: {dt: 0.2, horizon: 60, shooting: multiple, solver: ipopt}
start: {x: 0.0, y: -0.4, yaw: 3.141592653589793, hitch: -0.6747409422235527}
goal: {x: -5.0, y: -5.0, yaw: -1.5707963267948966, hitch: 0.6747409422235527, tolerance: 0.1, yaw_tolerance: 0.1}
path: {type: waypoints, file: ../waypoints/figure_eight.csv}
max_time: 400.0
