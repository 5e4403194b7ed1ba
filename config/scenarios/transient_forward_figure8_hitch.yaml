name: transient_forward_figure8_hitch
description: >
  Forward along the figure eight of transient_backward_figure8_offset from its start, with the hitch
  straight (the first circle's steady hitch is 0.67 rad).
direction: forward
limits: {speed_max: 0.2, steering_max: 0.5, hitch_max: 0.89, x_range: [-12.0, 12.0], y_range: [-13.0, 13.0]}
planner: {dt: 0.2, horizon: 60, shooting: multiple, solver: ipopt}
start: {x: 0.0, y: 0.0, yaw: 0.0, hitch: 0.0}
goal: {x: -5.0, y: -5.0, yaw: 1.5707963267948966, hitch: -0.6747409422235527, tolerance: 0.1, yaw_tolerance: 0.1}
path: {type: waypoints, file: ../waypoints/figure_eight.csv}
max_time: 400.0
