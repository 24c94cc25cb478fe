# yaml-language-server: $schema=../schemas/pipeline.schema.json
# examples/four_dots_fast.yaml tuned by `uvs tune examples/tune/robust_kalman.yaml` (docs/tune.md):
# robust_kalman's state noise, ViSP's adaptive gain in place of the constant gain, the trust
# region, the dither and the size of the goal Jacobian's probes, searched on 32 projected wide seeds
# (60 Optuna trials), then confirmed on 50 held-out rendered wide seeds against the untuned
# pipeline (benchmarks/results/tune.json): 50 of 50 converged, median time to converge 6.24 s
# (untuned: 50 of 50, 19.22 s), no re-probe, within the same velocity and acceleration limits.
#
#   uvs run examples/four_dots_tuned.yaml
#
# uvs tune robust_kalman.yaml: study 'robust_kalman', trial 8 of 60, objective 6.470; tuned values:
#   estimator.state_noise_per_rad=2024.0286281332842
#   controller.adaptive_gain.gain_at_zero=2.773041217778475
#   controller.adaptive_gain.gain_at_infinity=1.0927283138557207
#   controller.adaptive_gain.slope_at_zero=0.01825578966005717
#   controller.max_error_px=105.63935427593191
#   excitation.amplitude=0.11037514116430513
#   task.goal_probe_step_rad=0.055943071262569144
arm:
  type: sapien_arm
  joint_velocity_limit_rad_s: 3.15
camera:
  type: sapien_camera
  width: 640
  height: 480
  supersample: 2
features:
  type: white_blobs
  count: 4
estimator:
  type: robust_kalman
  state_noise_per_rad: 2024.0286281332842
  measurement_noise_px: 0.05
  loss: huber
  init: explore
  explore_step_rad: 0.01
controller:
  type: proportional
  gain: 0.5
  jacobian: blend
  blend_px: 10.0
  max_error_px: 105.63935427593191
  adaptive_gain:
    gain_at_zero: 2.773041217778475
    gain_at_infinity: 1.0927283138557207
    slope_at_zero: 0.01825578966005717
task:
  desired:
    from_joints:
    - -0.27288
    - -1.495515
    - 2.330066
    - -2.405347
    - -1.570796
    - -0.27288
  start:
    joints:
    - -0.14409
    - -1.683683
    - 1.656028
    - -1.543142
    - -1.570796
    - 1.426706
  hold_steps: 50
  max_steps: 3000
  goal_probe_step_rad: 0.055943071262569144
  limits:
    unwind: true
schedule:
  probe_duration_s: 0.1
  reprobe_on_stall: false
  outlier_gate_px: 3.0
excitation:
  amplitude: 0.11037514116430513
