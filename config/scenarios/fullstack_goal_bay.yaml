name: fullstack_goal_bay
description: >
  Full stack, direction auto: a bay beside the start (its opening towards the start's lane), in a
  part of the empty yard with no room behind the start nor beyond the bay (the position box). Neither
  direction alone reaches the pose; the planner pulls forward past the bay, stops at a cusp and
  reverses in.
direction: auto
world: yard
limits: {speed_max: 0.5, steering_max: 0.5, hitch_max: 0.7, x_range: [-2.0, 40.0], y_range: [-5.0, 24.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: rti, hitch_margin: 0.03}
start: {x: 2.0, y: 10.0, yaw: 0.0, hitch: 0.0}
goal: {x: 14.0, y: 20.0, yaw: -1.5707963267948966, hitch: 0.0, tolerance: 0.1, yaw_tolerance: 0.1}
max_time: 400.0
