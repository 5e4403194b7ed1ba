name: three_trailers_backward_circle
description: >
  three_trailers_forward_circle reversed: the same half circle of radius 10 m from (10, 20) facing +x to
  (10, 0) facing -x, the last trailer leading, every one of the three hitches an unstable mode, from the
  circle's steady state (model.steady_chain(-0.1)).
vehicle_params: two_trailers
vehicle: {extra_trailer_length: [1.0, 5.0], extra_hitch_offset: [0.8, 0.0]}
direction: backward
limits: {x_range: [-10.0, 40.0], y_range: [-10.0, 35.0]}
start: {x: 10.0, y: 20.0, yaw: 0.0, hitch: [-0.46078594, -0.16053548, -0.46364761]}
goal: {x: 10.0, y: 0.0, yaw: -3.141592653589793, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: arc, center: [10.0, 10.0], radius: 10.0, start_angle: 1.5707963267948966, end_angle: 4.71238898038469, points: 2000}
max_time: 120.0
