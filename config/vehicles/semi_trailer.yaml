# Preset: a road semi-trailer (tractor wheelbase 5.74 m, kingpin to trailer axle 10.19 m, the fifth
# wheel over the drive axle, steering limit 45 deg), with the planner tuned for it.
#   ros2 launch tractor_trailer_nmpc vehicle_stack.launch.py vehicle_params:=<share>/config/vehicles/semi_trailer.yaml
# Every node reads vehicle.*; the planner also reads planner.* (applied after config/nmpc_planner.yaml).
# Measured: docs/results/courses.md (make courses).
/**:
  ros__parameters:
    vehicle:
      tractor_wheelbase: 5.74
      trailer_length: 10.19
      hitch_offset: 0.0
      width: 2.55
      tractor_front_overhang: 1.4
      tractor_rear_overhang: 0.9
      trailer_front_overhang: 1.2
      trailer_rear_overhang: 2.2
      track_width: 2.05
      wheel_radius: 0.5
      lidar_height: 3.8
    planner:
      dt: 0.4                  # the OCP's grid [s]
      control_period: 0.08     # 12.5 Hz control steps on that grid
      horizon_distance: 40.0   # [m] at speed_max: 16 s, 40 steps, 2.5 vehicle lengths
      speed_max: 2.5
      steering_max: 0.785      # 45 deg
      steer_rate_max: 0.5
      accel_max: 1.0
      hitch_max: 1.0
      safety_margin: 0.5
      route_clearance: 3.0
      transient_horizon: 30.0
      solver: rti
