# tt-batch config/suites/fullstack_goals.yaml --out out/fullstack_goals   (make fullstack-goals)
# Goal poses sent on /goal_pose, as RViz's 2D Goal Pose sends them, to the full stack in the empty
# yard: a sideways goal forward, a bay beside the start under direction auto (a cusp).
suite: fullstack_goals
mode: fullstack
workers: 1
timeout: 1800
report: {name: fullstack-goals, title: Goal poses through the full stack, command: make fullstack-goals, summary: fullstack_goals}
cases:
  - scenario: fullstack_goal_sideways
    goal_pose: true
  - scenario: fullstack_goal_bay
    goal_pose: true
