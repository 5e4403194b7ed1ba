name: short_goal
description: >
  Point-to-point 10 m down a yard lane past one known post, with the coarse route and its
  trajectory optimisation on (no path given): the planner node test gives it a new goal
  mid-mission and checks that the route is re-planned off the control thread.
direction: forward
world: yard
limits: {speed_max: 1.0, steering_max: 0.5, hitch_max: 0.7, x_range: [-10.0, 50.0], y_range: [-10.0, 50.0]}
planner: {dt: 0.2, horizon: 30, shooting: multiple, solver: rti, hitch_margin: 0.03}
start: {x: 0.0, y: 0.0, yaw: 0.0, hitch: 0.0}
goal: {x: 10.0, y: 0.0, yaw: 0.0, hitch: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
obstacles:
  - {x: 5.0, y: 3.5, radius: 0.8}
max_time: 40.0
