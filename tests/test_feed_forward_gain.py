"""The proportional law with feed-forward takes its adaptive gain at the error, as the plain law
does: u = pinv(J) (lambda(||e||_inf) e - d_hat). (The law: test_proportional.py; the adaptive
gain's formula: test_levers.py.)"""

import numpy as np

from uvs_core.records import ControlInput, JacobianEstimate, JointState
from uvs_plugins.proportional import Proportional, pinv_apply


def test_feed_forward_takes_the_adaptive_gain_at_the_error():
    rng = np.random.default_rng(5)
    J = rng.normal(size=(8, 6)) * 100
    f, f_star, d_hat = rng.normal(size=8) * 20, rng.normal(size=8) * 20, rng.normal(size=8) * 30
    moving = ControlInput(f, f_star, JacobianEstimate(J, 0.0, 0, target_velocity=d_hat), JointState(
        np.zeros(6), np.zeros(6), 0.0, 0), np.full(6, 1e9), np.tile([-np.pi, np.pi], (6, 1)), 0.02)
    law = Proportional.from_options(feed_forward=True, adaptive_gain={"gain_at_zero": 4.0, "gain_at_infinity": 0.5,
                                                                      "slope_at_zero": 0.2})
    c = law.config
    assert c.adaptive_gain is not None
    gain = c.adaptive_gain.at(float(np.max(np.abs(f_star - f))))
    assert 0.5 < gain < 4.0
    np.testing.assert_allclose(law.command(moving), pinv_apply(J, gain * (f_star - f) - d_hat, c.rcond, c.damping),
                               rtol=1e-12)
