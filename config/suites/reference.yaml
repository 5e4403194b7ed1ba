# tt-batch config/suites/reference.yaml --out out/reference   (make reference)
# A fixed reference for a change meant to keep behaviour: 40 goal poses, 20 obstacle fields and the
# paper's four scenarios headless, and two missions through the full stack in lockstep. Run it
# before and after, then: python -m evaluation.compare BEFORE/results.jsonl AFTER/results.jsonl
suite: reference
description: >-
  Behaviour reference: seeded goal poses (forward, backward, auto), obstacle fields (forward,
  backward) and the paper's four scenarios on the headless plant; a reversing obstacle mission and a
  bay with a cusp through the full stack in lockstep.
mode: headless
timeout: 900
cases:
  - goals: {seeds: [0, 14], directions: [forward, backward]}
  - goals: {seeds: [0, 12], directions: [auto]}
  - fields: {seeds: [0, 10], directions: [forward, backward]}
  - scenario: forward_circle
  - scenario: backward_circle
  - scenario: forward_obstacles
  - scenario: backward_obstacles
  - {scenario: fullstack_backward_obstacles, mode: fullstack, timeout: 1800}
  - {scenario: fullstack_goal_bay, mode: fullstack, timeout: 1800}
