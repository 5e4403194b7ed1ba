# tt-batch config/suites/fullstack_record.yaml --out out/fullstack_record   (make fullstack-record)
# The four full-stack scenarios as in config/suites/fullstack.yaml, each recording a rosbag2
# (tt-bringup --record): the real-time factor and the CPU of each process, the recorder's included.
suite: fullstack-record
mode: fullstack
record: true
workers: 1
timeout: 1800
report: {name: fullstack-record, title: Full stack recording a rosbag2,
         command: make fullstack-record, summary: fullstack}
cases:
  - scenario: fullstack_forward_loop
  - scenario: fullstack_backward_loop
  - scenario: fullstack_forward_obstacles
  - scenario: fullstack_backward_obstacles
