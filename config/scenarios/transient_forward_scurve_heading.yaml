name: transient_forward_scurve_heading
description: >
  Forward along the S-curve of transient_backward_scurve_offset from its start, with a heading error of
  -0.3 rad and the hitch straight.
direction: forward
limits: {speed_max: 0.2, steering_max: 0.5, hitch_max: 0.89, x_range: [-5.0, 26.0], y_range: [-5.0, 17.0]}
planner: {dt: 0.2, horizon: 60, shooting: multiple, solver: ipopt}
start: {x: 0.0, y: 0.0, yaw: -0.3, hitch: 0.0}
goal: {x: 20.0, y: 12.0, yaw: 0.0, hitch: 0.0, tolerance: 0.1, yaw_tolerance: 0.1}
path: {type: waypoints, file: ../waypoints/s_curve.csv}
max_time: 180.0
