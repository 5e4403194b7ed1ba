name: nav2_yard
description: >
  The simulated vehicle in the empty yard for the Nav2 action tests (test_nav2.py): the planner is
  started without a goal and takes its missions from navigate_to_pose / follow_path; one known post
  at (16, 14).
direction: forward
world: yard
limits: {speed_max: 1.0, steering_max: 0.5, hitch_max: 0.7, x_range: [-5.0, 45.0], y_range: [-5.0, 45.0]}
planner: {dt: 0.2, horizon: 30, shooting: multiple, solver: rti, hitch_margin: 0.03}
start: {x: 2.0, y: 10.0, yaw: 0.0, hitch: 0.0}
goal: {x: 14.0, y: 10.0, yaw: 0.0, hitch: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
obstacles:
  - {x: 16.0, y: 14.0, radius: 0.6}
max_time: 120.0
