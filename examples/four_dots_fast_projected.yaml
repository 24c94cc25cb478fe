# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# examples/four_dots_fast.yaml on the projection backend (docs/projected.md): the same arm,
# camera, task, estimator, controller and schedule, with no simulator and no renderer. The arm
# follows sapien_arm's measured drives; the camera's frames carry the dots as white_blobs would
# measure them on the rendered image, with the measurement error fitted to rendered frames.
#
#   uvs run examples/four_dots_fast_projected.yaml

arm:
  type: projected_arm
  joint_velocity_limit_rad_s: 3.15

camera:
  type: projected_camera
  width: 640
  height: 480
  supersample: 2

features:
  type: projected_points
  count: 4

estimator:
  type: robust_kalman
  state_noise_per_rad: 1000.0   # each entry's change per rad of joint travel, px/rad per rad
  measurement_noise_px: 0.05
  loss: huber                   # rows with innovations beyond 3 robust std are down-weighted, beyond 8 ignored
  init: explore                 # J0 from one 0.01 rad move per joint
  explore_step_rad: 0.01

controller:
  type: proportional
  gain: 0.5
  jacobian: blend               # (J_hat + J*) / 2, moving to J* below 10 px; J* probed at task.desired.from_joints
  blend_px: 10.0
  max_error_px: 150.0           # the image moves at most 0.5 x 150 = 75 px/s
  keep_in_view: {margin_px: 40}   # J_hat alone for a command that would take a dot within 40 px of the border

excitation:
  amplitude: 0.6                # dither speed = 0.6 x the commanded speed, at right angles to it
  period_s: 0.08
  fade_below_px: 5.0

task:
  desired:
    from_joints: [-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]
  start:
    joints: [-0.144090, -1.683683, 1.656028, -1.543142, -1.570796, 1.426706]
  tolerance_px: 0.1
  hold_steps: 50
  max_steps: 3000
  limits:
    unwind: true                # a wrist blocked at its +-2 pi limit turns by 2 pi the other way (docs/limits.md)

schedule:
  mode: lockstep
  control_period_s: 0.02
  estimator_period_s: 0.04
  feature_period_s: 0.02
  probe_duration_s: 0.1         # each exploratory move takes 0.1 s (and as long back)
  reprobe_on_stall: false       # no stall re-probes: the estimator keeps up
  outlier_gate_px: 3.0          # plus half the predicted motion of the point

record:
  dir: runs
  plots: true
