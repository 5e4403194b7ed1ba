name: fullstack_goal_sideways
description: >
  Full stack, a goal pose sent as a user sends it first: in the empty yard, 18 m ahead and 14 m to
  the left of the start, facing left (a quarter turn), driving forward. The planner plans a feasible
  trajectory to the pose before moving and tracks it on the NDT pose.
direction: forward
world: yard
limits: {speed_max: 0.5, steering_max: 0.5, hitch_max: 0.7, x_range: [-5.0, 45.0], y_range: [-5.0, 45.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: rti, hitch_margin: 0.03}
start: {x: 2.0, y: 10.0, yaw: 0.0, hitch: 0.0}
goal: {x: 20.0, y: 24.0, yaw: 1.5707963267948966, hitch: 0.0, tolerance: 0.1, yaw_tolerance: 0.1}
max_time: 300.0
