# tt-batch config/suites/courses.yaml --out out/courses   (make courses)
# Seeded random curved courses (evaluation/courses.py draws them; the seed is the case's number)
# driven steering-only at a fixed speed by each vehicle preset, from starts on the course and off it
# (lateral m, heading deg, hitch deg, each with a random sign), headless, two at a time on 2 cores.
suite: courses
description: >-
  Seeded random curved courses (clothoid pieces within 60 % of the preset's hitch limit, lengths
  in vehicle lengths) driven at a fixed speed in steering-only mode by the vehicle presets
  (paper: config/vehicle.yaml; config/vehicles/yard_tractor.yaml, semi_trailer.yaml), from starts on
  the course and off it, on the headless plant. Passed: the end pose reached (the trailer axle
  crosses the end's line within 15 cm and 0.1 rad), no hitch violation, and the trailer's direction
  of travel never more than 45 deg off the course.
mode: headless
timeout: 900            # wall seconds per case
report: {name: courses, title: "Random courses per vehicle preset (headless, steering-only)", command: make courses, summary: courses}
cases:
  - courses: {seeds: [0, 100], directions: [backward], offsets: [[1, 5, 10], [2, 10, 20]], vehicle_params: semi_trailer}
  - courses: {seeds: [0, 20], directions: [backward, forward], offsets: [[0, 0, 0]], vehicle_params: semi_trailer}
  - courses: {seeds: [0, 20], directions: [forward], offsets: [[1, 5, 10]], vehicle_params: semi_trailer}
  - courses: {seeds: [0, 20], directions: [backward, forward], offsets: [[0, 0, 0], [1, 5, 10]], vehicle_params: yard_tractor}
  - courses: {seeds: [0, 10], directions: [backward, forward], offsets: [[0, 0, 0], [1, 5, 10]], vehicle_params: paper}
