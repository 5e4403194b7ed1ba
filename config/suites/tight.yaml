# tt-batch config/suites/tight.yaml --out out/tight   (make tight)
# Seeded tight-space goals under direction auto (evaluation/tight.py draws them; the seed is the case's
# number): turns in a lane 1.2-2 turning diameters wide, bays between two posts with 0.5-1 m to spare
# on each side, parallel shifts in a narrow strip; the paper vehicle (IPOPT) and the two-trailer
# preset as shipped, headless, two at a time on 2 cores.
suite: tight
description: >-
  Seeded tight-space goals (direction auto): turns in a lane 1.2-2 turning diameters wide (the trailer
  axle's box), bays between two posts with 0.5-1 m to spare between the body and each post, parallel
  shifts in a narrow strip; the paper vehicle with IPOPT and the two-trailer preset as shipped, on the
  headless plant (evaluation/tight.py draws them; the seed is the case's number).
mode: headless
timeout: 900            # wall seconds per case
report: {name: tight, title: Tight spaces (headless), command: make tight, summary: tight}
cases:
  - tight: {seeds: [0, 67], kinds: [lane, bay, shift]}
  - tight: {seeds: [0, 20], kinds: [lane, bay, shift], vehicle_params: two_trailers}
