# Preset: a tractor with two trailers (tractor wheelbase 2.5 m; trailer 1: 5 m, hitched 0.5 m behind the
# tractor's rear axle; trailer 2: 5 m, hitched 1 m behind trailer 1's axle), with the planner tuned for it.
# The state's pose is trailer 2's axle. tt-bringup and ros2 launch (vehicle_params:=) run it through the
# full stack; every node takes the vehicle from this file, the URDF generated from it.
# Measured: docs/results/trailers.md (make trailers).
/**:
  ros__parameters:
    vehicle:
      tractor_wheelbase: 2.5
      trailer_length: 5.0
      hitch_offset: 0.5
      width: 2.0
      tractor_front_overhang: 0.8
      tractor_rear_overhang: 0.6
      trailer_front_overhang: 0.8
      trailer_rear_overhang: 1.0
      track_width: 1.7
      wheel_radius: 0.4
      lidar_height: 3.0
      extra_trailer_length: [5.0]
      extra_hitch_offset: [1.0]
    planner:
      dt: 0.2
      horizon_distance: 20.0   # [m] at speed_max: 20 s, 100 steps, 1.4 vehicle lengths
      speed_max: 1.0
      steering_max: 0.6
      steer_rate_max: 0.5
      accel_max: 0.5
      hitch_max: 0.8
      transient_horizon: 30.0  # [s] a planned transient's stages: 30 m, two chain lengths (60 s: 5 times the solve time)
      solver: rti              # real-time iterations (hpipm)
      search_resolution: 1.0   # [m] the manoeuvre search's cells (3 m primitives) for a 14 m chain
      search_time: 5.0         # [s] its budget: at 0.5 m / 4 s most tight-space goals ran out of it
      rti_qp_max_iter: 50      # hpipm's own cap fails the first QP from rest at 100 steps on a coarse route
