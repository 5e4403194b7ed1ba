# tt-batch config/suites/goals.yaml --out out/goals   (make goals)
# Seeded random goal poses as a user sends them, 200 per direction (forward, backward) and 100 under
# direction auto, a third of those beside or behind the start (evaluation/goals.py draws them; the
# seed is the case's number), headless, two at a time on 2 cores.
suite: goals
description: >-
  Seeded random goal poses in an open yard, 0-3 obstacles, forward, backward and auto (a third of the
  auto goals beside or behind the start), on the headless plant with the rti solver
  (evaluation/goals.py draws them; the seed is the case's number).
mode: headless
timeout: 900            # wall seconds per case
report: {name: goals, title: Random goal poses (headless), command: make goals, summary: goals}
cases:
  - goals: {seeds: [0, 200], directions: [forward, backward]}
  - goals: {seeds: [0, 100], directions: [auto]}
