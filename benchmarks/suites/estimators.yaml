# yaml-language-server: $schema=../../schemas/suite.schema.json
# The estimator issue's comparison: every built-in estimator inside uvs's fast pipeline
# (examples/four_dots_fast.yaml: excitation, mean Jacobian), the paper's method as it is, and the
# calibrated baselines (the true Jacobian), re-probes off everywhere, on the paper scenario and on
# seeded starts of the wide distribution.
#
#   uvs bench benchmarks/suites/estimators.yaml            # resumable: rerun to continue
#   uvs bench report bench-out/estimators.jsonl
#
# Time counts from the first exploratory move at the start pose to convergence (0.1 px held 1 s);
# probing at the goal while teaching (goal Jacobian) is reported apart (goal_probe_time_s).
name: estimators
pipeline: ../../examples/four_dots_fast.yaml
set: [task.max_steps=2500]         # 50 s of servoing: a trial not converged by then has failed
trials: 50
baseline: oracle
variants:
  - name: fast                      # the example: adaptive_kalman (fading)
  - name: adaptive_sage_husa
    set: [estimator.method=sage_husa]
  - name: kalman_levers             # the paper's filter, with the fast pipeline's levers
    set: ["estimator={type: kalman}"]
  - name: broyden
    set: ["estimator={type: broyden}"]
  - name: rls
    set: ["estimator={type: rls}"]
  - name: robust_kalman
    set: ["estimator={type: robust_kalman}"]
  - name: windowed_ls
    set: ["estimator={type: windowed_ls}"]
  - name: oracle                    # calibrated baseline: the same law and levers, the true J, no dither
    set: ["estimator={type: oracle}", excitation.amplitude=0]
  - name: paper                     # the paper's method as examples/four_dots.yaml runs it, re-probes off
    pipeline: ../../examples/four_dots.yaml
    set: [schedule.reprobe_on_stall=false]
  - name: oracle_paper_law          # the paper's law (J_hat only, gain 0.5) fed the true J
    pipeline: ../../examples/four_dots.yaml
    set: ["estimator={type: oracle}", schedule.reprobe_on_stall=false]
scenarios:
  - name: paper
    start: pipeline
    trials: 1
  - name: wide                      # rolls to +-120 deg, tilts to 20 deg, 0.1 m lateral, 0.35-1.0 m away
    start:
      random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.10, distance_m: [0.35, 1.0], margin_px: 30}
  - name: wide_outliers             # the same starts, 2 % of frames with one dot displaced 5-20 px
    start:
      random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.10, distance_m: [0.35, 1.0], margin_px: 30}
    set: [faults.feature_outliers.rate=0.02, faults.feature_outliers.min_px=5, faults.feature_outliers.max_px=20]
    variants: [fast, robust_kalman, oracle]
