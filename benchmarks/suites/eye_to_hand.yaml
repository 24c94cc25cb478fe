# yaml-language-server: $schema=../../schemas/suite.schema.json
# Eye-to-hand (docs/eye-to-hand.md): the camera on its stand, the dots on the tool's plate, on the
# projection backend, from seeded random starts of the eye-to-hand start distribution: the
# camera-to-plate pose rolled U(-100, 100) deg about the optical axis, the plate tilted up to
# 15 deg, shifted up to 0.05 m across the axis, 0.6-0.85 m from the camera (the goal: 0.5 m),
# every dot's rim >= 30 px inside the image and the plate facing the camera within 30 deg.
#
#   uvs bench benchmarks/suites/eye_to_hand.yaml --jobs 2
name: eye_to_hand
pipeline: ../../examples/eye_to_hand.yaml
world: projected
set: [arm.world.camera_mount=fixed, task.max_steps=2500]
trials: 50
baseline: oracle
variants:
  - name: fast                      # examples/eye_to_hand.yaml as it is (robust_kalman, dither, blend trusting J* where J_hat agrees)
  - name: blend_always              # without blend_mismatch and the dither: J* near the goal image whatever the arm's configuration
    set: [controller.blend_mismatch=null, excitation.amplitude=0]
  - name: mismatch_only             # blend_mismatch without the dither
    set: [excitation.amplitude=0]
  - name: dither_only               # the dither without blend_mismatch
    set: [controller.blend_mismatch=null]
  - name: oracle                    # the same law and levers fed the true Jacobian, no dither (it needs none)
    set: ["estimator={type: oracle}", excitation.amplitude=0]
scenarios:
  - name: paper
    start: pipeline
    trials: 1
  - name: random
    start:
      random: {roll_deg: [-100, 100], tilt_deg: 15, lateral_m: 0.05, distance_m: [0.6, 0.85], margin_px: 30,
               facing_deg: 30}
