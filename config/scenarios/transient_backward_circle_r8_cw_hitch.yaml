name: transient_backward_circle_r8_cw_hitch
description: >
  Reversing half way round a clockwise circle of radius 8 m, from a start on the path with the hitch
  straight (the steady hitch is 0.46 rad): the trailer must first swing out to build up its hitch.
direction: backward
limits: {speed_max: 0.2, steering_max: 0.5, hitch_max: 0.89, x_range: [-12.0, 12.0], y_range: [-12.0, 12.0]}
planner: {dt: 0.2, horizon: 60, shooting: multiple, solver: ipopt}
start: {x: 0.0, y: 8.0, yaw: 3.141592653589793, hitch: 0.0}
goal: {x: 0.0, y: -8.0, yaw: 0.0, hitch: 0.4636476090008061, tolerance: 0.1, yaw_tolerance: 0.1}
path: {type: arc, center: [0.0, 0.0], radius: 8.0, start_angle: 1.5707963267948966, end_angle: -1.5707963267948966, points: 2000}
max_time: 200.0
