# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# The paper's task (examples/four_dots.yaml: 4 white dots, camera rolled ~90 deg about the optical
# axis and ~0.3 m too far), servoed by uvs's best uncalibrated pipeline: no re-probes, converging
# about as fast as the same law fed the simulator's true Jacobian. Still nothing is calibrated.
# What differs from the paper's method, and why (README "Estimators", docs/estimators.md):
#   - robust_kalman: process noise per radian of joint travel (the paper's fixed Q of 1 (px/rad)^2
#     lets J_hat go stale within a second), each row of J with its own covariance, outlier rows
#     down-weighted or gated;
#   - excitation: a dither at right angles to the motion keeps every direction of J observed;
#   - controller.jacobian: blend: the law inverts the mean (J_hat + J*)/2 far from the goal and
#     moves to J*, probed at the taught goal, in the last pixels, where the arm barely moves and
#     J_hat learns next to nothing;
#   - controller.max_error_px: a trust region on the image step from far starts, so J_hat keeps up;
#   - controller.keep_in_view: the mean's image paths curve; a command that would take a dot near
#     the border uses J_hat alone, whose paths run straight to the goals;
#   - schedule.outlier_gate_px: a point that jumps away from where the joint motion puts it is
#     ignored for that frame (a reflection, a glitch), by the controller and the estimator;
#   - short exploratory moves (0.1 s each instead of 0.5 s).
#
#   uvs run examples/four_dots_fast.yaml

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
