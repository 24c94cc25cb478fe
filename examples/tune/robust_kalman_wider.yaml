# robust_kalman and the proportional law of examples/four_dots_fast.yaml (keep_in_view on), tuned
# on the projection backend over wide and wider starts (docs/tune.md), then confirmed against the
# untuned pipeline on held-out rendered seeds of both. The same space as robust_kalman.yaml, which
# tunes on wide starts alone: its best set is the fastest there, this one's keeps more of the wider
# starts (a dot starting near the border, a roll near a half turn).
#
#   uvs tune examples/tune/robust_kalman_wider.yaml    # rerun to continue the stored study
name: robust_kalman_wider
suite: wide_and_wider_projected.yaml
trials: 60
space:
  estimator.state_noise_per_rad: {log: [100, 1.0e4]}
  controller.adaptive_gain.gain_at_zero: [1.0, 8.0]        # 1/s, at zero error
  controller.adaptive_gain.gain_at_infinity: [0.3, 2.0]    # 1/s, far from the goal
  controller.adaptive_gain.slope_at_zero: {log: [0.005, 1.0]}
  controller.max_error_px: [50, 400]                       # the trust region
  excitation.amplitude: [0.0, 1.0]                         # the dither
  task.goal_probe_step_rad: [0.01, 0.08]                   # the probes of J* at the goal
objective: {minimize: time_to_converge_s, success_at_least: 0.98}
confirm: {world: rendered, first_seed: 1000, trials: 50}   # per scenario
