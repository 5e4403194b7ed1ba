name: two_trailers_transient_forward_circle
description: >
  Three quarters of the two-trailer forward circle (radius 10 m, config/vehicles/two_trailers.yaml) from a
  start on the path with both hitches straight (the steady hitches are 0.46 / 0.55 rad): the chain must
  first build up both hitches, the tractor swinging out, before the last trailer's axle can turn with
  the circle.
vehicle_params: two_trailers
direction: forward
limits: {x_range: [-10.0, 40.0], y_range: [-10.0, 35.0]}
start: {x: 10.0, y: 0.0, yaw: 0.0, hitch: [0.0, 0.0]}
goal: {x: 0.0, y: 10.0, yaw: -1.5707963267948966, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: arc, center: [10.0, 10.0], radius: 10.0, start_angle: -1.5707963267948966, end_angle: 3.141592653589793, points: 2000}
max_time: 150.0
