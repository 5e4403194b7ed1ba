# nmpc_planner --ros-args --params-file config/vehicle.yaml --params-file config/nmpc_planner.yaml
#     [--params-file my_mission.yaml]
# (ros2 launch tractor_trailer_nmpc vehicle_stack.launch.py passes both files.)
#
# The vehicle comes from config/vehicle.yaml (vehicle.*), the goal from `goal` or goal_pose, the path
# from global_path, obstacles from perception (and `obstacles`). The planner.* values below are the
# NmpcSettings defaults; tt-bringup applies a scenario's values on top of this file.
# Read-only parameters are fixed at start-up; the others may be changed at run time
# (ros2 param set): a change is validated, and the NLP rebuilt at the next control tick.
/**:   # given to nmpc_planner alone; keyed /** so that a later file (overrides:=, a launch argument),
     # keyed /** or /**/nmpc_planner, overrides what it sets
  ros__parameters:
    autostart: true          # configure and activate at start; false = unconfigured until a lifecycle manager moves it (the stacks' lifecycle_manager does)
    # goal: [x, y, yaw]            # goal of the trailer axle in map_frame [m, m, rad]; unset = wait for goal_pose
    goal_tolerance: 0.1            # position tolerance at the goal [m]
    goal_yaw_tolerance: 0.1        # yaw tolerance at the goal [rad]
    direction: auto                # forward, backward or auto (from the start pose and the goal or path)
    # obstacles: [x1, y1, r1, ...] # known obstacles in map_frame [m], besides perception's
    use_perceived_obstacles: true  # obstacles from perception's markers; false = only the `obstacles` parameter
    wait_for_path: false           # do not start before global_path has arrived
    map_frame: map                 # frame of poses, paths, goals and obstacles
    base_frame: base_link          # frame id of the commands
    hitch_joint: hitch_joint       # name of the hitch in joint_states
    pose_timeout: 0.5              # brake when ndt_pose or joint_states is older [s]
    latency_compensation: true     # propagate the pose to the control tick
    stop_on_goal: true             # hold zero speed once the goal is reached
    route_lockstep: false          # a tick waits for a running route (re-)plan: true with a lockstep sim (tt-bringup sets it)
    input_lockstep: 0.0            # with a lockstep sim, the scan period: a tick at t uses the hitch at t and the pose and obstacles of the scan at t (tt-bringup sets it); 0 = the newest inputs
    input_wait: 0.5                # with input_lockstep, the longest a tick waits for those inputs [wall s]
    # -- generated from NmpcSettings (python -m evaluation.config_files); a test checks it --
    planner:
      # OcpSettings: The optimal control problem: its grid and horizon, model discretisation, cost weights, limits, obstacle constraints and terminal condition (what every backend solves).
      dt: 0.2  # Sampling time of the OCP's grid [s]. (range [0.01, 2]; read-only)
      horizon: 60  # Prediction horizon N [steps of dt]; ``horizon_time`` or ``horizon_distance`` set it instead. (range [2, 1000]; read-only)
      horizon_time: 0.0  # The horizon as a duration [s]: when > 0, N = ceil(horizon_time / dt) and ``horizon`` is not used. (range [0, 3600]; read-only)
      horizon_distance: 0.0  # The horizon as the travel at ``speed_max`` [m]: when > 0, N = ceil(horizon_distance / (speed_max dt)) and ``horizon`` is not used. Several trailer lengths keep a reversing trailer's swing in view. (range [0, 10000]; read-only)
      control_period: 0.0  # Period of the control steps [s], at most ``dt``; 0 = ``dt``. Shorter: ``step()`` is called at this rate (the planner node's control rate) while the OCP keeps its grid of ``dt``; the first stage's rate limits are those of one control period and the warm start shifts by it. (range [0, 2]; read-only)
      shooting: multiple  # Transcription: ``multiple`` (default) or ``single`` shooting. (one of multiple, single; read-only)
      integrator: rk4  # Discretisation of the model over one ``dt``: ``rk4`` or ``euler`` (the paper's). (one of rk4, euler; read-only)
      integrator_substeps: 1  # Integrator steps per ``dt``. (range [1, 100]; read-only)
      weight_position: 10.0  # Q on x and y of the trailer axle [1/m^2]. (range [0, 1e+06])
      weight_yaw: 1.0  # Q on trailer yaw [1/rad^2]. (range [0, 1e+06])
      weight_hitch: 0.5  # Q on the hitch angle [1/rad^2]. (range [0, 1e+06])
      weight_speed: 1.0  # R on speed error [s^2/m^2]. (range [0, 1e+06])
      weight_steer: 1.0  # R on steering error [1/rad^2]. (range [0, 1e+06])
      weight_speed_rate: 10.0  # Rd on the speed change per step [s^2/m^2]. (range [0, 1e+06])
      weight_steer_rate: 10.0  # Rd on the steering change per step [1/rad^2]. (range [0, 1e+06])
      terminal_weight_scale: 10.0  # P = terminal_weight_scale * Q. (range [0.001, 1e+06])
      speed_max: 0.2  # Hard bound on |v| [m/s]. (range [0.01, 20])
      steering_max: 0.5  # Hard bound on |steer| [rad]. (range [0.01, 1.5])
      hitch_max: 0.7  # Bound on |hitch| [rad] (soft when ``soft_constraints``). (range [0.05, 1.5])
      hitch_margin: 0.0  # The OCP keeps |hitch| within ``hitch_max - hitch_margin`` [rad]: room for model error on a real (or PyBullet) vehicle, so the true hitch stays within ``hitch_max``. (range [0, 0.7])
      # extra_hitch_max: [...]  # Bound on |hitch| [rad] of each trailer behind the first, front to back (``vehicle.extra_*``); empty: ``hitch_max`` for every hitch.
      accel_max: 0.5  # Hard bound on |dv/dt| [m/s^2]. (range [0.01, 10])
      steer_rate_max: 0.6  # Hard bound on |d steer/dt| [rad/s]. (range [0.01, 10])
      x_range: [-1000.0, 1000.0]  # Box on the trailer axle x [m]. (range [-1e+06, 1e+06])
      y_range: [-1000.0, 1000.0]  # Box on the trailer axle y [m]. (range [-1e+06, 1e+06])
      max_obstacles: 8  # Obstacle slots in the NLP; the nearest ones are used. (range [0, 64]; read-only)
      stage_obstacles: 0  # Slots each stage is constrained against: the ones nearest the body circles at that stage of the previous plan (of the cold start's roll-out when there is none); 0 = all ``max_obstacles``. Fewer rows make each QP iteration cheaper. (range [0, 64]; read-only)
      safety_margin: 0.3  # Extra clearance between body circles and obstacles [m]. (range [0, 5])
      moving_prediction: 3.0  # A moving obstacle is constrained over this much of the horizon, at its current velocity, and left out beyond [s]; static obstacles over the whole horizon. (range [0, 600])
      tractor_circles: 2  # Covering circles of the tractor body. (range [1, 10]; read-only)
      trailer_circles: 3  # Covering circles of the trailer body. (range [1, 10]; read-only)
      soft_constraints: true  # Slack on the hitch, box and obstacle constraints (exact L1 penalty). (read-only)
      slack_weight: 10000.0  # Linear penalty on slack [1/unit]; the quadratic one is ``slack_weight``. (range [0, 1e+09])
      terminal_constraint: none  # ``none``, ``equality`` (x_N = r_N) or ``region`` (|pos_N - r_N| <= terminal_tolerance). (one of none, equality, region; read-only)
      terminal_tolerance: 0.1  # Radius of the terminal region [m]. (range [0.001, 10])
      # TrackingSettings: How a mission's reference is made and supervised: path following, the path checks, the planned transients and the stall detector.
      mode: preview  # Path following: ``preview`` (reference over the whole horizon) or ``lookahead`` (Algorithm 2). (one of preview, lookahead; read-only)
      lookahead_distance: 3.0  # L of Algorithm 2 [m]; the target settles L - 1 m ahead of the trailer (needs L > 1). (range [1.01, 50])
      path_limit_margin: 0.1  # A path whose steady turn somewhere needs a hitch beyond ``hitch_max - hitch_margin`` or a steering beyond ``steering_max`` is refused; by at most this fraction of the limit it is accepted with a warning (tracked at the limit, off the path there). The same margin applies to ``path_error_max``. (range [0, 1])
      path_error_max: 0.5  # A path whose curvature changes faster than the hitch can follow is refused when the transients bound there (the least max path error any controller reaches, from the steady state before it) exceeds this [m]; 0 = not checked. (range [0, 100])
      transient_plan: true  # Path missions plan the transients that the path's steady state does not hold (a start off it, a curvature change ahead) with the smallest possible max path error, and track the plans (nmpc_planner.transient); false = the path's steady state from the first stage.
      transient_horizon: 60.0  # Longest planned transient [s] (never past 80 % of the path left). (range [1, 600])
      stall_time: 20.0  # A mission that gets no closer to its goal (0.2 m) for this long re-plans from where it is; when it stalls again without having got closer, it ends with outcome ``stalled`` [s]. (range [1, 3600])
      # RouteSettings: The route of a point-to-point mission, planned before the vehicle moves.
      global_route: true  # Point-to-point missions track a kinematically feasible trajectory to the goal pose, planned before the vehicle moves by the manoeuvre search (nmpc_planner.lattice; with ``direction: auto`` with as many changes of direction as the space needs) and refined (nmpc_planner.maneuver); false = the paper's goal-only reference.
      route_clearance: 2.0  # Clearance of the coarse route from obstacle edges [m]. (range [0.05, 20])
      route_lead_in: 0.0  # The coarse route's last turn ends this far before the goal and a straight leads on to it [m]: room for a long chain of trailers to settle before it stops (0: the turn ends on the goal). (range [0, 1000])
      route_optimize: true  # Each segment of the search's route is refined by one whole-mission trajectory optimisation that ends on its pose (nmpc_planner.trajopt; a segment it does not converge on is driven as the search found it); false = the coarse visibility-graph route as is, no search.
      search_time: 4.0  # Wall-time budget of the manoeuvre search that starts every point-to-point mission [s] (nmpc_planner.lattice): a goal it has not reached by then is refused (``no_route``, with the reason). (range [0.05, 600])
      search_resolution: 0.5  # Cell of the search's position grid [m]; a motion primitive drives the tractor three cells. (range [0.05, 10])
      search_headings: 72  # Heading bins of the search over a full turn. (range [8, 720])
      search_hitch_step: 0.1  # Spacing of the search's hitch bins [rad]; a primitive moves the first hitch by up to two. (range [0.01, 0.5])
      search_cusp_cost: 10.0  # Cost of a change of direction in the search [m of travel]: more, fewer cusps. (range [0, 1000])
      search_reverse_cost: 1.5  # Reversing travel costs this many times forward travel in the search. (range [1, 10])
      route_solver: fatrop  # Solver of that optimisation: ``fatrop`` (the problem stated stage-wise for a Riccati interior point, each stage with its nearest obstacles, about ten times faster on long routes; IPOPT takes over a route that fatrop does not solve) or ``ipopt`` (the problem with the total travel as one variable and every obstacle on every stage). (one of ipopt, fatrop; read-only)
      # BackendSettings: The control backend that solves the OCP each step, and its iteration and time budgets.
      solver: ipopt  # NLP solver: ``ipopt`` (the paper's), ``fatrop`` (structure-exploiting interior point), ``sqp`` (CasADi sqpmethod + qrqp, to convergence), ``sqp_rti`` (sqpmethod stopped after one exact-Hessian QP per step) or ``rti`` (Gauss-Newton real-time iteration: one to ``rti_max_qps`` warm-started QPs (``rti_qp``) per step, each one call of a single CasADi function; the Hessian is constant in multiple shooting and 2 J^T J of the cost's residuals in single shooting, a dense condensed QP) or ``acados`` (the same OCP generated with acados, one SQP_RTI step with HPIPM per control step; multiple shooting; nmpc_planner.acados_backend). (one of ipopt, fatrop, sqp, sqp_rti, rti, acados; read-only)
      max_iter: 200  # Iteration cap of the NLP solver per step. (range [1, 10000])
      max_cpu_time: 1.0  # Wall-time budget of one solve [s]; a late solve counts as a failure. (range [0.001, 120])
      rti_max_qps: 3  # ``rti``: at most this many QPs (Gauss-Newton steps) per control step. (range [1, 100])
      rti_tolerance: 0.1  # ``rti``: no further QP once the largest step of the variables is below this. (range [1e-09, 10])
      rti_qp: auto  # ``rti``: QP solver, ``qrqp`` (sparse active set), ``hpipm`` (Riccati interior point), ``qpoases`` or ``daqp`` (dense active set) or ``auto`` (single shooting: qpoases; multiple shooting: hpipm, which also completes the planned transients that ride the steering and hitch limits, where qrqp can declare the QP infeasible). (one of auto, qrqp, hpipm, qpoases, daqp; read-only)
      rti_qp_max_iter: 0  # ``rti`` with hpipm: its iteration cap per QP (0: hpipm's own). A long horizon's first QP from rest can need more (two trailers, 100 steps: 50). (range [0, 1000]; read-only)
      codegen: false  # ``rti`` with ``rti_qp: qrqp``: generate C for the step function, compile it with the system compiler (``cc``) and cache the library under ``$XDG_CACHE_HOME/tractor_trailer_nmpc``; without a compiler, or with another QP solver, the CasADi virtual machine is used (logged once). (read-only)
    # -- end of the generated block --

