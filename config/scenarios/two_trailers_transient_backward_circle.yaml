name: two_trailers_transient_backward_circle
description: >
  Three quarters of the two-trailer backward circle (radius 10 m, config/vehicles/two_trailers.yaml),
  reversing, from a start on the path with both hitches straight (the steady hitches are -0.46 / -0.55
  rad): in reverse each hitch is an unstable mode, and both must be folded to the circle's before the
  last trailer's axle can turn with it.
vehicle_params: two_trailers
direction: backward
limits: {x_range: [-10.0, 40.0], y_range: [-10.0, 35.0]}
start: {x: 10.0, y: 20.0, yaw: 0.0, hitch: [0.0, 0.0]}
goal: {x: 20.0, y: 10.0, yaw: -1.5707963267948966, tolerance: 0.2, yaw_tolerance: 0.1}
path: {type: arc, center: [10.0, 10.0], radius: 10.0, start_angle: 1.5707963267948966, end_angle: 6.283185307179586, points: 2000}
max_time: 150.0
