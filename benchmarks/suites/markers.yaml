# yaml-language-server: $schema=../../schemas/suite.schema.json
#
# The marker pipeline (examples/marker.yaml: an AprilTag's 4 corners, markers extractor) against
# the dot pipeline (examples/four_dots_fast.yaml) on the same seeded starts of the wide
# distribution, plus the paper's start for each. Same estimator, controller, task and schedule
# in both (no re-probes).
#
#   nice -n 10 uvs bench benchmarks/suites/markers.yaml --jobs 2    # ~1 h on 2 cores
name: markers
pipeline: ../../examples/marker.yaml
set: [record.plots=false]
trials: 50
baseline: dots
variants:
  - name: marker
  - name: dots
    pipeline: ../../examples/four_dots_fast.yaml
scenarios:
  - name: paper
    start: pipeline
    trials: 1
  - name: wide                      # rolls to +-120 deg, tilts to 20 deg, 0.1 m lateral, 0.35-1.0 m away
    start:
      random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.10, distance_m: [0.35, 1.0], margin_px: 30}
