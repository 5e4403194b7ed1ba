# tt-batch config/suites/fields_fatrop.yaml --out out/fields_fatrop
# The fields of config/suites/fields.yaml with the route optimisation on fatrop
# (planner.route_solver): out/fields_fatrop/summary.md against docs/results/fields.md. About 35 minutes
# on 2 cores.
suite: fields_fatrop
description: >-
  The seeded random fields of `make fields`, the route optimisation solved by fatrop.
mode: headless
timeout: 900            # wall seconds per case
report: {name: fields-fatrop, title: Random obstacle fields (headless; fatrop routes),
         command: tt-batch config/suites/fields_fatrop.yaml, summary: fields}
cases:
  - fields: {seeds: [0, 200], directions: [forward, backward]}
    set: {planner.route_solver: fatrop}
