# tt-batch config/suites/fullstack_nav2.yaml --out out/fullstack_nav2   (make fullstack-nav2)
# The goal poses of fullstack_goals sent as navigate_to_pose action goals, as a Nav2 client sends
# them, and again every second while the mission runs (as bt_navigator re-sends its goal): a
# sideways goal forward, a bay beside the start under direction auto (forward, then reversing in).
suite: fullstack_nav2
mode: fullstack
workers: 1
timeout: 1800
report: {name: fullstack-nav2, title: Nav2 navigate_to_pose through the full stack, command: make fullstack-nav2, summary: fullstack_nav2}
cases:
  - scenario: fullstack_goal_sideways
    navigate: true
  - scenario: fullstack_goal_bay
    navigate: true
