name: two_trailers_backward_circle
description: >
  The paper's backward circle (Table 5) for a tractor with two trailers (config/vehicles/two_trailers.yaml),
  scaled to its size: a half circle of radius 10 m from (10, 20) facing +x to (10, 0) facing -x,
  reversing (the last trailer leads; in reverse each hitch is an unstable mode). The vehicle starts on
  the path in the circle's steady state (model.steady_chain(-0.1)).
vehicle_params: two_trailers
direction: backward
limits: {x_range: [-10.0, 40.0], y_range: [-10.0, 35.0]}
start: {x: 10.0, y: 20.0, yaw: 0.0, hitch: [-0.46300610, -0.55321002]}
goal: {x: 10.0, y: 0.0, yaw: -3.141592653589793, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: arc, center: [10.0, 10.0], radius: 10.0, start_angle: 1.5707963267948966, end_angle: 4.71238898038469, points: 2000}
max_time: 120.0
