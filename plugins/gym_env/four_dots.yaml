# The pipeline uvs/FourDots-v0 runs by default: the paper's task (examples/four_dots.yaml) with
# cheaper renders and a shorter episode. The env uses its arm, camera and features blocks and
# the task (goal, start, tolerance_px, max_steps) and schedule.control_period_s; the estimator
# and controller blocks are validated, as in any pipeline, but the agent is the controller.

arm:
  type: sapien_arm
  joint_velocity_limit_rad_s: 3.15

camera:
  type: sapien_camera
  width: 640
  height: 480
  supersample: 1                # ~4x cheaper renders than the examples' 2, centroids still within ~0.04 px

features:
  type: white_blobs
  count: 4

estimator:
  type: kalman

controller:
  type: proportional

task:
  desired:
    from_joints: [-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]
  start:
    joints: [-0.144090, -1.683683, 1.656028, -1.543142, -1.570796, 1.426706]
  tolerance_px: 0.5
  max_steps: 500

schedule:
  control_period_s: 0.02
