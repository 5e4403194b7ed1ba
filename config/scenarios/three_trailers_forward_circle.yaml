name: three_trailers_forward_circle
description: >
  The forward circle of two_trailers_forward_circle for a tractor with three trailers: the two-trailer
  vehicle (config/vehicles/two_trailers.yaml) with a 1 m converter dolly, hitched 0.8 m behind the first
  trailer's axle, and a 5 m trailer on the dolly's axle. A half circle of radius 10 m driven by the last
  trailer's axle, from the circle's steady state (model.steady_chain(0.1)).
vehicle_params: two_trailers
vehicle: {extra_trailer_length: [1.0, 5.0], extra_hitch_offset: [0.8, 0.0]}
direction: forward
limits: {x_range: [-10.0, 40.0], y_range: [-10.0, 35.0]}
start: {x: 10.0, y: 0.0, yaw: 0.0, hitch: [0.46078594, 0.16053548, 0.46364761]}
goal: {x: 10.0, y: 20.0, yaw: -3.141592653589793, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: arc, center: [10.0, 10.0], radius: 10.0, start_angle: -1.5707963267948966, end_angle: 1.5707963267948966, points: 2000}
max_time: 120.0
