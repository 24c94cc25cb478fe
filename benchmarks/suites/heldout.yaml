# yaml-language-server: $schema=../../schemas/suite.schema.json
# A held-out check of examples/four_dots_fast.yaml: seeds 100-129 of the wide distribution of
# estimators.yaml, never looked at while the pipeline was tuned (that used seeds 0-49).
#
#   uvs bench benchmarks/suites/heldout.yaml
name: heldout
pipeline: ../../examples/four_dots_fast.yaml
set: [task.max_steps=2500]
trials: 30
first_seed: 100
baseline: oracle
variants:
  - name: fast
  - name: oracle
    set: ["estimator={type: oracle}", excitation.amplitude=0]
scenarios:
  - name: wide
    start:
      random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.10, distance_m: [0.35, 1.0], margin_px: 30}
  - name: wide_outliers
    start:
      random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.10, distance_m: [0.35, 1.0], margin_px: 30}
    set: [faults.feature_outliers.rate=0.02, faults.feature_outliers.min_px=5, faults.feature_outliers.max_px=20]
    variants: [fast]
