# tt-batch config/suites/fields_stage_obstacles.yaml --out out/fields_stage_obstacles --report docs/results
# The first 50 fields per direction of config/suites/fields.yaml with each stage constrained against
# its two nearest obstacle slots (planner.stage_obstacles: 2) instead of all of them:
# docs/results/fields-stage-obstacles.md against docs/results/fields.md. About 10 minutes on 2 cores.
suite: fields_stage_obstacles
description: >-
  The seeded random fields of `make fields` (the first 50 per direction), each stage of the OCP
  constrained against its two nearest obstacle slots (planner.stage_obstacles: 2).
mode: headless
timeout: 900            # wall seconds per case
report: {name: fields-stage-obstacles, title: Random obstacle fields (headless; stage_obstacles 2),
         command: tt-batch config/suites/fields_stage_obstacles.yaml, summary: fields}
cases:
  - fields: {seeds: [0, 50], directions: [forward, backward]}
    set: {planner.stage_obstacles: 2}
