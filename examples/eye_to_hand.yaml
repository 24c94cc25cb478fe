# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# Eye-to-hand: the camera stands still beside the arm and watches the four dots on a plate the
# tool carries (docs/eye-to-hand.md). The paper's task seen from there: the goal shows the plate
# 0.5 m in front of the camera, facing it (the eye-in-hand goal image); the start has the
# plate rolled 90 deg about the optical axis and 0.8 m away. Everything after the world is
# examples/four_dots_fast.yaml's estimator, law and dither (an uncalibrated Jacobian does not care
# where the camera is; plugins/sapien_sim/geometry/eye_to_hand.py derives the joints), and one more lever:
# on the way the wrist may pass its singularity and reach the goal image with the wrist flipped,
# where J* (probed at the goal joints) describes another arm, so the blend trusts J* only where
# J_hat agrees with it (controller.blend_mismatch; docs/eye-to-hand.md).
#
#   uvs run examples/eye_to_hand.yaml
#   uvs run examples/eye_to_hand.yaml --set arm.type=projected_arm --set camera.type=projected_camera \
#       --set features.type=projected_points --set arm.world.camera_mount=fixed
#       (the projection backend, no renderer: a new type starts from its defaults, which are
#       this file's options but for camera_mount)

arm:
  type: sapien_arm
  joint_velocity_limit_rad_s: 3.15
  world:
    camera_mount: fixed           # the camera on a stand; the four dots on a plate the tool carries
    fixed_camera:
      position_m: [-0.35, -0.95, 0.75]
      look_at_m: [-0.35, 0.0, 0.45]
    tool_plate: {size_m: 0.16, offset_m: 0.02}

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
  blend_mismatch: 0.2           # J_hat alone where ||J_hat - J*|| / ||J*|| >= 0.4: J* is of another configuration
  max_error_px: 150.0           # the image moves at most 0.5 x 150 = 75 px/s

excitation:
  amplitude: 0.6                # four_dots_fast's dither: without it J_hat stays far from J in the directions the plate shows weakly
  period_s: 0.08
  fade_below_px: 5.0

task:
  desired:
    from_joints: [0.573193, -0.703977, 1.70772, 1.61055, -0.64154, 0.436508]
  start:
    joints: [-0.177405, -1.08563, 2.194782, -0.047962, -0.3522, 3.678614]
  tolerance_px: 0.1
  hold_steps: 50
  max_steps: 3000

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
