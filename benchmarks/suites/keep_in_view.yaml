# yaml-language-server: $schema=../../schemas/suite.schema.json
# controller.keep_in_view (docs/estimators.md): the fast and the tuned pipelines with and without
# it, and the set tuned over wider starts (examples/four_dots_tuned_wider.yaml), on the wide start
# distribution of the estimators suite and on a wider one (larger roll and tilt, farther aside,
# nearer and farther, dots as near as 15 px to the border at the start), on the projection
# backend. Seeds 9000-9099: none was looked at while the option was designed or the sets tuned.
#
#   uvs bench benchmarks/suites/keep_in_view.yaml
name: keep_in_view
pipeline: ../../examples/four_dots_fast.yaml
world: projected
set: [task.max_steps=2500]
trials: 100
first_seed: 9000
keep_runs: none
baseline: without
variants:
  - name: fast                      # as shipped: keep_in_view {margin_px: 40}
  - name: without
    set: [controller.keep_in_view=null]
  - name: tuned                     # as shipped: the study's set, without keep_in_view
    pipeline: ../../examples/four_dots_tuned.yaml
  - name: tuned_kept
    pipeline: ../../examples/four_dots_tuned.yaml
    set: ["controller.keep_in_view={margin_px: 40}"]
  - name: tuned_wider               # tuned over wide and wider starts, keep_in_view on
    pipeline: ../../examples/four_dots_tuned_wider.yaml
scenarios:
  - name: wide
    start:
      random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.10, distance_m: [0.35, 1.0], margin_px: 30}
  - name: wider
    start:
      random: {roll_deg: [-170, 170], tilt_deg: 30, lateral_m: 0.15, distance_m: [0.3, 1.2], margin_px: 15}
