# Parameters of the sim_bridge node:
#   sim_bridge --ros-args --params-file config/vehicle.yaml --params-file config/sim_time.yaml \
#       --params-file config/sim_bridge.yaml -p start:=[0.0,0.0,0.0,0.0]
# (ros2 run tractor_trailer_nmpc sim_bridge --ros-args --params-file ... on a ROS install)
/**:   # given to sim_bridge alone; keyed /** so that a later file (overrides:=, a launch argument),
     # keyed /** or /**/sim_bridge, overrides what it sets
  ros__parameters:
    world: yard             # a name under config/worlds/ or a world YAML path
    start: [20.243, -2.0, 0.0, 0.0]  # trailer axle [x, y, yaw, hitch] in map_frame [m, m, rad, rad]: the start of the yard lane loop (config/waypoints/yard_loop.csv); with N trailers the last one's axle and up to N hitches (those not given straight)
    # obstacles: [x1, y1, r1, ...] # obstacle cylinders added to the world [m]; unset = none
    moving_obstacles: ""     # moving cylinders, YAML/JSON text: [{x, y, radius, velocity: [vx, vy]} or {x, y, radius, waypoints: [[t, x, y], ...]}]; "" = none
    map_frame: map          # frame of the ground-truth poses
    lidar_frame: velodyne   # frame id of points_raw
    imu_frame: imu_link     # frame id of imu_raw
    odom_frame: odom        # frame of the wheel odometry on /odom (REP 105)
    base_frame: base_link   # the tractor's rear-axle frame, child of odom_frame
    publish_tf: true        # publish odom -> base_link on /tf
    realtime: false         # false: as fast as possible
    lockstep: true          # when not real time: wait at each control tick for its /ctrl_raw
    control_period: 0.2     # the planner's dt [s]
    lockstep_timeout: 2.0   # wall seconds to wait for a tick's command before braking on
    startup_timeout: 120.0  # wall seconds to wait for the first command
    startup_subscribers: 0  # before the first step, wait (at most startup_timeout) for this many subscribers of ground_truth/pose (tt-bringup: its monitor)
    startup_scan_subscribers: 0  # ... and until points_raw has this many (tt-bringup --record: localizer, perception, recorder)
    lockstep_sensors: true  # in lockstep, a scan goes out only once localization and perception answered the last
    sensor_timeout: 0.3     # wall seconds to wait for those answers (a lost scan is never answered)
    # hold_at: [t1, ...]    # in lockstep, stop before the first scan at or after each sim time [s] until lockstep/resume (tt-bringup's kill faults); unset = none
    step_period: 0.01       # publication step [s]: a whole number of physics steps
    physics_dt: 0.005       # fixed physics step [s]
    cmd_timeout: 0.5        # sim seconds after which a command is stale and the vehicle brakes
    command_speed_max: 20.0 # a faster command is rejected and the vehicle brakes [m/s]
    max_sim_time: 0.0       # 0 = run until shut down
    publish_initial_pose: true  # send the start pose once on initialpose when a localizer subscribes (no RViz needed)
    seed: 0
    gui: false
    imu_rate_hz: 100.0
    state_rate_hz: 20.0      # joint states and ground truth
    clock_rate_hz: 10.0      # /clock, with the scans (control ticks are always published)
    lidar:
      backend: analytic     # analytic (NumPy, ~3 ms/scan) or pybullet (rayTestBatch, ~45 ms/scan)
      channels: 16
      resolution_deg: 0.2
      max_range: 100.0
      rate_hz: 10.0
      range_noise: 0.01
      dropout: 0.0
    physics:
      friction: 1.0
    pid:
      steer_position_gain: 0.5
      steer_velocity_gain: 1.0
      steer_max_force: 2000.0
      wheel_velocity_gain: 1.0
      wheel_max_torque: 800.0
