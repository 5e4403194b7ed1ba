# perception --ros-args --params-file config/perception.yaml
/**:   # given to perception alone; keyed /** so that a later file (overrides:=, a launch argument),
     # keyed /** or /**/perception, overrides what it sets
  ros__parameters:
    autostart: true          # configure and activate at start; false = unconfigured until a lifecycle manager moves it (the stacks' lifecycle_manager does)
    map_frame: map           # frame of the lidar pose and of the obstacle markers
    max_points: 500000       # a scan with more points is rejected (bounds the work per message)
    threads: 1               # open3d worker threads; 1 = bit-reproducible, 0 = all cores
    voxel: 0.15              # voxel filter [m]
    min_range: 1.0           # [m]
    max_range: 25.0          # obstacles are clustered within this range [m]
    z_max: 1.0               # ignore points this far above the lidar [m]
    pose_tolerance: 0.15     # max stamp gap between a scan and the lidar pose used [s]
    ground:
      method: plane          # plane (RANSAC fit) or height (flat ground)
      threshold: 0.25        # [m]
    cluster:
      tolerance: 0.6         # Euclidean clustering distance [m]
      min_points: 8
      max_points: 20000
      max_diameter: 8.0      # bigger clusters are structures, not obstacles [m]
    track:
      gate: 1.5              # association gate [m]
      confirm: 2             # hits before a track is published
      max_misses: 5          # misses within range before a track is dropped
      moving_speed: 0.3      # a track whose filtered speed exceeds this is moving [m/s]
      moving_distance: 1.0   # ... once it is this far from where it was first seen [m]
      accel: 1.0             # std of a moving obstacle's acceleration in the constant-velocity filter [m/s^2]
