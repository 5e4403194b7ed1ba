name: backward_margin_start
description: >
  Issue 7: a reversing mission that starts inside an obstacle's safety margin (0.2 m between
  the trailer's side and a post, margin 0.3 m). The soft obstacle constraint keeps the OCP
  feasible; the vehicle must reach the goal without touching the post.
direction: backward
limits: {speed_max: 0.5, steering_max: 0.5, hitch_max: 0.7, x_range: [-30.0, 30.0], y_range: [-20.0, 20.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: ipopt, tractor_circles: 3, trailer_circles: 6}
start: {x: 0.0, y: 0.0, yaw: 0.0, hitch: 0.0}
goal: {x: -15.0, y: 0.0, yaw: 0.0, hitch: 0.0, tolerance: 0.1, yaw_tolerance: 0.1}
obstacles:
  - {x: 1.0, y: 1.1, radius: 0.4}
max_time: 300.0
