# ndt_localizer --ros-args --params-file config/ndt_localizer.yaml
/**:   # given to ndt_localizer alone; keyed /** so that a later file (overrides:=, a launch argument),
     # keyed /** or /**/ndt_localizer, overrides what it sets
  ros__parameters:
    autostart: true          # configure and activate at start; false = unconfigured until a lifecycle manager moves it (the stacks' lifecycle_manager does)
    map_file: ""             # empty = the package's config/maps/yard.pcd (tt-ndt-mapping)
    map_frame: map           # frame of the map and of the published poses
    max_points: 500000       # a scan with more points is rejected (bounds the work per message)
    threads: 1               # open3d worker threads; 1 = bit-reproducible, 0 = all cores
    initial_pose: [0.0]      # trailer axle [x, y, yaw] in map; [0.0] = wait for /initialpose
    lidar_height: -1.0       # < 0 = from the vehicle config
    publish_tf: true         # publish map -> odom on /tf (REP 105: the localizer owns it)
    pose_covariance: [0.0225, 0.0225, 0.0225, 0.000625, 0.000625, 0.000625]  # variances of ndt_pose_with_covariance (base_link, for an EKF): x, y, z [m^2], roll, pitch, yaw [rad^2]; Autoware ndt_scan_matcher's fixed defaults: tune them, they are not measured
    odom_frame: odom         # frame of the wheel odometry (/odom)
    base_frame: base_link    # the odometry's child frame (tractor rear axle)
    lidar_frame: velodyne    # the URDF link the matched pose is of
    hitch_joint: hitch_joint # joint_states name of the hitch angle (lidar -> base_link goes through it)
    urdf_file: ""            # the vehicle's URDF; empty = generated from the vehicle.* parameters
    ndt:
      cells: [2.0, 1.0]      # NDT cell sizes, coarse to fine [m]
      scan_voxel: 0.4        # [m]
      max_iterations: 30
      tracking_gap: 0.15     # while scans match this close in time, only the finest cell is used; 0 = always all [s]
      min_fitness: 0.6       # reject a match below this
      max_correction: 1.0    # reject a match that moves the prediction further [m]
      max_range: 30.0        # [m]; 60 m: 2.1 mm RMSE at 19 ms a scan, 30 m: 3.0 mm at 11 ms (tt-localization-eval)
      map_voxel: 0.35        # the map thinned for matching (a 1 m NDT cell needs 6 points); 0 = as loaded [m]
      search_xy: 2.0         # after an initial pose, the first match searches positions within +- this of it [m]
      search_yaw: 0.35       # ... and headings within +- this; both 0 = no search [rad]
      search_after: 1.0      # with no match accepted for this long, the next match searches around the prediction; 0 = never [s]
      search_min_fitness: 0.8 # a searched pose must fit at least this well (the right one fits better than any wrong one)
