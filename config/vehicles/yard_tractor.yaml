# Preset: a yard (terminal) tractor with a short chassis trailer (tractor wheelbase 2.9 m, kingpin to
# trailer axle 7.5 m, the fifth wheel over the drive axle, steering limit 35 deg), with the planner
# tuned for it.
#   ros2 launch tractor_trailer_nmpc vehicle_stack.launch.py vehicle_params:=<share>/config/vehicles/yard_tractor.yaml
# Every node reads vehicle.*; the planner also reads planner.* (applied after config/nmpc_planner.yaml).
# Measured: docs/results/courses.md (make courses).
/**:
  ros__parameters:
    vehicle:
      tractor_wheelbase: 2.9
      trailer_length: 7.5
      hitch_offset: 0.0
      width: 2.5
      tractor_front_overhang: 1.0
      tractor_rear_overhang: 0.8
      trailer_front_overhang: 1.0
      trailer_rear_overhang: 1.8
      track_width: 2.0
      wheel_radius: 0.5
      lidar_height: 3.2
    planner:
      dt: 0.25                 # the OCP's grid [s]
      control_period: 0.05     # 20 Hz control steps on that grid
      horizon_distance: 25.0   # [m] at speed_max: 12.5 s, 50 steps, 2.4 vehicle lengths
      speed_max: 2.0
      steering_max: 0.61       # 35 deg
      steer_rate_max: 0.5
      accel_max: 1.0
      hitch_max: 0.9
      safety_margin: 0.4
      route_clearance: 2.5
      transient_horizon: 30.0
      solver: rti
