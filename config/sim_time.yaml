# Every node of the simulated stack runs on the simulator's /clock (the launch files and
# tt-bringup pass this file to each node of the sim stack; the vehicle stack does not).
/**:
  ros__parameters:
    use_sim_time: true
