"""Persistent excitation: a small dither at right angles to the commanded joint motion, so that
every direction of J keeps being observed (under u = lambda pinv(J_hat) e alone, dq turns slowly
and an estimator learns J only along it; the rest goes stale).

Each `period_s` the dither takes a new random direction (from the run's seeded generator) and a
speed, `amplitude` times the commanded speed ||u|| (low-passed over a period, so a one-frame
spike of u does not set it) and, below `fade_below_px` of feature error, shrunk in proportion to
the error, so it does not disturb the last fraction of a pixel. It points one way for the first
half of the period and the opposite way, at the same speed, for the second: its net joint
displacement over a period is zero (up to its projection at right angles to a turning u).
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
        self._speed = 0.0
        self._smoothed_speed: float | None = None
        self._last_time: float | None = None

    def apply(self, u: np.ndarray, error_px: float, now: float) -> np.ndarray:
        """u (n,) rad/s plus the dither at time `now` (s) for the feature error `error_px`."""
        c = self.config
        self._smooth(float(np.linalg.norm(u)), now)
        half = math.floor(now / (c.period_s / 2) + 1e-9)
        if half // 2 != self._period_index or self._direction.size != u.size:
            fade = min(1.0, error_px / c.fade_below_px) if c.fade_below_px else 1.0
            self._period_index, self._direction = half // 2, self.rng.normal(size=u.size)
            smoothed = self._smoothed_speed
            assert smoothed is not None, "_smooth() above sets it"
            self._speed = c.amplitude * smoothed * fade
        if self._speed == 0.0 or not np.any(u):
            return u
        d = self._direction - u * (u @ self._direction) / (u @ u)
        norm = float(np.linalg.norm(d))
        if norm < 1e-9:
            return u
        return u + (1.0 if half % 2 == 0 else -1.0) * self._speed * d / norm

    def _smooth(self, speed: float, now: float) -> None:
        """First-order low-pass of ||u|| with a time constant of one period."""
        if self._smoothed_speed is None or self._last_time is None:
            self._smoothed_speed = speed
        else:
            alpha = min(1.0, max(0.0, now - self._last_time) / self.config.period_s)
            self._smoothed_speed += alpha * (speed - self._smoothed_speed)
        self._last_time = now
