# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# Tracking a moving target (docs/tracking.md) on the projection backend: the board slides across
# the floor at 0.025 m/s (about 30 px/s in the image) from t = 4 s, once the goal image and the
# exploratory moves are taken; the arm starts at the goal pose and keeps the image on the goal
# image for 8 s. The estimator learns the target's image velocity beside J and the law feeds it
# forward: u = pinv(J_hat) (gain e - d_hat). The run scores the error after it settles
# (summary.json "tracking").
#
#   uvs run examples/track_moving.yaml

arm:
  type: projected_arm
  joint_velocity_limit_rad_s: 3.15
  world:
    target_motion:
      type: linear
      velocity_m_s: [0.0, 0.025]     # along world y: across the base, the base joint follows it
      start_s: 4.0                   # once the goal image (t = 0) and the probes (to 3.44 s) are taken

camera:
  type: projected_camera
  width: 640
  height: 480
  supersample: 2

features:
  type: projected_points
  count: 4

estimator:
  type: tracking_kalman            # rows [J_i, d_i]: the Jacobian and the target's image velocity
  measurement_noise_px: 0.05
  state_noise: 1.0
  target_velocity_noise_px_s: 20.0
  init: explore
  explore_step_rad: 0.02           # J0's two weakest directions (4-5 px/rad) measured from 0.1 px moves, not 0.05:
                                   # along them the feed-forward's error barely shows in the image, so it builds up

controller:
  type: proportional
  gain: 2.0
  feed_forward: true                # subtract the estimated target image velocity d_hat

task:
  desired:
    from_joints: [-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]
  start:
    joints: [-0.272880, -1.495515, 2.330066, -2.405347, -1.570796, -0.272880]
  track:
    duration_s: 8.0                 # servo this long, then stop (exit 0 when it settled)
    settle_px: 2.0
    settle_hold_s: 0.5
    lost_px: 20.0

schedule:
  mode: lockstep
  control_period_s: 0.02
  estimator_period_s: 0.02
  feature_period_s: 0.02
  probe_duration_s: 0.1
  reprobe_on_stall: false

record:
  dir: runs
  plots: false
