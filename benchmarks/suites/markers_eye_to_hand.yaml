# yaml-language-server: $schema=../../schemas/suite.schema.json
#
# A tag on the tool, seen by the fixed camera (examples/eye_to_hand_marker.yaml: an AprilTag's 4
# corners on the tool's plate, markers extractor) against the dots on that plate
# (examples/eye_to_hand.yaml), both rendered, on the same seeded starts of the eye-to-hand suite's
# distribution (benchmarks/suites/eye_to_hand.yaml), plus the scenario's start. Same estimator,
# law, dither and schedule in both. camera_mount is set again for `world: projected`, whose arm
# starts from its defaults.
#
#   nice -n 10 uvs bench benchmarks/suites/markers_eye_to_hand.yaml --jobs 2    # ~15 min on 2 cores
name: markers_eye_to_hand
pipeline: ../../examples/eye_to_hand_marker.yaml
set: [arm.world.camera_mount=fixed, task.max_steps=2500, record.plots=false]
trials: 10
baseline: dots
variants:
  - name: marker
  - name: dots
    pipeline: ../../examples/eye_to_hand.yaml
scenarios:
  - name: paper
    start: pipeline
    trials: 1
  - name: random                    # the eye-to-hand suite's starts
    start:
      random: {roll_deg: [-100, 100], tilt_deg: 15, lateral_m: 0.05, distance_m: [0.6, 0.85], margin_px: 30,
               facing_deg: 30}
