# nmpc_planner --ros-args --params-file config/nmpc_planner.yaml -p scenario:=SCENARIO.yaml
#
# Precedence: a planner.* value in this file > the scenario's planner:/limits: block > the
# defaults below (NmpcSettings). tt-bringup leaves planner.* out so that the scenario rules.
# Read-only (structural) parameters: dt, horizon, shooting, solver, integrator, integrator_substeps, max_obstacles, tractor_circles, trailer_circles, soft_constraints, terminal_constraint, mode.
# The others may be changed at run time (ros2 param set); a change is validated and the NLP
# rebuilt at the next control tick.
nmpc_planner:
  ros__parameters:
    scenario: ""                 # required: goal, limits, planner settings, optional path
    use_perceived_obstacles: true  # obstacles from perception; false = the scenario's
    pose_timeout: 0.5              # brake when /ndt_pose or /joint_states is older [s]
    latency_compensation: true     # propagate the pose to the control tick
    stop_on_goal: true
    planner:
      dt: 0.2
      horizon: 60
      shooting: multiple
      solver: ipopt
      integrator: rk4
      integrator_substeps: 1
      mode: preview
      lookahead_distance: 3.0
      weight_position: 10.0
      weight_yaw: 1.0
      weight_hitch: 0.5
      weight_speed: 1.0
      weight_steer: 1.0
      weight_speed_rate: 10.0
      weight_steer_rate: 10.0
      terminal_weight_scale: 10.0
      speed_max: 0.2
      steering_max: 0.5
      hitch_max: 0.7
      hitch_margin: 0.0
      accel_max: 0.5
      steer_rate_max: 0.6
      x_range: [-1000.0, 1000.0]
      y_range: [-1000.0, 1000.0]
      max_obstacles: 8
      safety_margin: 0.3
      tractor_circles: 2
      trailer_circles: 3
      soft_constraints: true
      slack_weight: 10000.0
      terminal_constraint: none
      terminal_tolerance: 0.1
      global_route: true
      route_clearance: 2.0
      max_iter: 200
      max_cpu_time: 1.0
