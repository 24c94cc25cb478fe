# robust_kalman and the proportional law of examples/four_dots_fast.yaml, tuned on the projection
# backend (docs/tune.md), then confirmed against the untuned pipeline on held-out rendered seeds.
#
#   uvs tune examples/tune/robust_kalman.yaml          # rerun to continue the stored study
name: robust_kalman
suite: wide_projected.yaml
trials: 24
space:
  estimator.state_noise_per_rad: {log: [100, 1.0e4]}
  controller.gain: [0.3, 2.0]
  controller.max_error_px: [50, 400]          # the trust region
  excitation.amplitude: [0.0, 1.0]            # the dither
objective: {minimize: time_to_converge_s, success_at_least: 0.98}
confirm: {world: rendered, first_seed: 1000, trials: 3}
