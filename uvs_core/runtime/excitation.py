"""Persistent excitation: a small dither at right angles to the commanded joint motion, so that
every direction of J keeps being observed (under u = lambda pinv(J_hat) e alone, dq turns slowly
and an estimator learns J only along it; the rest goes stale).

The dither speed is `amplitude * ||u||`: it fades with the motion, where J changes little. Each
`period_s` the dither takes a new random direction (from the run's seeded generator), pointing
one way for the first half of the period and the opposite way for the second, so its net joint
displacement returns to zero. Below `fade_below_px` of feature error it shrinks in proportion
to the error, so it does not disturb the last fraction of a pixel.
"""

from __future__ import annotations

import math

import numpy as np

from ..config.model import ExcitationConfig


class Excitation:
    def __init__(self, config: ExcitationConfig, rng: np.random.Generator):
        self.config, self.rng = config, rng
        self._period_index: int | None = None
        self._direction = np.zeros(0)

    def apply(self, u: np.ndarray, error_px: float, now: float) -> np.ndarray:
        """u (n,) rad/s plus the dither at time `now` (s) for the feature error `error_px`."""
        c = self.config
        speed = c.amplitude * float(np.linalg.norm(u)) * min(1.0, error_px / c.fade_below_px if c.fade_below_px else 1.0)
        half = math.floor(now / (c.period_s / 2) + 1e-9)
        if half // 2 != self._period_index or self._direction.size != u.size:
            self._period_index, self._direction = half // 2, self.rng.normal(size=u.size)
        if speed == 0.0:
            return u
        d = self._direction - u * (u @ self._direction) / (u @ u)
        norm = float(np.linalg.norm(d))
        if norm < 1e-9:
            return u
        return u + (1.0 if half % 2 == 0 else -1.0) * speed * d / norm
