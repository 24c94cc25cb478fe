# yaml-language-server: $schema=../../schemas/suite.schema.json
# The projection backend against the renderer (benchmarks/agreement.py runs this suite on both
# worlds, seed by seed): the estimators suite's variants the issue names, re-probes off, on the
# wide start distribution.
name: agreement
pipeline: ../../examples/four_dots_fast.yaml
set: [task.max_steps=2500]
trials: 50
keep_runs: none
variants:
  - name: fast
  - name: kalman_levers
    set: ["estimator={type: kalman}"]
  - name: broyden
    set: ["estimator={type: broyden}"]
  - name: rls
    set: ["estimator={type: rls}"]
  - name: oracle
    set: ["estimator={type: oracle}", excitation.amplitude=0]
  - name: paper
    pipeline: ../../examples/four_dots.yaml
    set: [schedule.reprobe_on_stall=false]
scenarios:
  - name: wide
    start:
      random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.10, distance_m: [0.35, 1.0], margin_px: 30}
