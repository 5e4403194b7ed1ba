# tt-batch config/suites/fields_ipopt.yaml --out out/fields_ipopt
# The fields of config/suites/fields.yaml with the route optimisation on IPOPT
# (planner.route_solver): out/fields_ipopt/summary.md against docs/results/fields.md. About 35 minutes
# on 2 cores.
suite: fields_ipopt
description: >-
  The seeded random fields of `make fields`, the route optimisation solved by IPOPT.
mode: headless
timeout: 900            # wall seconds per case
report: {name: fields-ipopt, title: Random obstacle fields (headless; IPOPT routes),
         command: tt-batch config/suites/fields_ipopt.yaml, summary: fields}
cases:
  - fields: {seeds: [0, 200], directions: [forward, backward]}
    set: {planner.route_solver: ipopt}
