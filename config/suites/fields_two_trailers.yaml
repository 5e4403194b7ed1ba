# tt-batch config/suites/fields_two_trailers.yaml --out out/fields_two_trailers
# The seeded random fields of `make fields` for the two-trailer preset (config/vehicles/two_trailers.yaml),
# each field 2.5 times as large (goal 80 m ahead, obstacles of radius 2-5 m, gaps of 11 m), driven on the
# coarse route (the route optimisation is for one trailer only): a horizon of 20 m forward and 12 m in
# reverse (docs/results/trailers.md, the horizons table). About an hour on 2 cores.
suite: fields_two_trailers
description: >-
  The seeded random fields of `make fields` for the two-trailer preset, scaled by 2.5, on the coarse
  route, forward (20 m horizon) and backward (12 m horizon).
mode: headless
timeout: 900            # wall seconds per case
report: {name: fields-two-trailers, title: Random obstacle fields with two trailers (headless),
         command: tt-batch config/suites/fields_two_trailers.yaml, summary: fields}
cases:
  - fields: {seeds: [0, 100], directions: [forward], vehicle_params: two_trailers, scale: 2.5}
    set: {planner.route_optimize: false}
  - fields: {seeds: [0, 100], directions: [backward], vehicle_params: two_trailers, scale: 2.5}
    set: {planner.route_optimize: false, planner.horizon_distance: 12.0}
