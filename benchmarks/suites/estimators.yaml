# yaml-language-server: $schema=../../schemas/suite.schema.json
# The estimator issue's comparison: every built-in estimator inside uvs's fast pipeline
# (examples/four_dots_fast.yaml: robust_kalman, excitation, blend Jacobian, trust region, outlier
# gate), the paper's method as it is, and the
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
  - name: fast                      # the example: robust_kalman
  - name: adaptive_kalman           # the other estimators inside the same pipeline
    set: ["estimator={type: adaptive_kalman, method: fading}"]
  - name: adaptive_sage_husa
    set: ["estimator={type: adaptive_kalman, method: sage_husa}"]
  - name: kalman_levers             # the paper's filter (its own Q, R), with the fast pipeline's levers
    set: ["estimator={type: kalman}"]
  - name: broyden
    set: ["estimator={type: broyden}"]
  - name: rls
    set: ["estimator={type: rls}"]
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
    variants: [fast, adaptive_kalman, oracle]
  - name: wide_outliers_no_gate     # the same, with the outlier gate off: the estimator alone
    start:
      random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.10, distance_m: [0.35, 1.0], margin_px: 30}
    set: [faults.feature_outliers.rate=0.02, faults.feature_outliers.min_px=5, faults.feature_outliers.max_px=20,
          schedule.outlier_gate_px=null]
    variants: [fast, adaptive_kalman]
    trials: 25
