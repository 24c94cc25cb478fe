# yaml-language-server: $schema=../schemas/pipeline.schema.json
# examples/four_dots_fast.yaml tuned by `uvs tune examples/tune/robust_kalman_wider.yaml`
# (docs/tune.md) over wide and wider starts: the same space as examples/four_dots_tuned.yaml
# (state noise, adaptive gain, trust region, dither, goal probes) with keep_in_view on, scored on 32
# projected wide and 32 projected wider seeds (60 Optuna trials), then confirmed on held-out
# rendered seeds of both against the untuned pipeline (benchmarks/results/tune_wider.json): 50 of
# 50 wide and 44 of 50 wider starts converged, as untuned, median 15.30 s over all 100 (untuned
# 19.77 s), no re-probe, within the same velocity and acceleration limits.
# four_dots_tuned.yaml is the fastest where every dot starts well inside the image; this one is
# slower there and keeps more of the starts near the border or near a half-turn roll.
#
#   uvs run examples/four_dots_tuned_wider.yaml
#
# uvs tune robust_kalman_wider.yaml: study 'robust_kalman_wider', trial 52 of 60, objective 31.875; tuned values:
#   estimator.state_noise_per_rad=295.26034285051753
#   controller.adaptive_gain.gain_at_zero=1.4014619541352775
#   controller.adaptive_gain.gain_at_infinity=0.620908581688838
#   controller.adaptive_gain.slope_at_zero=0.37519712324272975
#   controller.max_error_px=80.7988508739708
#   excitation.amplitude=0.5895959699455431
#   task.goal_probe_step_rad=0.07301433265980987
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
  state_noise_per_rad: 295.26034285051753
  measurement_noise_px: 0.05
  loss: huber
  init: explore
  explore_step_rad: 0.01
controller:
  type: proportional
  gain: 0.5
  jacobian: blend
  blend_px: 10.0
  max_error_px: 80.7988508739708
  keep_in_view:
    margin_px: 40
  adaptive_gain:
    gain_at_zero: 1.4014619541352775
    gain_at_infinity: 0.620908581688838
    slope_at_zero: 0.37519712324272975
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
  goal_probe_step_rad: 0.07301433265980987
  limits:
    unwind: true
schedule:
  probe_duration_s: 0.1
  reprobe_on_stall: false
  outlier_gate_px: 3.0
excitation:
  amplitude: 0.5895959699455431
