name: backward_circle_paper_start
description: >
  The paper's own start pose for this circle: on the path with the hitch at 0. The trailer
  runs along the tangent until the hitch builds up, so no controller keeps the path error
  below what `tt-bound` prints (1.00 m forward, 0.41 m backward).
direction: backward
limits: {speed_max: 0.2, steering_max: 0.5, hitch_max: 0.89, x_range: [-5.0, 25.0], y_range: [-5.0, 20.0]}
planner: {dt: 0.2, horizon: 60, shooting: multiple, solver: ipopt}
start: {x: 5.0, y: 10.0, yaw: 0.0, hitch: 0.0}
goal: {x: 5.0, y: 0.0, yaw: -3.141592653589793, hitch: -0.6747409422235527, tolerance: 0.1, yaw_tolerance: 0.1}
path: {type: arc, center: [5.0, 5.0], radius: 5.0, start_angle: 1.5707963267948966, end_angle: 4.71238898038469, points: 2000}
max_time: 150.0
