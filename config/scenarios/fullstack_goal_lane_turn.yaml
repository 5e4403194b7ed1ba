name: fullstack_goal_lane_turn
description: >
  Full stack, direction auto: turn round in a lane 12 m wide (the trailer axle's position box, 1.2 times
  the trailer's tightest turning diameter) in the empty part of the yard, the goal the start turned
  half round. No single direction has the room; the planner turns with changes of direction, stopping
  at each cusp.
direction: auto
world: yard
limits: {speed_max: 0.5, steering_max: 0.5, hitch_max: 0.7, x_range: [-2.0, 40.0], y_range: [8.0, 20.0]}
planner: {dt: 0.2, horizon: 40, shooting: multiple, solver: rti, hitch_margin: 0.03}
start: {x: 14.0, y: 14.0, yaw: 0.0, hitch: 0.0}
goal: {x: 14.0, y: 14.0, yaw: 3.141592653589793, hitch: 0.0, tolerance: 0.1, yaw_tolerance: 0.1}
max_time: 400.0
