# tt-batch config/suites/fullstack.yaml --out out/fullstack   (make fullstack)
# The four full-stack scenarios through tt-bringup, one at a time: the report tabulates the
# real-time factor and each process's CPU, which cases side by side would share out.
suite: fullstack
mode: fullstack
workers: 1
timeout: 1800
report: {name: fullstack, title: Full stack in lockstep, command: make fullstack, summary: fullstack}
cases:
  - scenario: fullstack_forward_loop
  - scenario: fullstack_backward_loop
  - scenario: fullstack_forward_obstacles
  - scenario: fullstack_backward_obstacles
