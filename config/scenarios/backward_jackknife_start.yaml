name: backward_jackknife_start
description: >
  Issue 7: a reversing mission that starts folded, |hitch| = 1.05 rad with a 0.7 rad limit
  (the paper's planner cannot recover from this). The planner pulls forward until the hitch
  is back within limits, then reverses 15 m to the goal. Judged from the moment the hitch is
  back within the limit (max_abs_hitch_after_start_rad).
direction: backward
limits: {speed_max: 0.5, steering_max: 0.5, hitch_max: 0.7, x_range: [-30.0, 30.0], y_range: [-20.0, 20.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: ipopt}
start: {x: 0.0, y: 0.0, yaw: 0.0, hitch: 1.05}
goal: {x: -15.0, y: 0.0, yaw: 0.0, hitch: 0.0, tolerance: 0.1, yaw_tolerance: 0.1}
max_time: 300.0
