# yaml-language-server: $schema=../../schemas/suite.schema.json
# The trials that score one parameter set of examples/tune/robust_kalman.yaml: the fast pipeline
# (robust_kalman) on seeded wide starts, on the projection backend, no run directories kept.
name: tune_wide
pipeline: ../four_dots_fast.yaml
world: projected
set: [task.max_steps=1500]
trials: 32                 # the best of 60 sets is picked on these: with few, a set that passed them by luck wins
keep_runs: none
variants: [{name: fast}]
scenarios:
  - name: wide
    start:
      random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.10, distance_m: [0.35, 1.0], margin_px: 30}
