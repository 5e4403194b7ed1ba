# nmpc_planner --ros-args --params-file config/nmpc_planner.yaml -p scenario:=SCENARIO.yaml
#
# Precedence: a planner.* value in this file > the scenario's planner:/limits: block > the
# defaults below (NmpcSettings). tt-bringup leaves planner.* out so that the scenario rules.
# Read-only (structural) parameters: dt, horizon, shooting, solver, integrator, integrator_substeps, max_obstacles, tractor_circles, trailer_circles, soft_constraints, terminal_constraint, mode, rti_qp, codegen.
# The others may be changed at run time (ros2 param set); a change is validated and the NLP
# rebuilt at the next control tick.
nmpc_planner:
  ros__parameters:
    scenario: ""                 # required: goal, limits, planner settings, optional path
    use_perceived_obstacles: true  # obstacles from perception; false = the scenario's
    pose_timeout: 0.5              # brake when /ndt_pose or /joint_states is older [s]
    latency_compensation: true     # propagate the pose to the control tick
    stop_on_goal: true             # hold zero speed once the goal is reached
    route_lockstep: false          # a tick waits for a running route (re-)plan: true with a lockstep sim (tt-bringup sets it)
    planner:
      dt: 0.2  # Sampling time [s].
      horizon: 60  # Prediction horizon N [steps].
      shooting: multiple  # Transcription: multiple (default) or single shooting.
      solver: ipopt  # NLP solver: ipopt (the paper's), fatrop, sqp, sqp_rti or rti (Gauss-Newton real-time iteration, the fastest).
      integrator: rk4  # Discretisation of the model over one dt: rk4 or euler (the paper's).
      integrator_substeps: 1  # Integrator steps per dt.
      mode: preview  # Path following: preview (reference over the whole horizon) or lookahead (Algorithm 2).
      lookahead_distance: 3.0  # L of Algorithm 2 [m]; the target settles L - 1 m ahead of the trailer (needs L > 1).
      weight_position: 10.0  # Q on x and y of the trailer axle [1/m^2].
      weight_yaw: 1.0  # Q on trailer yaw [1/rad^2].
      weight_hitch: 0.5  # Q on the hitch angle [1/rad^2].
      weight_speed: 1.0  # R on speed error [s^2/m^2].
      weight_steer: 1.0  # R on steering error [1/rad^2].
      weight_speed_rate: 10.0  # Rd on the speed change per step [s^2/m^2].
      weight_steer_rate: 10.0  # Rd on the steering change per step [1/rad^2].
      terminal_weight_scale: 10.0  # P = terminal_weight_scale * Q.
      speed_max: 0.2  # Hard bound on |v| [m/s].
      steering_max: 0.5  # Hard bound on |steer| [rad].
      hitch_max: 0.7  # Bound on |hitch| [rad] (soft when soft_constraints).
      hitch_margin: 0.0  # The OCP keeps |hitch| within hitch_max - hitch_margin [rad]: room for model error on a real (or PyBullet) vehicle, so the true hitch stays within hitch_max.
      accel_max: 0.5  # Hard bound on |dv/dt| [m/s^2].
      steer_rate_max: 0.6  # Hard bound on |d steer/dt| [rad/s].
      x_range: [-1000.0, 1000.0]  # Box on the trailer axle x [m].
      y_range: [-1000.0, 1000.0]  # Box on the trailer axle y [m].
      max_obstacles: 8  # Obstacle slots in the NLP; the nearest ones are used.
      safety_margin: 0.3  # Extra clearance between body circles and obstacles [m].
      tractor_circles: 2  # Covering circles of the tractor body.
      trailer_circles: 3  # Covering circles of the trailer body.
      soft_constraints: true  # Slack on the hitch, box and obstacle constraints (exact L1 penalty).
      slack_weight: 10000.0  # Linear penalty on slack [1/unit]; the quadratic one is slack_weight.
      terminal_constraint: none  # none, equality (x_N = r_N) or region (|pos_N - r_N| <= terminal_tolerance).
      terminal_tolerance: 0.1  # Radius of the terminal region [m].
      global_route: true  # Point-to-point missions with obstacles follow a coarse visibility-graph route (avoids the local minima of a short horizon); false = the paper's goal-only reference.
      route_clearance: 2.0  # Clearance of the coarse route from obstacle edges [m].
      route_optimize: true  # The coarse route is refined by one whole-mission trajectory optimisation into a feasible path that ends on the goal pose (nmpc_planner.trajopt); false = the coarse route as is.
      max_iter: 200  # Iteration cap of the NLP solver per step.
      max_cpu_time: 1.0  # Wall-time budget of one solve [s]; a late solve counts as a failure.
      rti_max_qps: 3  # rti: at most this many QPs (Gauss-Newton steps) per control step.
      rti_tolerance: 0.1  # rti: no further QP once the largest step of the variables is below this.
      rti_qp: auto  # rti: QP solver, qrqp, hpipm or auto (hpipm when there are obstacle slots, qrqp otherwise).
      codegen: false  # rti with qrqp: compile the step function to C once, cached under $XDG_CACHE_HOME/tractor_trailer_nmpc.
