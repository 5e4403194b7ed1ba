name: two_trailers_jackknife_hitch2
description: >
  A reversing mission of the two-trailer vehicle (config/vehicles/two_trailers.yaml) that starts with
  hitch 2 folded to 1.0 rad against its 0.8 rad limit. The planner pulls forward until every hitch is
  back within its limit, then reverses to the goal 40 m behind on the optimised route. Judged from the
  moment every hitch is back within its limit (max_abs_hitch_after_start_rad).
vehicle_params: two_trailers
direction: backward
limits: {x_range: [-60.0, 40.0], y_range: [-30.0, 30.0]}
start: {x: 0.0, y: 0.0, yaw: 0.0, hitch: [0.0, 1.0]}
goal: {x: -40.0, y: 0.0, yaw: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
max_time: 300.0
