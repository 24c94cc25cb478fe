# yaml-language-server: $schema=../../schemas/suite.schema.json
#
# Success over seeded random starts of the default distribution, on the real pipeline
# (SAPIEN rendering, white_blobs, kalman, proportional, lockstep), with uvs's stall recovery
# and, side by side on the same starts, the paper's method without it. (This suite replaces the
# former benchmarks/random_starts.py script.)
#
#   uvs bench benchmarks/suites/random_starts.yaml --jobs 2
#
# Start distribution (sapien_arm's defaults, plugins/sapien_sim/geometry/scenario.py DEFAULT_STARTS):
# roll U(-100, 100) deg about the optical axis, 0.6-0.85 m from the board (0.10-0.35 m farther
# than the goal), +-0.05 m lateral, tilt U(0, 10) deg, every dot's rim >= 30 px inside the image.
name: random_starts
pipeline: ../../examples/four_dots.yaml
trials: 20
baseline: uvs
variants:
  - name: uvs                       # the example as it is: the paper's filter + stall re-probes
  - name: paper                     # the paper's method alone
    set: [schedule.reprobe_on_stall=false]
scenarios:
  - name: default_starts
    start: {random: {}}
    variants: [uvs]
  - name: default_starts_paper      # the paper's method alone, on the first 6 of the same starts
    start: {random: {}}
    trials: 6
    variants: [paper]
