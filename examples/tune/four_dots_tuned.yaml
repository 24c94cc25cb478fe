# yaml-language-server: $schema=../../schemas/pipeline.schema.json
# examples/four_dots_fast.yaml with robust_kalman and the law tuned by examples/tune/robust_kalman.yaml
# on six projected wide seeds (9 Optuna trials; docs/tune.md). Not yet confirmed on 50 rendered seeds.
# uvs tune robust_kalman.yaml: study 'robust_kalman', trial 4 of 10, objective 7.440; tuned values:
#   estimator.state_noise_per_rad=1368.0095279726925
#   controller.gain=1.8735142850975237
#   controller.max_error_px=74.86262036926043
#   excitation.amplitude=0.08712929970154071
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
  state_noise_per_rad: 1368.0095279726925
  measurement_noise_px: 0.05
  loss: huber
  init: explore
  explore_step_rad: 0.01
controller:
  type: proportional
  gain: 1.8735142850975237
  jacobian: blend
  blend_px: 10.0
  max_error_px: 74.86262036926043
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
schedule:
  probe_duration_s: 0.1
  reprobe_on_stall: false
  outlier_gate_px: 3.0
excitation:
  amplitude: 0.08712929970154071
