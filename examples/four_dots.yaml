# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# The paper's experiment (Peng & Wu 2020) in simulation: an eye-in-hand UR5-like arm servos 4
# white dots to where they appear when the camera looks straight at the board from 0.5 m,
# starting rotated ~90 deg about the optical axis and ~0.3 m farther away. Nothing is
# calibrated: the estimator and controller see only joint angles and pixel coordinates.
#
#   uvs run examples/four_dots.yaml
#   uvs run examples/four_dots.yaml --set schedule.mode=realtime

arm:
  type: sapien_arm              # simulated arm; also creates the world the camera renders
  joint_velocity_limit_rad_s: 3.15
  world: {}                     # the robot URDF, physics, board and dots: the defaults

camera:
  type: sapien_camera           # 640x480 on the flange; its intrinsics stay inside the simulator
  width: 640
  height: 480
  supersample: 2                # anti-aliasing for sub-pixel centroids

features:
  type: white_blobs             # dot 1 is the large one; 2-4 follow counter-clockwise
  count: 4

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
  desired:                      # f* is taught from the image rendered here (camera 0.5 m above the board)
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
