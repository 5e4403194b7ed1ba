name: two_trailers_forward_obstacles
description: >
  The paper's forward obstacle mission (Table 1) for a tractor with two trailers
  (config/vehicles/two_trailers.yaml), its field scaled by two: from (0, 0) facing +x to (80, 80) facing -y
  through five obstacles of 10 m diameter, on the optimised route (every hitch within its bound).
vehicle_params: two_trailers
direction: forward
limits: {x_range: [-10.0, 90.0], y_range: [-10.0, 90.0]}
start: {x: 0.0, y: 0.0, yaw: 0.0, hitch: 0.0}
goal: {x: 80.0, y: 80.0, yaw: -1.5707963267948966, hitch: 0.0, tolerance: 0.2, yaw_tolerance: 0.1}
obstacles:
  - {x: 24.0, y: 22.0, radius: 5.0}
  - {x: 54.0, y: 57.0, radius: 5.0}
  - {x: 40.0, y: 52.0, radius: 5.0}
  - {x: 50.0, y: 34.0, radius: 5.0}
  - {x: 16.0, y: 40.0, radius: 5.0}
max_time: 400.0
