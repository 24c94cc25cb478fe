# yaml-language-server: $schema=../../schemas/suite.schema.json
#
# Each built-in estimator on its own: the fast pipeline's excitation and trust region, but the law
# inverts J_hat alone (controller.jacobian: estimate, no goal Jacobian), so what the estimate is
# worth decides the run. Re-probes off. The wide start distribution of estimators.yaml.
#
#   uvs bench benchmarks/suites/estimators_alone.yaml
name: estimators_alone
pipeline: ../../examples/four_dots_fast.yaml
set: [task.max_steps=2500, controller.jacobian=estimate]
trials: 10
baseline: oracle
variants:
  - name: robust_kalman
  - name: adaptive_kalman
    set: ["estimator={type: adaptive_kalman, method: fading}"]
  - name: adaptive_sage_husa
    set: ["estimator={type: adaptive_kalman, method: sage_husa}"]
  - name: kalman
    set: ["estimator={type: kalman}"]
  - name: broyden
    set: ["estimator={type: broyden}"]
  - name: rls
    set: ["estimator={type: rls}"]
  - name: windowed_ls
    set: ["estimator={type: windowed_ls}"]
  - name: oracle
    set: ["estimator={type: oracle}", excitation.amplitude=0]
scenarios:
  - name: wide
    start:
      random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.10, distance_m: [0.35, 1.0], margin_px: 30}
