name: transient_backward_circle_r6_heading
description: >
  Reversing half way round a counter-clockwise circle of radius 6 m, from a start on the path with the
  steady hitch and a heading error of 0.25 rad.
direction: backward
limits: {speed_max: 0.2, steering_max: 0.5, hitch_max: 0.89, x_range: [-10.0, 10.0], y_range: [-10.0, 10.0]}
planner: {dt: 0.2, horizon: 60, shooting: multiple, solver: ipopt}
start: {x: 6.0, y: 0.0, yaw: -1.3207963267948966, hitch: -0.5880026035475675}
goal: {x: -6.0, y: 0.0, yaw: 1.5707963267948966, hitch: -0.5880026035475675, tolerance: 0.1, yaw_tolerance: 0.1}
path: {type: arc, center: [0.0, 0.0], radius: 6.0, start_angle: 0.0, end_angle: 3.141592653589793, points: 2000}
max_time: 150.0
