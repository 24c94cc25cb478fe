# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# The paper's task (Peng & Wu 2020) on a printed tag: the eye-in-hand UR5-like arm servos the 4
# corners of an AprilTag (36h11, id 0, 0.10 m: its corners where the paper's dots are) to where
# they appear from 0.5 m straight above, starting rotated ~90 deg and ~0.3 m farther away. The
# estimator, controller and task are those of four_dots.yaml; only the target and the extractor
# differ. Nothing is calibrated.
#
#   uvs run examples/marker.yaml

arm:
  type: sapien_arm              # simulated arm; also creates the world the camera renders
  joint_velocity_limit_rad_s: 3.15
  world:
    target: marker              # one marker on the board instead of the dots
    marker: {dictionary: apriltag_36h11, id: 0, size_m: 0.10, yaw_deg: 8}  # edges off the pixel grid

camera:
  type: sapien_camera           # 640x480 on the flange; its intrinsics stay inside the simulator
  width: 640
  height: 480
  supersample: 4                # anti-aliasing: a straight edge moves in 1/k px steps where it lies on
                                # the pixel grid (dots' rims average the steps out at 2)

features:
  type: markers                 # corners 0-3 of each id (top-left, top-right, bottom-right, bottom-left)
  dictionary: apriltag_36h11
  ids: [0]

estimator:
  type: kalman                  # the paper's Algorithm 1
  measurement_noise_px: 0.1     # R = 0.1^2 I (px^2)
  state_noise: 1.0              # Q = 1^2 I ((px/rad)^2)
  init: explore                 # J0 from one 0.01 rad move per joint
  explore_step_rad: 0.01

controller:
  type: proportional            # u = gain * pinv(J_hat) (f* - f), clamped to the joint limits
  gain: 0.5                     # lambda, 1/s; 1.0 converges in fewer steps, 0.5 halves the image motion per
                                # frame: margin for a loaded machine whose frames come late (realtime)

task:
  desired:                      # f* is taught from the image rendered here (camera 0.5 m above the tag)
    from_joints: [-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]
  start:                        # rotated ~90 deg about the optical axis, ~0.3 m farther
    joints: [-0.144090, -1.683683, 1.656028, -1.543142, -1.570796, 1.426706]
  tolerance_px: 0.1             # stop when ||f* - f||_2 over all 8 coordinates < 0.1 px ...
  hold_steps: 50                # ... for 50 consecutive control steps (1 s: settled, not a noise dip)
  max_steps: 3000

schedule:
  mode: lockstep                # simulated clock, deterministic; `realtime` runs threads
  control_period_s: 0.02
  estimator_period_s: 0.04
  feature_period_s: 0.02

record:
  dir: runs
  plots: true
