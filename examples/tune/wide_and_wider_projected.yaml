# yaml-language-server: $schema=../../schemas/suite.schema.json
# The trials that score one parameter set of examples/tune/robust_kalman_wider.yaml: the fast pipeline
# (robust_kalman, keep_in_view on) on seeded starts of two distributions, on the projection backend,
# no run directories kept. The wide starts are the estimators suite's; the wider ones (any roll
# but a half turn, more tilt, farther aside, nearer and farther, dots nearer the border) keep the
# study from picking a set that is fast only where every dot starts well inside the image.
name: tune_wide_and_wider
pipeline: ../four_dots_fast.yaml
world: projected
set: [task.max_steps=1500]
trials: 32                 # per scenario: the best of 60 sets is picked on these, and with few a set that passed them by luck wins
keep_runs: none
variants: [{name: fast}]
scenarios:
  - name: wide
    start:
      random: {roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.10, distance_m: [0.35, 1.0], margin_px: 30}
  - name: wider
    start:
      random: {roll_deg: [-170, 170], tilt_deg: 30, lateral_m: 0.15, distance_m: [0.3, 1.2], margin_px: 15}
