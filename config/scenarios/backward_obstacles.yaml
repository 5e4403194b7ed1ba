name: backward_obstacles
description: >
  Paper Table 1 reversed (the paper: "the only difference is the vehicle orientation at the
  initial and target positions"): from (0, 0) facing -x, reversing to (40, 40) facing +y,
  trailer first, through the same five obstacles of 5 m diameter.
direction: backward
limits: {speed_max: 0.2, steering_max: 0.5, hitch_max: 0.7, x_range: [-5.0, 45.0], y_range: [-5.0, 45.0]}
planner: {dt: 0.2, horizon: 60, shooting: multiple, solver: ipopt}
start: {x: 0.0, y: 0.0, yaw: 3.141592653589793, hitch: 0.0}
goal: {x: 40.0, y: 40.0, yaw: 1.5707963267948966, hitch: 0.0, tolerance: 0.05, yaw_tolerance: 0.1}
obstacles:
  - {x: 12.0, y: 11.0, radius: 2.5}
  - {x: 27.0, y: 28.5, radius: 2.5}
  - {x: 20.0, y: 26.0, radius: 2.5}
  - {x: 25.0, y: 17.0, radius: 2.5}
  - {x: 8.0, y: 20.0, radius: 2.5}
max_time: 600.0
