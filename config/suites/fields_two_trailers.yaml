# tt-batch config/suites/fields_two_trailers.yaml --out out/fields_two_trailers
# The seeded random fields of `make fields` for the two-trailer preset (config/vehicles/two_trailers.yaml),
# each field 2.5 times as large (goal 80 m ahead, obstacles of radius 2-5 m, gaps of 11 m), the preset as
# shipped (the optimised route, a 20 m horizon). About 40 min on one worker.
suite: fields_two_trailers
description: >-
  The seeded random fields of `make fields` for the two-trailer preset as shipped (the optimised route, a
  20 m horizon), each field scaled by 2.5.
mode: headless
timeout: 900            # wall seconds per case
report: {name: fields-two-trailers, title: Two-trailer random fields (headless),
         command: tt-batch config/suites/fields_two_trailers.yaml, summary: fields}
cases:
  - fields: {seeds: [0, 100], directions: [forward], vehicle_params: two_trailers, scale: 2.5}
  - fields: {seeds: [0, 100], directions: [backward], vehicle_params: two_trailers, scale: 2.5}
