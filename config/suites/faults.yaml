# tt-batch config/suites/faults.yaml --out out/faults   (make faults)
# The demo scenario under each fault of tt-bringup --fault, one at a time (the lossy faults wait
# for lost messages in wall-clock time, so cases side by side would change what is lost).
suite: faults
mode: fullstack
workers: 1
timeout: 900
report: {name: faults, title: Faults in the full stack, command: make faults, summary: faults}
cases:
  - scenario: fullstack_backward_obstacles
    faults: [drop_pose:0.5, delay_pose:0.3, pose_noise:0.05, stall_localizer:3@10, drop_points:0.3,
             kill_localizer:10, kill_perception:12]
