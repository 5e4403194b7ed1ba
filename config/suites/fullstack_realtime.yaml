# tt-batch config/suites/fullstack_realtime.yaml --out out/fullstack_realtime   (make fullstack-realtime)
# The same four scenarios paced at wall-clock time: real-time factor 1, missed control deadlines.
suite: fullstack-realtime
mode: fullstack
realtime: true
workers: 1
timeout: 1800
report: {name: fullstack-realtime, title: Full stack in real time, command: make fullstack-realtime,
         summary: fullstack}
cases:
  - scenario: fullstack_forward_loop
  - scenario: fullstack_backward_loop
  - scenario: fullstack_forward_obstacles
  - scenario: fullstack_backward_obstacles
