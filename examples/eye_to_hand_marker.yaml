# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# Eye-to-hand on a printed tag: the camera stands still beside the arm and watches an AprilTag
# (36h11, id 0, 0.10 m: its corners where the dots are) on the plate the tool carries. The task,
# estimator, law, dither and schedule are examples/eye_to_hand.yaml's (see there for each); only
# the target, the camera's supersampling and the extractor differ, as examples/marker.yaml differs
# from examples/four_dots_fast.yaml. Nothing is calibrated.
#
#   uvs run examples/eye_to_hand_marker.yaml

arm:
  type: sapien_arm
  joint_velocity_limit_rad_s: 3.15
  world:
    camera_mount: fixed           # the camera on a stand; the tag on a plate the tool carries
    target: marker                # one marker on the plate instead of the dots
    marker: {dictionary: apriltag_36h11, id: 0, size_m: 0.10, yaw_deg: 8}  # edges off the pixel grid
    fixed_camera:
      position_m: [-0.35, -0.95, 0.75]
      look_at_m: [-0.35, 0.0, 0.45]
    tool_plate: {size_m: 0.16, offset_m: 0.02}

camera:
  type: sapien_camera
  width: 640
  height: 480
  supersample: 4                # anti-aliasing: a straight edge moves in 1/k px steps where it lies on
                                # the pixel grid (dots' rims average the steps out at 2)

features:
  type: markers                 # corners 0-3 of the tag (top-left, top-right, bottom-right, bottom-left)
  dictionary: apriltag_36h11
  ids: [0]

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
