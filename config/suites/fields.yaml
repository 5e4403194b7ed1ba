# tt-batch config/suites/fields.yaml --out out/fields   (make fields)
# 200 seeded random obstacle fields per direction (evaluation/fields.py draws them; the seed is
# the field's number), headless, two at a time on 2 cores: about 40 minutes.
suite: fields
description: >-
  Seeded random fields of circular obstacles between a start and a goal, forward and backward, on
  the headless plant (evaluation/fields.py draws them; the seed is the field's number).
mode: headless
timeout: 900            # wall seconds per case
report: {name: fields, title: Random obstacle fields (headless), command: make fields, summary: fields}
cases:
  - fields: {seeds: [0, 200], directions: [forward, backward]}
